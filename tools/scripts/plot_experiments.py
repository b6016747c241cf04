#!/usr/bin/env python3
"""The figures of `bipose experiments` (docs/results.md), drawn from the files
that command wrote into DIR: the demonstrations and run logs (CSV), plot/*.csv
(poses in their area frames, Euler angles, rotation matrices, the spread) and
metrics.json. Every quantity is computed by the C++ pipeline (tools/experiments/);
this script only draws, and writes the list of figures it drew (name TAB caption)
to DIR/figures.tsv.

The CSV files are read, the column names of the demonstrations, attractors and
gains taken from the schema and the frame relevance computed from the P = 2 model
(DIR/model_P2.bpm) by the bipose Python package (installed, or the release
build's, build/release/python). It also runs without the package (a build
without Python): the CSV files are then parsed here, the schema comes from
`bipose schema --json` (BIPOSE, the release build's executable, or PATH) and the
relevance from DIR/frame_relevance.json, which the experiments write with the
same function; the figures are the same bytes either way.

usage: plot_experiments.py DIR
"""
import glob
import json
import os
import shutil
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bipose_package import ROOT, import_bipose, names  # noqa: E402

GREY, RED, BLUE = "0.7", "tab:red", "tab:blue"
XYZ, WXYZ, EULER = "xyz", "wxyz", ("alpha", "beta", "gamma")
EULER_LABELS = ("alpha (x3)", "beta (x2)", "gamma (x1)")


def parse_csv(path):
    """Columns by name: numbers as float arrays, word columns as string arrays (load_csv without the package)."""
    with open(path) as f:
        header = [h.strip() for h in f.readline().strip().split(",")]
        cells = np.array([line.rstrip("\n").split(",") for line in f if line.strip()], dtype=str)
    cells = cells.reshape(-1, len(header))
    out = {}
    for i, name in enumerate(header):
        try:
            out[name] = cells[:, i].astype(float)
        except ValueError:
            out[name] = cells[:, i]
    return out


def cols(log, prefix, names):
    return np.stack([log[f"{prefix}{n}"] for n in names], axis=-1)


BIPOSE = import_bipose()
# The CSV reader every bipose tool applies, where the package is.
load_csv = BIPOSE.read_csv if BIPOSE else parse_csv


def schema_columns():
    """The schema's column groups (demo, attractor, acceleration, stiffness)."""
    if BIPOSE:
        return BIPOSE.schema()["columns"]
    built = os.path.join(ROOT, "build", "release", "tools", "bipose")
    exe = os.environ.get("BIPOSE") or (built if os.path.exists(built) else shutil.which("bipose"))
    if not exe:
        raise SystemExit("plot_experiments.py: neither the bipose package nor the bipose executable (set BIPOSE)")
    return json.loads(subprocess.run([exe, "schema", "--json"], stdout=subprocess.PIPE, check=True, text=True).stdout)["columns"]


COLUMNS = schema_columns()


def pos(arm, attractor=False):
    """An arm's position columns, measured (demo) or its attractor's."""
    return names(COLUMNS["attractor"], f"{arm}_att_p") if attractor else names(COLUMNS["demo"], f"{arm}_p")


def block(log, columns):
    return np.stack([log[c] for c in columns], axis=-1)


def frame_relevance(out):
    """The P = 2 model's frame relevance (bipose inspect --frame-relevance json); None without it."""
    model = os.path.join(out, "model_P2.bpm")
    if BIPOSE and os.path.exists(model):
        return BIPOSE.Model.load(model).frame_relevance()
    path = os.path.join(out, "frame_relevance.json")
    return json.load(open(path)) if os.path.exists(path) else None


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out = sys.argv[1]
    M = json.load(open(os.path.join(out, "metrics.json")))
    order = M["order"]

    def opt(path):
        return load_csv(path) if os.path.exists(path) else None

    demos = [load_csv(f) for f in sorted(glob.glob(os.path.join(out, "demos", "*.csv")))]
    views = [load_csv(os.path.join(out, "plot", f"demo_{i}.csv")) for i in range(len(demos))]
    log = lambda name: opt(os.path.join(out, f"{name}.csv"))  # noqa: E731
    view = lambda name: opt(os.path.join(out, "plot", f"{name}.csv"))  # noqa: E731
    nom_v, ex_v = view(f"nominal_P2_{order}"), view(f"extrapolation_P2_{order}")
    nom, ex = log(f"nominal_P2_{order}"), log(f"extrapolation_P2_{order}")
    t0p, t1p, t0r, t1r = M["perturbation_window_s"]
    areas = M["areas"]
    figs = []

    def save(fig, name, caption):
        fig.tight_layout()
        fig.savefig(os.path.join(out, name), dpi=110)
        plt.close(fig)
        figs.append((name, caption))

    def object_frame_figure(what, names, label, name, caption, title):
        # Fig. 2 / 3: positions or quaternions in the object frame, the
        # demonstrations grey, the nominal attractor and reproduction over them.
        n = len(names)
        fig, ax = plt.subplots(2, n, figsize=(11 if n == 3 else 12, 5.5), sharex=True)
        for r, (arm, hand) in enumerate((("l", "left"), ("r", "right"))):
            for v in views:
                x = cols(v, f"{arm}_obj_{what}", names)
                for c in range(n):
                    ax[r, c].plot(v["t"], x[:, c], color=GREY, lw=1)
            xa, xr = cols(nom_v, f"{arm}_att_obj_{what}", names), cols(nom_v, f"{arm}_obj_{what}", names)
            for c in range(n):
                ax[r, c].plot(nom_v["t"], xa[:, c], color=RED, lw=1, label="attractor")
                ax[r, c].plot(nom_v["t"], xr[:, c], color=BLUE, lw=1.5, label="reproduction")
                ax[r, c].set_ylabel(label(hand, c))
        if what == "p":
            ax[0, 0].legend(fontsize=8)
        for c in range(n):
            ax[1, c].set_xlabel("t [s]")
        fig.suptitle(title)
        save(fig, name, caption)

    def fig_position():
        object_frame_figure("p", XYZ, lambda hand, c: f"{hand} x{c + 1} [m] (object frame)",
                            "fig2_nominal_position.png", "Nominal reproduction: end-effector positions in the object frame",
                            "Nominal reproduction, P = 2: position (demonstrations grey)")

    def fig_orientation():
        object_frame_figure("q", WXYZ, lambda hand, c: f"{hand} q{WXYZ[c]}", "fig3_nominal_orientation.png",
                            "Nominal reproduction: end-effector quaternions in the object frame",
                            "Nominal reproduction, P = 2: orientation in the object frame")

    def applied(ax, kind, label, window):
        # The last panel: the force ("f") or torque ("t") the P = 2 run applied;
        # every panel shades the window.
        b = log("perturbed_P2")
        for c in XYZ:
            if f"pert_{kind}{c}" in b:
                ax[-1].plot(b["t"], b[f"pert_{kind}{c}"], label=f"{kind}{c}")
        ax[-1].set_ylabel(label)
        ax[-1].set_xlabel("t [s]")
        for a in ax:
            a.axvspan(*window, color="0.92")
            a.legend(fontsize=7)

    def fig_perturbation_position():
        # Fig. 4: both arms and their attractors along x2, and the force.
        fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for r, (arm, name) in enumerate((("r", "right"), ("l", "left"))):
            x2, att_x2 = pos(arm)[1], pos(arm, True)[1]
            ax[r].plot(demos[0]["t"], demos[0][x2], color=GREY, lw=1, label="demonstration 1")
            for P, ls in ((2, "-"), (1, "--")):
                b = log(f"perturbed_P{P}")
                ax[r].plot(b["t"], b[x2], color=BLUE, ls=ls, label=f"{name} x2, P = {P}")
                ax[r].plot(b["t"], b[att_x2], color=RED, ls=ls, lw=0.8, label=f"{name} attractor x2, P = {P}")
            ax[r].set_ylabel(f"{name} EE x2 [m]")
        applied(ax, "f", "force on right EE [N]", (t0p, t1p))
        fig.suptitle("Perturbation of the right end-effector: with P = 2 (solid) the left attractor follows it, "
                     "with P = 1 (dashed) not", fontsize=10)
        save(fig, "fig4_perturbation_position.png",
             "Perturbation (Fig. 4): both end-effectors and their attractors along x2, applied force")

    def fig_perturbation_orientation():
        # Fig. 5: relative orientation as Euler angles, and the torque.
        fig, ax = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
        for c in range(3):
            ax[c].plot(views[0]["t"], views[0][f"rel_euler_{EULER[c]}"], color=GREY, lw=1)
        for P, ls in ((2, "-"), (1, "--")):
            v = view(f"perturbed_P{P}")
            for c in range(3):
                ax[c].plot(v["t"], v[f"rel_euler_{EULER[c]}"], color=BLUE, ls=ls, label=f"P = {P}")
        for c in range(3):
            ax[c].set_ylabel(f"{EULER_LABELS[c]} [rad]")
        applied(ax, "t", "torque on right EE [Nm]", (t0r, t1r))
        fig.suptitle("Relative orientation of the end-effectors during the perturbation")
        save(fig, "fig5_perturbation_orientation.png", "Perturbation: relative orientation (Euler angles) and applied torque")

    def euler_figure(frame, name, caption, title):
        # Fig. 6 / 7: the Euler angles of each end-effector, demonstrations (each
        # in its own area) against the reproduction in the new area; frame "w"
        # (world) or "o" (area frame).
        fig, ax = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
        for r, (arm, aname) in enumerate((("l", "left"), ("r", "right"))):
            for i, v in enumerate(views):
                for c in range(3):
                    ax[r, c].plot(v["t"], v[f"{arm}_euler_{frame}_{EULER[c]}"], color=GREY, lw=1,
                                  label="demonstrations" if i == 0 else None)
            for c in range(3):
                ax[r, c].plot(ex_v["t"], ex_v[f"{arm}_att_euler_{frame}_{EULER[c]}"], color=RED, lw=0.8,
                              label="attractor, new area")
                ax[r, c].plot(ex_v["t"], ex_v[f"{arm}_euler_{frame}_{EULER[c]}"], color=BLUE, lw=1.5,
                              label="reproduction, new area")
                ax[r, c].set_ylabel(f"{aname} {EULER_LABELS[c]} [rad]")
        ax[0, 0].legend(fontsize=7)
        for c in range(3):
            ax[1, c].set_xlabel("t [s]")
        fig.suptitle(title, fontsize=10)
        save(fig, name, caption)

    def fig_extrapolation_euler():
        euler_figure("w", "fig6_extrapolation_euler_base.png",
                     "Extrapolation (Fig. 6): Euler angles of each end-effector in the base frame",
                     "Extrapolation, base frame: the reproduction in the new area (turned -45 deg) leaves the "
                     "demonstrations' band by the area's turn")
        euler_figure("o", "fig7_extrapolation_euler_area.png",
                     "Extrapolation (Fig. 7): Euler angles of each end-effector in its area frame",
                     "Extrapolation, area frame: the reproduction in the new area lies in the demonstrations' band")

    def fig_relevance():
        rel = frame_relevance(out)
        if rel is None:
            return
        fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
        for i, b in enumerate(rel["blocks"]):
            a = ax[i // 2, i % 2]
            for f, col in zip(rel["frames"], (BLUE, RED)):
                a.plot(rel["t"], rel["weight"][b["name"]][f], color=col, lw=1.5, label=f"{f} frame")
            a.plot(rel["t"], np.mean([rel["reg_share"][b["name"]][f] for f in rel["frames"]], axis=0), color=GREY,
                   lw=1, ls=":", label="share of reg in the variance")
            a.axvspan(t0p, t1p, color="0.92")
            a.axvspan(t0r, t1r, color="0.85")
            a.set_title(M["block_labels"].get(b["name"], b["name"]), fontsize=9)
            a.set_ylim(0, 1)
        ax[0, 0].legend(fontsize=7)
        for a in ax[1]:
            a.set_xlabel("t [s]")
        for a in ax[:, 0]:
            a.set_ylabel("weight")
        fig.suptitle("Frame relevance of the P = 2 model (bipose inspect --frame-relevance); "
                     "force and torque windows shaded", fontsize=10)
        save(fig, "fig_frame_relevance.png", "Frame relevance over the task: each frame's weight per output block")

    def fig_snapshots():
        # The nominal reproduction in the plant, seen obliquely: both arms as
        # their chains of link-frame origins (`bipose sim --arm-points`), a
        # pedestal under each shoulder, the end-effector frames (x1 red, x2
        # green, x3 blue) and the broom, the handle from the Cardan (right
        # end-effector) through the left hand down to the floor.
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401
        times = np.linspace(0.0, demos[0]["t"][-1], 6)
        fig = plt.figure(figsize=(16, 4.4))
        pl, pr = block(nom, pos("l")), block(nom, pos("r"))
        chains = opt(os.path.join(out, f"nominal_P2_{order}_arm_points.csv"))
        op0 = np.array(areas["nominal"]["p"])
        R0 = np.array(areas["nominal"]["R"]).reshape(3, 3)
        for i, ts in enumerate(times):
            a = fig.add_subplot(1, len(times), i + 1, projection="3d")
            k = int(np.argmin(np.abs(nom["t"] - ts)))
            if chains is not None:
                j = int(np.argmin(np.abs(chains["t"] - ts)))
                for arm in ("l", "r"):
                    n = len([c for c in chains if c.startswith(f"{arm}_pt") and c.endswith("_x")])
                    c = np.array([[chains[f"{arm}_pt{m}_{x}"][j] for x in XYZ] for m in range(n)])
                    a.plot([c[0, 0], c[0, 0]], [c[0, 1], c[0, 1]], [0.0, c[0, 2]], color="0.3", lw=4)
                    a.plot(c[:, 0], c[:, 1], c[:, 2], color="0.45", lw=3, marker="o", ms=2.5)
            a.plot(pl[:k + 1, 0], pl[:k + 1, 1], pl[:k + 1, 2], color=GREY, lw=0.8)
            a.plot(pr[:k + 1, 0], pr[:k + 1, 1], pr[:k + 1, 2], color=GREY, lw=0.8)
            c, l = pr[k], pl[k]
            u = (l - c) / np.linalg.norm(l - c)
            head = c + u * (c[2] / max(1e-6, -u[2]))
            a.plot([c[0], head[0]], [c[1], head[1]], [c[2], head[2]], color="saddlebrown", lw=3)
            for arm, p in (("l", pl[k]), ("r", pr[k])):
                for e, col in ((0, "r"), (1, "g"), (2, "b")):
                    tip = p + 0.08 * np.array([nom_v[f"{arm}_R{r}{e}"][k] for r in range(3)])
                    a.plot([p[0], tip[0]], [p[1], tip[1]], [p[2], tip[2]], color=col, lw=1.5)
            o = op0 + 0.25 * R0[:, 0]
            a.plot([op0[0], o[0]], [op0[1], o[1]], [op0[2], o[2]], "k--", lw=1)
            a.set_xlim(-0.1, 1.0)
            a.set_ylim(-0.6, 0.5)
            a.set_zlim(0.0, 1.2)
            a.set_box_aspect((1.1, 1.1, 1.2))  # one scale on every axis
            a.view_init(elev=20, azim=-120)
            a.set_title(f"t = {ts:.1f} s", fontsize=9)
            a.tick_params(labelsize=6)
        fig.suptitle("Nominal reproduction (P = 2) in the Simbody plant: the two WAM arms, end-effector frames and "
                     "broom; paths so far light grey, area x1 dashed", fontsize=10)
        save(fig, "fig_snapshots.png", "Snapshots of the sweep in the Simbody reproduction (arms, end-effector frames, broom)")

    def fig_topview():
        # Extrapolation, top view, with the old (solid) and new (dashed) area axes.
        fig, ax = plt.subplots(1, 1, figsize=(7, 6))
        for d in demos:
            for arm in ("l", "r"):
                ax.plot(d[pos(arm)[0]], d[pos(arm)[1]], color=GREY, lw=1)
        for arm in ("l", "r"):
            ax.plot(ex[pos(arm)[0]], ex[pos(arm)[1]], color=BLUE, lw=1.5)
            ax.plot(ex[pos(arm, True)[0]], ex[pos(arm, True)[1]], color=RED, lw=0.8)
        for area, style in (("nominal", "-"), ("extrapolation", "--")):
            op, R = np.array(areas[area]["p"]), np.array(areas[area]["R"]).reshape(3, 3)
            for c, col in ((0, "r"), (1, "g")):
                tip = op + 0.15 * R[:, c]
                ax.plot([op[0], tip[0]], [op[1], tip[1]], style, color=col, lw=2)
        ax.set_xlabel("x1 [m]")
        ax.set_ylabel("x2 [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("Extrapolation: new sweep area (dashed axes), demonstrations grey")
        save(fig, "extrapolation_topview.png", "Extrapolation: end-effector paths seen from above, old and new sweep-area frames")

    def fig_variable_impedance():
        vi = M.get("variable_impedance") or {}
        a_f, a_v = log("unperturbed_P2"), log("vi_unperturbed_variable")
        b_f, b_v = log("vi_perturbed_fixed"), log("vi_perturbed_variable")
        if "failed" in vi or any(x is None for x in (a_f, a_v, b_f, b_v)):
            return
        spread = load_csv(os.path.join(out, "plot", "right_spread.csv"))
        fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        ax[0].plot(spread["t"], spread["spread_m"] * 1000, color="k", lw=1.5)
        ax[0].set_ylabel("demos' spread [mm]")
        ax[0].set_title("right hand: the demonstrations' RMS distance to their mean (object frame)", fontsize=9)
        for b, col, label in ((b_v, RED, "variable (mean eigenvalue)"), (b_f, BLUE, "fixed")):
            kp = [c for c in COLUMNS["stiffness"] if c.startswith("r_kp_")]  # the right arm's position gains
            ax[1].plot(b["t"], np.mean([b[c] for c in kp], axis=0), color=col, lw=1.5, label=label)
        ax[1].set_ylabel("stiffness [1/s^2]")
        ax[1].legend(fontsize=7)
        for name, a, b, col in (("fixed", a_f, b_f, BLUE), ("variable", a_v, b_v, RED)):
            n = min(len(a["t"]), len(b["t"]))
            d = block(b, pos("r"))[:n] - block(a, pos("r"))[:n]
            ax[2].plot(b["t"][:n], 1000 * np.linalg.norm(d, axis=-1), color=col, lw=1.5, label=name)
        ax[2].set_ylabel("deviation [mm]")
        ax[2].set_xlabel("t [s]")
        ax[2].legend(fontsize=7)
        for a in ax:
            for ph, (t0, t1) in vi["phases_s"].items():
                a.axvspan(t0, t1, color="0.9" if ph == "varied" else "0.8")
        fig.suptitle(f"Variable impedance: {vi['push_N']:g} N pushes on the right arm where the demonstrations varied "
                     "(light) and agreed (dark)", fontsize=10)
        save(fig, "fig_variable_impedance.png",
             "Variable impedance: demonstrations' spread, right-arm stiffness, deviation under the pushes")

    for f in (fig_position, fig_orientation, fig_perturbation_position, fig_perturbation_orientation,
              fig_extrapolation_euler, fig_relevance, fig_snapshots, fig_topview, fig_variable_impedance):
        try:
            f()
        except (TypeError, KeyError, IndexError, ValueError, AttributeError) as e:  # a failed run has no log
            print(f"[experiments] figure skipped ({f.__name__}): {e!r}", flush=True)
            plt.close("all")
    with open(os.path.join(out, "figures.tsv"), "w") as f:
        f.writelines(f"{name}\t{caption}\n" for name, caption in figs)


if __name__ == "__main__":
    main()
