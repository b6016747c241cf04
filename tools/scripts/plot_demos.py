#!/usr/bin/env python3
"""Figure of the sweep demonstrations (docs/simulation.md).

usage: plot_demos.py DEMO_DIR -o OUT.png [--broom-length 0.8] [--bipose PATH]

Reads every *.csv of DEMO_DIR (bimanual demonstration CSVs, e.g. from
`bipose demos`) and draws, paper style (demonstrations grey/coloured):
  left   top view in W: both end-effector paths, the broom head on the floor
         (along the handle line from the Cardan through the left hand), and
         each demonstration's object (sweep-area) frame;
  middle positions of both end-effectors in their object frame over time
         (one curve per demonstration: they coincide, the task lives there);
  right  quaternions of both end-effectors in the object frame over time.
The poses in the object frame and the frames' axes come from `bipose view`
(the experiments' own code), the column names of the demonstrations from the
schema (`bipose schema --json`); this script only draws them. The CSV files are
read by the bipose Python package's read_csv (the tools' reader) where the package
is (installed, or the release build's, build/release/python), else parsed here:
the same figure either way. Needs numpy and matplotlib (Debian: python3-numpy
python3-matplotlib).
"""
import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bipose_package import ROOT, import_bipose, names  # noqa: E402

def parse(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


BIPOSE = import_bipose()
load = BIPOSE.read_csv if BIPOSE else parse  # the tools' CSV reader where the package is


def schema_columns(bipose):
    r = subprocess.run([bipose, "schema", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"plot_demos.py: `bipose schema --json` failed: {r.stderr.strip()}")
    return json.loads(r.stdout)["columns"]


def views(bipose, files):
    """`bipose view` of every demonstration, hemisphere and branch of the first one."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, f in enumerate(files):
            path = os.path.join(tmp, f"view_{i}.csv")
            r = subprocess.run([bipose, "view", f, "--reference", files[0], "-o", path], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                sys.exit(f"plot_demos.py: `bipose view {f}` failed: {r.stderr.strip()}")
            out.append(load(path))
    return out


def time_column(fig, gs, col, vs, colors, rows, title):
    """One grid column of curves over time: a row per (view column suffix, y label), both arms in each."""
    for k, (suffix, ylabel) in enumerate(rows):
        ax = fig.add_subplot(gs[k, col])
        for v, c in zip(vs, colors):
            for arm, ls in (("l", "-"), ("r", "--")):
                ax.plot(v["t"], v[f"{arm}_{suffix}"], color=c, ls=ls, lw=1)
        ax.set_ylabel(ylabel)
        if k == 0:
            ax.set_title(title)
    ax.set_xlabel("t [s]")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("-o", required=True)
    ap.add_argument("--broom-length", type=float, default=0.8)
    built = os.path.join(ROOT, "build", "release", "tools", "bipose")
    ap.add_argument("--bipose", default=built if os.path.exists(built) else "bipose",
                    help="the bipose executable (default: the release build's, else PATH)")
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.dir, "*.csv")))
    if not files:
        sys.exit(f"plot_demos.py: no *.csv in {a.dir}")
    demos = [load(f) for f in files]
    vs = views(a.bipose, files)
    demo_cols = schema_columns(a.bipose)["demo"]
    lp, rp, op = names(demo_cols, "l_p"), names(demo_cols, "r_p"), names(demo_cols, "o_p")
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(demos)))
    fig = plt.figure(figsize=(15, 7.5))
    gs = fig.add_gridspec(3, 3, width_ratios=[1.3, 1, 1])
    top = fig.add_subplot(gs[:, 0])
    for d, v, c, f in zip(demos, vs, colors, files):
        L, R = np.stack([d[c] for c in lp], axis=-1), np.stack([d[c] for c in rp], axis=-1)
        u = (L - R) / np.linalg.norm(L - R, axis=-1, keepdims=True)
        head = R + a.broom_length * u
        top.plot(L[:, 0], L[:, 1], color=c, lw=1.5)
        top.plot(R[:, 0], R[:, 1], color=c, lw=1.5, ls="--")
        top.plot(head[:, 0], head[:, 1], color=c, lw=0.8, alpha=0.6)
        for i in range(0, len(d["t"]), 100):
            top.plot([R[i, 0], head[i, 0]], [R[i, 1], head[i, 1]], color=c, lw=0.4, alpha=0.4)
        o = np.array([d[op[0]][0], d[op[1]][0]])
        ex = 0.12 * np.array([v["o_R00"][0], v["o_R10"][0]])  # the object's x1 and x2 axes in W
        ey = 0.12 * np.array([v["o_R01"][0], v["o_R11"][0]])
        top.annotate("", o + ex, o, arrowprops=dict(arrowstyle="->", color="r"))
        top.annotate("", o + ey, o, arrowprops=dict(arrowstyle="->", color="g"))
        top.plot(*o, "o", color=c, label=os.path.basename(f))
    top.set_aspect("equal")
    top.set_xlabel("x1 [m] (forward)")
    top.set_ylabel("x2 [m] (left)")
    top.set_title("top view in W: left hand (solid), right/Cardan (dashed),\n"
                  "broom head (thin), object frames (x1 red, x2 green)")
    top.legend(fontsize=8, loc="upper left")
    time_column(fig, gs, 1, vs, colors, [(f"obj_p{x}", f"x{k + 1} in O [m]") for k, x in enumerate("xyz")],
                "positions in the object frame (left solid, right dashed)")
    time_column(fig, gs, 2, vs, colors, [(f"obj_q{q}", f"q{q} in O") for q in "wxy"],
                "orientations in the object frame (qz omitted)")
    fig.suptitle(f"{len(demos)} sweep demonstrations ({os.path.basename(os.path.normpath(a.dir))})")
    fig.tight_layout()
    fig.savefig(a.o, dpi=110)
    print(f"plot_demos.py: wrote {a.o}")


if __name__ == "__main__":
    main()
