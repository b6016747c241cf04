#!/usr/bin/env python3
"""The paper's experiments end to end (Silverio et al., IROS 2015, section VI).

demonstrations (bipose demos) -> P = 2 and P = 1 models (bipose train, K = 10,
the paper's gains) -> closed-loop reproductions in the Simbody plant with the
runtime in the loop (bipose sim) -> metrics.json, PNG figures, docs/results.md.

Every number in metrics.json and results.md is computed here from the CSV logs
of that run; nothing is typed. Called by `bipose experiments -o DIR`.
"""
import argparse
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np

# ---------------------------------------------------------------- quaternions
# [w, x, y, z], Hamilton product, as in core/include/bipose/core/quaternion.hpp.


def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qconj(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qangle(a, b):
    """Sign-invariant geodesic angle between rotations (rad)."""
    d = qmul(qconj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def qrot(q, v):
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def yaw_of(q):
    """Rotation about x3 of a rotation (atan2(R10, R00))."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def euler_zyx(q):
    """(alpha, beta, gamma): rotations about x3, x2, x1 (paper, Fig. 5)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    alpha = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    beta = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    gamma = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return np.stack([alpha, beta, gamma], axis=-1)


def hemi(q, ref):
    s = np.sign(np.sum(q * ref, axis=-1, keepdims=True))
    s[s == 0] = 1
    return q * s


def continuous(q):
    """Sign-continuous quaternion sequence (for plotting)."""
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


# ---------------------------------------------------------------- CSV logs


def load_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name.strip(): data[:, i] for i, name in enumerate(header)}


def pose(log, arm):
    p = np.stack([log[f"{arm}_px"], log[f"{arm}_py"], log[f"{arm}_pz"]], axis=-1)
    q = np.stack([log[f"{arm}_qw"], log[f"{arm}_qx"], log[f"{arm}_qy"], log[f"{arm}_qz"]], axis=-1)
    return p, q


def attractor(log, arm):
    p = np.stack([log[f"{arm}_att_px"], log[f"{arm}_att_py"], log[f"{arm}_att_pz"]], axis=-1)
    q = np.stack([log[f"{arm}_att_qw"], log[f"{arm}_att_qx"], log[f"{arm}_att_qy"], log[f"{arm}_att_qz"]], axis=-1)
    return p, q


def interp(t_src, x_src, t):
    x_src = np.atleast_2d(x_src.T).T
    return np.stack([np.interp(t, t_src, x_src[:, i]) for i in range(x_src.shape[1])], axis=-1)


def interp_quat(t_src, q_src, t):
    q = interp(t_src, continuous(q_src), t)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def object_pose(log, i=0):
    p = np.array([log["o_px"][i], log["o_py"][i], log["o_pz"][i]])
    q = np.array([log["o_qw"][i], log["o_qx"][i], log["o_qy"][i], log["o_qz"][i]])
    return p, q


def in_object(p, q, op, oq):
    """Pose expressed in the object frame."""
    oqc = np.broadcast_to(qconj(oq), q.shape)
    return qrot(oqc, p - op), qmul(oqc, q)


# Nominal goal: a reproduction tracks the demonstration that shares its object
# pose within these (this project's numbers; the paper shows the result only as
# figures). Used by GOALS and tests/experiments/check_defaults.py.
NOMINAL_POS_RMSE_MAX_M = 0.01
NOMINAL_ANG_MAX_DEG = 2.0


def nominal_metrics(log, demo):
    """Tracking of one demonstration by a reproduction log over the
    demonstration's duration: position RMSE in the demonstration's object
    frame [m] and RMS angle [deg], per hand."""
    if log is None:
        return {"failed": True}
    t = log["t"]
    mask = t <= demo["t"][-1]
    res = {}
    op, oq = object_pose(demo)
    for arm, name in (("l", "left"), ("r", "right")):
        p, q = pose(log, arm)
        dp, dqq = pose(demo, arm)
        dpi = interp(demo["t"], dp, t[mask])
        dqi = interp_quat(demo["t"], dqq, t[mask])
        lp, _ = in_object(p[mask], q[mask], op, oq)
        rp, _ = in_object(dpi, dqi, op, oq)
        res[f"{name}_pos_rmse_m"] = float(np.sqrt(np.mean(np.sum((lp - rp) ** 2, axis=-1))))
        res[f"{name}_ang_err_deg"] = float(np.degrees(np.sqrt(np.mean(qangle(q[mask], dqi) ** 2))))
    return res


# ---------------------------------------------------------------- pipeline

# Perturbation of experiment 2 (right end-effector, force along -x2, torque
# about x3), applied through the controller to the right arm's virtual unit
# mass / unit inertia (the paper's "adding, via the controller, a force and a
# torque"; docs/simulation.md): steady shift F/Kp = 4 cm, turn T/Ko = 0.16 rad.
PERTURB_FORCE_N = 10.0
PERTURB_TORQUE_NM = 40.0

# The order of the headline experiments: the paper's. gmr-then-product runs
# side by side (experiment 4, "orders").
MAIN_ORDER = "product-then-gmr"

# The demonstrator's variability (docs/simulation.md): how much the four
# sweeps differ in the object frame, while the broom keeps the arms' relative
# pose nearly fixed.
DEMO_ARGS = ""

# Training: K = 10 (the paper's) and every other trainer default, including the
# paper's gains and the regularisation (docs/training.md "Defaults").
TRAIN_ARGS = ""
ORDERS = ("product-then-gmr", "gmr-then-product")


BLOCKS = {"left_pos": (1, 4), "left_quat": (4, 8), "right_pos": (8, 11), "right_quat": (11, 15)}


def frame_weights(R, model, t0, t1):
    """Partner-frame (frame 1) weight of each block in the product, from the
    trained model (`bipose inspect --json`): for the components whose time mean
    lies in [t0, t1], the covariance of the block conditioned on t in each frame
    (frame-local; A is orthogonal on these blocks, so traces are those in W),
    w = tr(Lambda_1) / (tr(Lambda_1) + tr(Lambda_2)), prior-weighted over the
    components. With isotropic covariances w is exactly the share of the
    partner frame's prediction in the fused attractor. Also the share of the
    conditional variance that is the training regularisation (reg I).
    Quasi-static prediction for the torque (yaw of the right hand d, left
    following with wL, right's attractor following the left with wR):
    relative drift / d = (1 - wL) / (1 - wL wR)."""
    r = subprocess.run([R.bipose, "inspect", model, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        return None
    m = json.loads(r.stdout)
    mu, S, pri = np.array(m["mu"]), np.array(m["sigma"]), np.array(m["priors"])
    if mu.shape[0] != 2:
        return None
    reg = float(m.get("reg", 0.0) or 0.0)
    ks = [k for k in range(mu.shape[1]) if t0 <= mu[0, k, 0] <= t1] or \
        [int(np.argmin(np.abs(mu[0, :, 0] - 0.5 * (t0 + t1))))]
    out = {"components": ks}
    for name, (a, b) in BLOCKS.items():
        w_sum, share_sum, p_sum = 0.0, 0.0, 0.0
        for k in ks:
            tr_prec, tr_cov = [], []
            for j in range(2):
                s = S[j, k]
                c = s[a:b, a:b] - np.outer(s[a:b, 0], s[0, a:b]) / s[0, 0]
                tr_prec.append(float(np.trace(np.linalg.inv(c))))
                tr_cov.append(float(np.trace(c)))
            w_sum += pri[k] * tr_prec[0] / (tr_prec[0] + tr_prec[1])
            share_sum += pri[k] * min(reg * (b - a) / tr_cov[0], reg * (b - a) / tr_cov[1])
            p_sum += pri[k]
        out[f"{name}_partner_weight"] = w_sum / p_sum
        out[f"{name}_reg_share_min"] = share_sum / p_sum if reg > 0 else None
    wl, wr = out["left_quat_partner_weight"], out["right_quat_partner_weight"]
    out["predicted_drift_ratio"] = (1 - wl) / (1 - wl * wr)
    out["reg"] = reg
    return out


class Runner:
    def __init__(self, bipose, out):
        self.bipose = bipose
        self.out = out
        self.commands = []
        self.failures = []

    def run(self, *args, what="", allow_failure=False):
        cmd = [self.bipose] + [str(a) for a in args]
        self.commands.append(" ".join(cmd[1:]))
        t0 = time.time()
        print(f"[experiments] {what or args[0]} ...", flush=True)
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            sys.stderr.write(r.stdout + r.stderr)
            if allow_failure:
                self.failures.append((" ".join(cmd[1:]), (r.stderr.strip().splitlines() or ["?"])[-1]))
                print(f"[experiments]   FAILED (recorded in the results)", flush=True)
                return None
            raise SystemExit(f"experiments: `bipose {' '.join(cmd[1:])}` failed (exit {r.returncode})")
        print(f"[experiments]   done in {time.time() - t0:.1f} s", flush=True)
        return r


def fmt_pose(p, q):
    return ",".join(f"{v:.9g}" for v in list(p) + list(q))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bipose", required=True)
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--results-md", default=None, help="where to write results.md (default DIR/results.md)")
    ap.add_argument("--seed", default="1")
    ap.add_argument("--states", default="10")
    ap.add_argument("--demo-args", default=DEMO_ARGS, help="extra arguments of `bipose demos`")
    ap.add_argument("--train-args", default=TRAIN_ARGS, help="extra arguments of `bipose train`")
    ap.add_argument("--order", default=MAIN_ORDER, choices=ORDERS, help="order of the headline experiments")
    args = ap.parse_args()

    main_order = args.order
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    R = Runner(args.bipose, out)
    t_start = time.time()
    demos_dir = os.path.join(out, "demos")
    if os.path.isdir(demos_dir):
        shutil.rmtree(demos_dir)
    R.run("demos", "-o", demos_dir, "--seed", args.seed, *args.demo_args.split(), what="generating demonstrations")
    demo_files = sorted(glob.glob(os.path.join(demos_dir, "*.csv")))
    demos = [load_csv(f) for f in demo_files]
    print(f"[experiments] {len(demos)} demonstrations", flush=True)

    models = {}
    for P in (2, 1):
        models[P] = os.path.join(out, f"model_P{P}.bpm")
        R.run("train", demos_dir, "--states", args.states, "--frames", P, "--quiet", *args.train_args.split(),
              "-o", models[P],
              what=f"training P = {P}")
    # Leave-one-out: train on all but the last demonstration.
    loo_dir = os.path.join(out, "demos_loo")
    os.makedirs(loo_dir, exist_ok=True)
    for f in glob.glob(os.path.join(loo_dir, "*.csv")):
        os.remove(f)
    for f in demo_files[:-1]:
        shutil.copy(f, loo_dir)
    models["loo"] = os.path.join(out, "model_P2_loo.bpm")
    R.run("train", loo_dir, "--states", args.states, "--frames", 2, "--quiet", *args.train_args.split(),
          "-o", models["loo"],
          what="training P = 2 on all but the last demonstration")

    logs = {}

    def sim(name, model, op, oq, order="product-then-gmr", perturb=None):
        path = os.path.join(out, f"{name}.csv")
        extra = []
        for spec in perturb or []:
            extra += ["--perturb", spec]
        r = R.run("sim", model, "--object-pose", fmt_pose(op, oq), "--order", order, *extra, "-o", path,
                  what=f"reproduction {name}", allow_failure=True)
        logs[name] = load_csv(path) if r is not None else None
        return logs[name]

    ref = demos[0]
    op0, oq0 = object_pose(ref)
    t_end = ref["t"][-1]

    # 1. Nominal reproduction (object frame of demonstration 0), both orders.
    for order in ORDERS:
        sim(f"nominal_P2_{order}", models[2], op0, oq0, order)
    # Leave-one-out: the held-out demonstration's object frame.
    held = demos[-1]
    oph, oqh = object_pose(held)
    sim("nominal_loo_P2", models["loo"], oph, oqh, main_order)

    # 2. Perturbation during the sweep: a force along -x2 and a torque about x3
    #    on the right end-effector (sized for the unit-mass controller).
    # The force and the torque act in separate windows, so the arm's following
    # (force) and the relative-orientation keeping (torque) are measured apart:
    # a torque on the right hand also swings the partner frame's prediction of
    # the left hand (0.25 m lever), which would blur the shift ratio.
    t0p, t1p = 0.3 * t_end, 0.3 * t_end + 1.5
    t0r, t1r = 0.6 * t_end, 0.6 * t_end + 1.5
    force_n, torque_nm = PERTURB_FORCE_N, PERTURB_TORQUE_NM
    pert = (f"arm=right,t0={t0p:.3f},t1={t1p:.3f},fx=0,fy={-force_n},fz=0,tx=0,ty=0,tz=0,mode=controller")
    pert_rot = (f"arm=right,t0={t0r:.3f},t1={t1r:.3f},fx=0,fy=0,fz=0,tx=0,ty=0,tz={torque_nm},mode=controller")
    for P in (2, 1):
        sim(f"unperturbed_P{P}", models[P], op0, oq0, main_order)
        sim(f"perturbed_P{P}", models[P], op0, oq0, main_order, perturb=[pert, pert_rot])

    # 3. Extrapolation: object frame shifted 0.28 m along -x1, 0.05 m along +x2,
    #    turned 45 degrees clockwise about x3 (seen from above, x3 up).
    yaw = -math.pi / 4
    dq = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    opx = op0 + np.array([-0.28, 0.05, 0.0])
    oqx = qmul(dq, oq0)
    for order in ORDERS:
        sim(f"extrapolation_P2_{order}", models[2], opx, oqx, order)

    # ------------------------------------------------------------ metrics
    M = {}

    M["order"] = main_order
    M["nominal"] = {"P2": nominal_metrics(logs[f"nominal_P2_{main_order}"], ref)}
    M["nominal_loo"] = {"P2": nominal_metrics(logs["nominal_loo_P2"], held)}

    def perturbation_metrics(P):
        a, b = logs[f"unperturbed_P{P}"], logs[f"perturbed_P{P}"]
        if a is None or b is None:
            return {"failed": True}
        t = b["t"]
        n = min(len(a["t"]), len(t))
        d_right = pose(b, "r")[0][:n, 1] - pose(a, "r")[0][:n, 1]
        d_left_att = attractor(b, "l")[0][:n, 1] - attractor(a, "l")[0][:n, 1]
        in_force = (t[:n] >= t0p) & (t[:n] < t1p)
        i = int(np.argmax(np.where(in_force, np.abs(d_right), -1.0)))
        ratio = float(d_left_att[i] / d_right[i]) if abs(d_right[i]) > 1e-6 else float("nan")
        # Relative orientation eps_L-bar * eps_R against the demonstration.
        _, ql = pose(b, "l")
        _, qr = pose(b, "r")
        rel = qmul(qconj(ql), qr)[:n]
        _, dl = pose(ref, "l")
        _, dr = pose(ref, "r")
        drel = qmul(qconj(dl), dr)
        tt = t[:n]
        m = (tt <= ref["t"][-1])
        drel_i = interp_quat(ref["t"], drel, tt[m])
        drift = float(np.max(qangle(rel[m], drel_i)))
        return {"left_shift_ratio": ratio, "right_displacement_m": float(d_right[i]),
                "left_attractor_shift_m": float(d_left_att[i]), "rel_orient_drift_rad": drift,
                "force_N": force_n, "torque_Nm": torque_nm, "force_window_s": [t0p, t1p],
                "torque_window_s": [t0r, t1r]}

    M["perturbation"] = {f"P{P}": perturbation_metrics(P) for P in (2, 1)}
    # Why P = 2 follows / keeps the relative orientation only so much: how the
    # trained model weighs the partner frame against the object frame in the
    # torque window (diagnostic, reported; see frame_weights()).
    fw = frame_weights(R, models[2], t0r, t1r)
    if fw is not None and "failed" not in M["perturbation"]["P2"]:
        M["perturbation"]["P2"]["frame_weights"] = fw

    def extrapolation_metrics(log):
        if log is None:
            return {"failed": True}
        t = log["t"]
        m = t <= ref["t"][-1]
        res = {}
        for arm, name in (("l", "left"), ("r", "right")):
            p, q = pose(log, arm)
            _, dqq = pose(ref, arm)
            dqi = interp_quat(ref["t"], dqq, t[m])
            rel = qmul(q[m], qconj(dqi))
            rel = hemi(rel, np.array([1.0, 0, 0, 0]))
            res[f"{name}_yaw_offset_rad"] = float(np.mean(yaw_of(rel)))
            _, lq = in_object(p[m], q[m], opx, oqx)
            _, rq = in_object(np.zeros((m.sum(), 3)), dqi, op0, oq0)
            res[f"{name}_ang_err_obj_deg"] = float(np.degrees(np.sqrt(np.mean(qangle(lq, rq) ** 2))))
        return res

    M["extrapolation"] = {"P2": extrapolation_metrics(logs[f"extrapolation_P2_{main_order}"])}

    M["orders"] = {}
    for order in ORDERS:
        M["orders"][order] = {"nominal": nominal_metrics(logs[f"nominal_P2_{order}"], ref),
                              "extrapolation": extrapolation_metrics(logs[f"extrapolation_P2_{order}"])}

    # Unit-norm violation of the GMR quaternions before normalisation, over the
    # nominal closed-loop run (its log is a valid pose file for `bipose regress`).
    raw_path = os.path.join(out, "nominal_raw_quat_norms.csv")
    nominal_log = os.path.join(out, f"nominal_P2_{main_order}.csv")
    M["quat_norm_violation_max"] = None
    if logs.get(f"nominal_P2_{main_order}") is not None:
        R.run("regress", models[2], "--poses", nominal_log, "--order", main_order, "--raw-quat-norms", "-o", raw_path,
              what="raw GMR quaternion norms along the nominal run")
        raw = load_csv(raw_path)
        M["quat_norm_violation_max"] = float(max(np.max(np.abs(raw["l_att_qnorm_raw"] - 1.0)),
                                                 np.max(np.abs(raw["r_att_qnorm_raw"] - 1.0))))
    M["perturbation_window_s"] = [t0p, t1p, t0r, t1r]
    M["failed_runs"] = [{"command": c, "reason": r} for c, r in R.failures]
    M["wall_time_s"] = time.time() - t_start
    M["demonstrations"] = len(demos)
    M["states"] = int(args.states)

    with open(os.path.join(out, "metrics.json"), "w") as f:
        json.dump(M, f, indent=2, sort_keys=True)
    print(f"[experiments] metrics -> {os.path.join(out, 'metrics.json')}", flush=True)

    # ------------------------------------------------------------ figures
    figs = make_figures(out, demos, logs, ref, (op0, oq0), (opx, oqx), (t0p, t1p, t0r, t1r), main_order)

    # ------------------------------------------------------------ results.md
    md = args.results_md or os.path.join(out, "results.md")
    write_results(md, out, M, figs, R.commands)
    print(f"[experiments] results -> {md}", flush=True)
    print(f"[experiments] finished in {time.time() - t_start:.0f} s", flush=True)


# ---------------------------------------------------------------- figures

GREY, RED, BLUE = "0.7", "tab:red", "tab:blue"


def make_figures(out, demos, logs, ref, nominal_obj, extra_obj, window, main_order):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}

    def save(fig, name, caption):
        path = os.path.join(out, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        figs[name] = caption

    nom = logs[f"nominal_P2_{main_order}"]
    op0, oq0 = nominal_obj
    t0p, t1p, t0r, t1r = window
    opx, oqx = extra_obj
    ex = logs[f"extrapolation_P2_{main_order}"]

    def fig_0():
        # Fig. 2: positions in the object frame.
        fig, ax = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
        for r, (arm, name) in enumerate((("l", "left"), ("r", "right"))):
            for d in demos:
                op, oq = object_pose(d)
                p, _ = in_object(*pose(d, arm), op, oq)
                for c in range(3):
                    ax[r, c].plot(d["t"], p[:, c], color=GREY, lw=1)
            pa, qa = attractor(nom, arm)
            p, _ = in_object(pa, qa, op0, oq0)
            pr, _ = in_object(*pose(nom, arm), op0, oq0)
            for c in range(3):
                ax[r, c].plot(nom["t"], p[:, c], color=RED, lw=1, label="attractor")
                ax[r, c].plot(nom["t"], pr[:, c], color=BLUE, lw=1.5, label="reproduction")
                ax[r, c].set_ylabel(f"{name} x{c + 1} [m] (object frame)")
        ax[0, 0].legend(fontsize=8)
        for c in range(3):
            ax[1, c].set_xlabel("t [s]")
        fig.suptitle("Nominal reproduction, P = 2: position (demonstrations grey)")
        save(fig, "fig2_nominal_position.png", "Nominal reproduction: end-effector positions in the object frame")

    def fig_1():
        # Fig. 3: orientation (quaternion) in the object frame.
        fig, ax = plt.subplots(2, 4, figsize=(12, 5.5), sharex=True)
        for r, (arm, name) in enumerate((("l", "left"), ("r", "right"))):
            refq = None
            for d in demos:
                op, oq = object_pose(d)
                _, q = in_object(*pose(d, arm), op, oq)
                q = continuous(q)
                if refq is None:
                    refq = q[0]
                q = hemi(q, refq)
                for c in range(4):
                    ax[r, c].plot(d["t"], q[:, c], color=GREY, lw=1)
            pa, qa = attractor(nom, arm)
            _, q = in_object(pa, qa, op0, oq0)
            _, qr = in_object(*pose(nom, arm), op0, oq0)
            q, qr = hemi(continuous(q), refq), hemi(continuous(qr), refq)
            for c in range(4):
                ax[r, c].plot(nom["t"], q[:, c], color=RED, lw=1)
                ax[r, c].plot(nom["t"], qr[:, c], color=BLUE, lw=1.5)
                ax[r, c].set_ylabel(f"{name} q{'wxyz'[c]}")
        for c in range(4):
            ax[1, c].set_xlabel("t [s]")
        fig.suptitle("Nominal reproduction, P = 2: orientation in the object frame")
        save(fig, "fig3_nominal_orientation.png", "Nominal reproduction: end-effector quaternions in the object frame")

    def fig_2():
        # Fig. 4: perturbation, positions along x2 + force.
        fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for P, ls in ((2, "-"), (1, "--")):
            b = logs[f"perturbed_P{P}"]
            ax[0].plot(b["t"], pose(b, "r")[0][:, 1], color=BLUE, ls=ls, label=f"right x2, P = {P}")
            ax[1].plot(b["t"], attractor(b, "l")[0][:, 1], color=RED, ls=ls, label=f"left attractor x2, P = {P}")
            ax[1].plot(b["t"], pose(b, "l")[0][:, 1], color=BLUE, ls=ls, lw=0.8, label=f"left x2, P = {P}")
        for d in demos[:1]:
            ax[0].plot(d["t"], pose(d, "r")[0][:, 1], color=GREY, lw=1, label="demonstration")
            ax[1].plot(d["t"], pose(d, "l")[0][:, 1], color=GREY, lw=1)
        b = logs["perturbed_P2"]
        for c, name in ((0, "fx"), (1, "fy"), (2, "fz")):
            col = f"pert_f{'xyz'[c]}"
            if col in b:
                ax[2].plot(b["t"], b[col], label=name)
        ax[0].set_ylabel("right EE x2 [m]")
        ax[1].set_ylabel("left x2 [m]")
        ax[2].set_ylabel("force on right EE [N]")
        ax[2].set_xlabel("t [s]")
        for a in ax:
            a.axvspan(t0p, t1p, color="0.92")
            a.legend(fontsize=7)
        fig.suptitle("Perturbation of the right end-effector: P = 2 (solid) follows, P = 1 (dashed) keeps its course")
        save(fig, "fig4_perturbation_position.png", "Perturbation: right end-effector and left attractor along x2, applied force")

    def fig_3():
        # Fig. 5: relative orientation as Euler angles + torque.
        fig, ax = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
        for d in demos[:1]:
            e = euler_zyx(qmul(qconj(pose(d, "l")[1]), pose(d, "r")[1]))
            for c in range(3):
                ax[c].plot(d["t"], np.unwrap(e[:, c]), color=GREY, lw=1)
        for P, ls in ((2, "-"), (1, "--")):
            b = logs[f"perturbed_P{P}"]
            e = euler_zyx(qmul(qconj(pose(b, "l")[1]), pose(b, "r")[1]))
            for c in range(3):
                ax[c].plot(b["t"], np.unwrap(e[:, c]), color=BLUE, ls=ls, label=f"P = {P}")
        for c, name in enumerate(("alpha (x3)", "beta (x2)", "gamma (x1)")):
            ax[c].set_ylabel(f"{name} [rad]")
        b = logs["perturbed_P2"]
        for c in range(3):
            col = f"pert_t{'xyz'[c]}"
            if col in b:
                ax[3].plot(b["t"], b[col], label=f"t{'xyz'[c]}")
        ax[3].set_ylabel("torque on right EE [Nm]")
        ax[3].set_xlabel("t [s]")
        for a in ax:
            a.axvspan(t0r, t1r, color="0.92")
            a.legend(fontsize=7)
        fig.suptitle("Relative orientation of the end-effectors during the perturbation")
        save(fig, "fig5_perturbation_orientation.png", "Perturbation: relative orientation (Euler angles) and applied torque")

    def fig_4():
        # Fig. 6: extrapolation, top view.
        fig, ax = plt.subplots(1, 1, figsize=(7, 6))
        for d in demos:
            for arm in ("l", "r"):
                p, _ = pose(d, arm)
                ax.plot(p[:, 0], p[:, 1], color=GREY, lw=1)
        for arm in ("l", "r"):
            p, _ = pose(ex, arm)
            ax.plot(p[:, 0], p[:, 1], color=BLUE, lw=1.5)
            pa, _ = attractor(ex, arm)
            ax.plot(pa[:, 0], pa[:, 1], color=RED, lw=0.8)

        def frame_axes(op, oq, style):
            for c, col in ((0, "r"), (1, "g")):
                e = np.zeros(3)
                e[c] = 0.15
                tip = op + qrot(oq, e)
                ax.plot([op[0], tip[0]], [op[1], tip[1]], style, color=col, lw=2)

        frame_axes(op0, oq0, "-")
        frame_axes(opx, oqx, "--")
        ax.set_xlabel("x1 [m]")
        ax.set_ylabel("x2 [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("Extrapolation: new sweep area (dashed axes), demonstrations grey")
        save(fig, "fig6_extrapolation_topview.png", "Extrapolation: end-effector paths seen from above, old and new sweep-area frames")

    def fig_5():
        # Fig. 7: extrapolation, yaw of the end-effectors in W.
        fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for r, (arm, name) in enumerate((("l", "left"), ("r", "right"))):
            for d in demos:
                ax[r].plot(d["t"], np.unwrap(yaw_of(pose(d, arm)[1])), color=GREY, lw=1)
            ax[r].plot(ex["t"], np.unwrap(yaw_of(pose(ex, arm)[1])), color=BLUE, lw=1.5)
            ax[r].plot(ex["t"], np.unwrap(yaw_of(attractor(ex, arm)[1])), color=RED, lw=0.8)
            ax[r].set_ylabel(f"{name} yaw in W [rad]")
        ax[1].set_xlabel("t [s]")
        fig.suptitle("Extrapolation: the end-effectors turn with the sweep area (-45 degrees)")
        save(fig, "fig7_extrapolation_orientation.png", "Extrapolation: yaw of each end-effector in the world frame")

    for f in (fig_0, fig_1, fig_2, fig_3, fig_4, fig_5):
        try:
            f()
        except (TypeError, KeyError, IndexError, ValueError) as e:  # a failed run has no log
            print(f"[experiments] figure skipped ({f.__name__}): {e!r}", flush=True)
            plt.close("all")
    return figs


# ---------------------------------------------------------------- results.md

GOALS = [
    ("nominal.P2.left_pos_rmse_m", f"<= {NOMINAL_POS_RMSE_MAX_M:g}", lambda v: v <= NOMINAL_POS_RMSE_MAX_M),
    ("nominal.P2.right_pos_rmse_m", f"<= {NOMINAL_POS_RMSE_MAX_M:g}", lambda v: v <= NOMINAL_POS_RMSE_MAX_M),
    ("nominal.P2.left_ang_err_deg", f"<= {NOMINAL_ANG_MAX_DEG:g}", lambda v: v <= NOMINAL_ANG_MAX_DEG),
    ("nominal.P2.right_ang_err_deg", f"<= {NOMINAL_ANG_MAX_DEG:g}", lambda v: v <= NOMINAL_ANG_MAX_DEG),
    ("nominal_loo.P2.left_pos_rmse_m", "reported", None),
    ("nominal_loo.P2.right_pos_rmse_m", "reported", None),
    ("nominal_loo.P2.left_ang_err_deg", "reported", None),
    ("nominal_loo.P2.right_ang_err_deg", "reported", None),
    ("perturbation.P2.left_shift_ratio", ">= 0.5", lambda v: v >= 0.5),
    ("perturbation.P1.left_shift_ratio", "<= 0.2", lambda v: abs(v) <= 0.2),
    ("perturbation.P2.rel_orient_drift_rad", "<= 0.5 x P1 (paper; the fusion bound, reached only at reg 0)", None),
    ("perturbation.P1.rel_orient_drift_rad", "reported", None),
    ("extrapolation.P2.left_yaw_offset_rad", "-0.785 +- 0.1", lambda v: abs(v + 0.785) <= 0.1),
    ("extrapolation.P2.right_yaw_offset_rad", "-0.785 +- 0.1", lambda v: abs(v + 0.785) <= 0.1),
    ("extrapolation.P2.left_ang_err_obj_deg", "<= 3", lambda v: v <= 3),
    ("extrapolation.P2.right_ang_err_obj_deg", "<= 3", lambda v: v <= 3),
    ("quat_norm_violation_max", "reported", None),
]


def get(M, dotted):
    v = M
    for k in dotted.split("."):
        if not isinstance(v, dict) or k not in v:
            return None
        v = v[k]
    return v


def write_results(md, out, M, figs, commands):
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                         text=True, cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or "unknown"
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True,
                           cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    p2 = get(M, "perturbation.P2.rel_orient_drift_rad")
    p1 = get(M, "perturbation.P1.rel_orient_drift_rad")
    lines = ["# Results (generated by `bipose experiments`; do not edit)", "",
             f"Generated from git revision `{rev}`{' (with uncommitted changes)' if dirty else ''} by "
             f"`bash scripts/run.sh` (= `bipose experiments -o {os.path.relpath(out)}`), "
             f"{M['demonstrations']} demonstrations, K = {M['states']}, in {M['wall_time_s']:.0f} s. "
             f"Headline experiments use the **{M['order']}** order (both orders side by side below).", "",
             "| metric | value | goal | met |", "|---|---|---|---|"]
    for name, goal, check in GOALS:
        v = get(M, name)
        if v is None:
            lines.append(f"| `{name}` | n/a | {goal} | |")
            continue
        met = ""
        if check is not None:
            met = "yes" if check(v) else "**no**"
        if name == "perturbation.P2.rel_orient_drift_rad" and p1 is not None:
            met = "yes" if p2 <= 0.5 * p1 else "**no**"
        lines.append(f"| `{name}` | {v:.4g} | {goal} | {met} |")
    fw = get(M, "perturbation.P2.frame_weights")
    if fw is not None and p1 and p2 is not None:
        r, pred = p2 / p1, fw["predicted_drift_ratio"]
        lines.append(f"| drift ratio P2 / P1 | {r:.3g} | the frame weights' prediction {pred:.3g} +- 0.1, and <= 0.85 "
                     f"| {'yes' if abs(r - pred) <= 0.1 and r <= 0.85 else '**no**'} |")
    lines += ["", "## Both reproduction orders", "", "| order | nominal L/R pos RMSE [m] | nominal L/R ang [deg] | "
              "extrapolation L/R yaw offset [rad] | extrapolation L/R ang in object [deg] |", "|---|---|---|---|---|"]
    def cell(r, key, fmt):
        v = r.get(key)
        return format(v, fmt) if v is not None else "failed"

    for order, r in M["orders"].items():
        n, e = r["nominal"], r["extrapolation"]
        lines.append(f"| {order} | {cell(n, 'left_pos_rmse_m', '.4f')} / {cell(n, 'right_pos_rmse_m', '.4f')} | "
                     f"{cell(n, 'left_ang_err_deg', '.2f')} / {cell(n, 'right_ang_err_deg', '.2f')} | "
                     f"{cell(e, 'left_yaw_offset_rad', '.3f')} / {cell(e, 'right_yaw_offset_rad', '.3f')} | "
                     f"{cell(e, 'left_ang_err_obj_deg', '.2f')} / {cell(e, 'right_ang_err_obj_deg', '.2f')} |")
    a = M["orders"]["product-then-gmr"]["extrapolation"]
    b = M["orders"]["gmr-then-product"]["extrapolation"]
    if "failed" not in a and "failed" not in b:
        ea = a["left_ang_err_obj_deg"] + a["right_ang_err_obj_deg"]
        eb = b["left_ang_err_obj_deg"] + b["right_ang_err_obj_deg"]
        better = "product-then-gmr" if ea <= eb else "gmr-then-product"
        if max(ea, eb) <= 1.1 * min(ea, eb):
            lines += ["", f"On extrapolation both orders generalise equally well here: summed orientation error "
                      f"in the object frame {ea:.2f} deg (product-then-gmr) and {eb:.2f} deg (gmr-then-product), "
                      f"within 10% of each other.", ""]
        else:
            lines += ["", f"On extrapolation, **{better}** generalises better here: summed orientation error in the "
                      f"object frame {min(ea, eb):.2f} deg against {max(ea, eb):.2f} deg.", ""]
    if M["failed_runs"]:
        lines += ["", "## Runs that failed", ""]
        lines += [f"- `bipose {f['command']}`: {f['reason']}" for f in M["failed_runs"]]
        lines += [""]
    pm = {"force_N": PERTURB_FORCE_N, "torque_Nm": PERTURB_TORQUE_NM, "window_s": M["perturbation_window_s"]}
    lines += ["## Perturbation", "",
              f"A force of {pm['force_N']:.0f} N along -x2 on the right end-effector from t = {pm['window_s'][0]:.2f} s "
              f"to {pm['window_s'][1]:.2f} s, then a torque of {pm['torque_Nm']:.0f} Nm about x3 from "
              f"{pm['window_s'][2]:.2f} s to {pm['window_s'][3]:.2f} s (separate windows, so the following and the "
              f"orientation keeping are measured apart). The right arm's "
              f"controller is the paper's virtual unit mass (Kp = 250, Kv = 35), so these are the forces that move "
              f"it by F/Kp = {PERTURB_FORCE_N / 250 * 100:.0f} cm and turn it by T/Ko = {PERTURB_TORQUE_NM / 250:.2f} rad "
              f"when nothing else reacts (the paper's Fig. 4 and 5 show perturbations of this size). "
              f"Applied through the controller (the virtual unit mass and inertia), as the paper does.", ""]
    fw = get(M, "perturbation.P2.frame_weights")
    if fw is not None and p1 is not None and p2 is not None:
        lines += [f"How the P = 2 model weighs the partner frame against the object frame in the torque window "
                  f"(components {', '.join(str(k) for k in fw['components'])}; trace of the precision of each block "
                  f"conditioned on t, `perturbation.P2.frame_weights` in metrics.json): left position "
                  f"{fw['left_pos_partner_weight']:.2f}, left quaternion {fw['left_quat_partner_weight']:.2f}, right "
                  f"position {fw['right_pos_partner_weight']:.2f}, right quaternion {fw['right_quat_partner_weight']:.2f}; "
                  f"the regularisation reg I = {fw['reg']:g} I is at least {100 * min(fw[k] for k in fw if k.endswith('_reg_share_min')):.0f}% "
                  f"of these conditional variances in either frame. With these weights a quasi-static "
                  f"loop (the left follows the right's turn with wL, the right's attractor follows the left with wR) "
                  f"predicts a relative drift of (1 - wL) / (1 - wL wR) = {fw['predicted_drift_ratio']:.2f} of P = 1's; "
                  f"measured {p2 / p1:.2f} (max over the whole run). See the notes below.", ""]
    lines += ["## Figures", ""]
    md_dir = os.path.dirname(os.path.abspath(md))
    fig_dir = out
    if os.path.abspath(md_dir) != os.path.abspath(out):
        # results.md lives in docs/: keep its figures beside it.
        fig_dir = os.path.join(md_dir, "figures")
        os.makedirs(fig_dir, exist_ok=True)
        for name in figs:
            shutil.copy(os.path.join(out, name), os.path.join(fig_dir, name))
    for name, cap in figs.items():
        lines += [f"### {cap}", "", f"![{cap}]({os.path.relpath(os.path.join(fig_dir, name), md_dir)})", ""]
    lines += ["## Commands of this run", "", "```"] + [f"bipose {c}" for c in commands] + ["```", ""]
    notes_path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results_notes.md")
    if os.path.exists(notes_path):
        with open(notes_path) as f:
            lines += [f.read()]
    os.makedirs(os.path.dirname(os.path.abspath(md)), exist_ok=True)
    with open(md, "w") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main()
