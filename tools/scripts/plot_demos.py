#!/usr/bin/env python3
"""Figure of the sweep demonstrations (docs/simulation.md).

usage: plot_demos.py DEMO_DIR -o OUT.png [--broom-length 0.8]

Reads every *.csv of DEMO_DIR (bimanual demonstration CSVs, e.g. from
`bipose demos`) and draws, paper style (demonstrations grey/coloured):
  left   top view in W: both end-effector paths, the broom head on the floor
         (along the handle line from the Cardan through the left hand), and
         each demonstration's object (sweep-area) frame;
  middle positions of both end-effectors in their object frame over time
         (one curve per demonstration: they coincide, the task lives there);
  right  quaternions of both end-effectors in the object frame over time.
Needs numpy and matplotlib (Debian: python3-numpy python3-matplotlib).
"""
import argparse
import csv
import glob
import os
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


def quat(d, arm):
    return np.stack([d[f"{arm}_q{c}"] for c in "wxyz"], axis=-1)


def pos(d, arm):
    return np.stack([d[f"{arm}_p{c}"] for c in "xyz"], axis=-1)


def qmul(a, b):
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def conj(q):
    return q * np.array([1, -1, -1, -1])


def rotate(q, v):
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return qmul(qmul(q, qv), conj(q))[..., 1:]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("-o", required=True)
    ap.add_argument("--broom-length", type=float, default=0.8)
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.dir, "*.csv")))
    if not files:
        sys.exit(f"plot_demos.py: no *.csv in {a.dir}")
    demos = [load(f) for f in files]
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(demos)))
    fig = plt.figure(figsize=(15, 7.5))
    gs = fig.add_gridspec(3, 3, width_ratios=[1.3, 1, 1])
    top = fig.add_subplot(gs[:, 0])
    for d, c, f in zip(demos, colors, files):
        L, R = pos(d, "l"), pos(d, "r")
        u = (L - R) / np.linalg.norm(L - R, axis=-1, keepdims=True)
        head = R + a.broom_length * u
        top.plot(L[:, 0], L[:, 1], color=c, lw=1.5)
        top.plot(R[:, 0], R[:, 1], color=c, lw=1.5, ls="--")
        top.plot(head[:, 0], head[:, 1], color=c, lw=0.8, alpha=0.6)
        for i in range(0, len(d["t"]), 100):
            top.plot([R[i, 0], head[i, 0]], [R[i, 1], head[i, 1]], color=c, lw=0.4, alpha=0.4)
        o = np.array([d["o_px"][0], d["o_py"][0]])
        oq = np.array([d[f"o_q{c_}"][0] for c_ in "wxyz"])
        ex = rotate(oq, np.array([0.12, 0, 0]))[:2]
        ey = rotate(oq, np.array([0, 0.12, 0]))[:2]
        top.annotate("", o + ex, o, arrowprops=dict(arrowstyle="->", color="r"))
        top.annotate("", o + ey, o, arrowprops=dict(arrowstyle="->", color="g"))
        top.plot(*o, "o", color=c, label=os.path.basename(f))
    top.set_aspect("equal")
    top.set_xlabel("x1 [m] (forward)")
    top.set_ylabel("x2 [m] (left)")
    top.set_title("top view in W: left hand (solid), right/Cardan (dashed),\n"
                  "broom head (thin), object frames (x1 red, x2 green)")
    top.legend(fontsize=8, loc="upper left")
    for k, axis in enumerate("123"):
        ax = fig.add_subplot(gs[k, 1])
        for d, c in zip(demos, colors):
            oq = np.array([d[f"o_q{c_}"][0] for c_ in "wxyz"])
            op = np.array([d[f"o_p{c_}"][0] for c_ in "xyz"])
            for arm, ls in (("l", "-"), ("r", "--")):
                loc = rotate(np.broadcast_to(conj(oq), (len(d["t"]), 4)), pos(d, arm) - op)
                ax.plot(d["t"], loc[:, k], color=c, ls=ls, lw=1)
        ax.set_ylabel(f"x{axis} in O [m]")
        if k == 0:
            ax.set_title("positions in the object frame (left solid, right dashed)")
    ax.set_xlabel("t [s]")
    for k, comp in enumerate(("w", "x", "y")):
        ax = fig.add_subplot(gs[k, 2])
        for d, c in zip(demos, colors):
            oq = np.array([d[f"o_q{c_}"][0] for c_ in "wxyz"])
            for arm, ls in (("l", "-"), ("r", "--")):
                loc = qmul(np.broadcast_to(conj(oq), (len(d["t"]), 4)), quat(d, arm))
                loc *= np.sign(loc[:1, :1] + 1e-12)
                ax.plot(d["t"], loc[:, "wxyz".index(comp)], color=c, ls=ls, lw=1)
        ax.set_ylabel(f"q{comp} in O")
        if k == 0:
            ax.set_title("orientations in the object frame (qz omitted)")
    ax.set_xlabel("t [s]")
    fig.suptitle(f"{len(demos)} sweep demonstrations ({os.path.basename(os.path.normpath(a.dir))})")
    fig.tight_layout()
    fig.savefig(a.o, dpi=110)
    print(f"plot_demos.py: wrote {a.o}")


if __name__ == "__main__":
    main()
