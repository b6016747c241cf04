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
    """Columns by name: numbers as float arrays, word columns (a sim log's status,
    loop_state, gain_source names) as string arrays."""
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


# The bimanual schema (CSV columns, orders, the tools' defaults) as the C++
# defines it, read from `bipose schema --json` by load_schema() before anything
# else runs; nothing of it is restated here.
SCHEMA = None
POSE_FIELDS = DEMO_COLUMNS = ATTRACTOR_COLUMNS = ORDERS = None
VI_SIGMA_POS_DEFAULT_M = None


def load_schema(bipose):
    """Reads `bipose schema --json` into the module's schema names."""
    global SCHEMA, POSE_FIELDS, DEMO_COLUMNS, ATTRACTOR_COLUMNS, ORDERS, VI_SIGMA_POS_DEFAULT_M
    r = subprocess.run([bipose, "schema", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise SystemExit(f"experiments: `{bipose} schema --json` failed (exit {r.returncode}): {r.stderr.strip()}")
    SCHEMA = json.loads(r.stdout)
    DEMO_COLUMNS = list(SCHEMA["columns"]["demo"])
    ATTRACTOR_COLUMNS = list(SCHEMA["columns"]["attractor"])
    # A pose's fields: the suffixes of the left pose's demonstration columns.
    POSE_FIELDS = tuple(c[len("l_"):] for c in DEMO_COLUMNS if c.startswith("l_"))
    ORDERS = tuple(SCHEMA["orders"])
    VI_SIGMA_POS_DEFAULT_M = SCHEMA["impedance_defaults"]["sigma_pos_m"]
    return SCHEMA


def pose_columns(log, prefix):
    """(N, 3) positions and (N, 4) quaternions of the pose whose columns start with prefix."""
    c = [log[f"{prefix}_{f}"] for f in POSE_FIELDS]
    return np.stack(c[:3], axis=-1), np.stack(c[3:], axis=-1)


def pose(log, arm):
    return pose_columns(log, arm)


def attractor(log, arm):
    return pose_columns(log, f"{arm}_att")


def interp(t_src, x_src, t):
    x_src = np.atleast_2d(x_src.T).T
    return np.stack([np.interp(t, t_src, x_src[:, i]) for i in range(x_src.shape[1])], axis=-1)


def interp_quat(t_src, q_src, t):
    q = interp(t_src, continuous(q_src), t)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def object_pose(log, i=0):
    p, q = pose_columns(log, "o")
    return p[i].copy(), q[i].copy()


def in_object(p, q, op, oq):
    """Pose expressed in the object frame."""
    oqc = np.broadcast_to(qconj(oq), q.shape)
    return qrot(oqc, p - op), qmul(oqc, q)


# Nominal goal: a reproduction stays within these of the demonstrations' mean in
# its object frame (this project's numbers; the paper shows the result only as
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


def demos_in_object(group, arm):
    """The demonstrations `group` in their own object frames on their
    common (time-aligned) axis: t, positions (N, n, 3), quaternions
    (N, n, 4, one hemisphere), their mean position and standard deviation,
    mean orientation (normalised mean quaternion) and RMS angle to it."""
    n = min(len(d["t"]) for d in group)
    P, Q = [], []
    for d in group:
        dp, dq = in_object(*pose(d, arm), *object_pose(d))
        P.append(dp[:n])
        Q.append(continuous(dq[:n]))
    P, Q = np.array(P), np.array(Q)
    Q = np.array([hemi(q, Q[0, 0]) for q in Q])
    mu_q = Q.mean(axis=0)
    mu_q /= np.linalg.norm(mu_q, axis=-1, keepdims=True)
    sd_a = np.sqrt(np.sum([qangle(q, mu_q) ** 2 for q in Q], axis=0) / max(1, len(group) - 1))
    return group[0]["t"][:n], P, Q, P.mean(axis=0), P.std(axis=0, ddof=1), mu_q, sd_a

def spread_metrics(log, op, oq, group):
    """The reproduction in the object frame (op, oq) against the spread of
    the demonstrations `group`: share of time inside the +-2 sigma
    envelope (every position coordinate, and the angle to the mean
    orientation), RMS distance and angle to their mean; and the
    demonstrations' own RMS distance to that mean, for scale."""
    if log is None:
        return {"failed": True}
    res = {}
    for arm, name in (("l", "left"), ("r", "right")):
        t, P, _, mu_p, sd_p, mu_q, sd_a = demos_in_object(group, arm)
        m = t <= log["t"][-1]
        p, q = pose(log, arm)
        lp, lq = in_object(interp(log["t"], p, t[m]), interp_quat(log["t"], q, t[m]), op, oq)
        inside_p = np.all(np.abs(lp - mu_p[m]) <= np.maximum(2 * sd_p[m], ENVELOPE_FLOOR_M), axis=-1)
        ang = qangle(lq, mu_q[m])
        inside_q = ang <= np.maximum(2 * sd_a[m], np.radians(ENVELOPE_FLOOR_DEG))
        res[f"{name}_in_envelope_share"] = float(np.mean(inside_p & inside_q))
        res[f"{name}_to_mean_rmse_m"] = float(np.sqrt(np.mean(np.sum((lp - mu_p[m]) ** 2, axis=-1))))
        res[f"{name}_to_mean_ang_deg"] = float(np.degrees(np.sqrt(np.mean(ang ** 2))))
        res[f"{name}_demos_to_mean_rmse_m"] = float(np.sqrt(np.mean(np.sum((P - mu_p) ** 2, axis=-1))))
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

# Where the demonstrations coincide (at the start and end marks) their +-2
# sigma envelope has no width; the nominal comparison allows at least the
# project's former tolerances against one demonstration there.
ENVELOPE_FLOOR_M = 0.01
ENVELOPE_FLOOR_DEG = 2.0
# The frame relevance "at the marks" is averaged over the first and last
# MARK_WINDOW_S seconds, where every demonstration is at the same place in the area.
MARK_WINDOW_S = 0.3


# The model's output blocks as `bipose inspect --frame-relevance` names them
# (stems of the bimanual variable names), and how results.md calls them.
BLOCK_LABELS = {"l_att_p": "left position", "l_att_q": "left orientation",
                "r_att_p": "right position", "r_att_q": "right orientation"}


def frame_relevance(R, model):
    """Each frame's weight for each output block over time, computed by
    `bipose inspect MODEL --frame-relevance json` (definition in
    docs/training.md "Frame relevance"); None for a one-frame model."""
    r = R.run("inspect", model, "--frame-relevance", "json", what="frame relevance of the P = 2 model",
              allow_failure=True)
    if r is None:
        return None
    return json.loads(r.stdout)


def relevance_over(rel, t0, t1):
    """Mean weights per block and frame over [t0, t1], and the mean share of
    the regularisation in the conditional variance."""
    t = np.array(rel["t"])
    m = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    out = {}
    for b in rel["blocks"]:
        name = b["name"]
        out[name] = {f: float(np.mean(np.array(rel["weight"][name][f])[m])) for f in rel["frames"]}
        out[name]["reg_share"] = float(np.mean([np.mean(np.array(rel["reg_share"][name][f])[m])
                                                for f in rel["frames"]]))
    return out


class Runner:
    def __init__(self, bipose, out):
        self.bipose = bipose
        self.out = out
        self.commands = []
        self.failures = []

    def run(self, *args, what="", allow_failure=False):
        cmd = [self.bipose] + [str(a) for a in args]
        # Recorded relative to the working directory (the repository root under
        # scripts/run.sh), so results.md does not depend on where the clone is.
        cwd = os.getcwd() + os.sep
        self.commands.append(" ".join(os.path.relpath(a) if a.startswith(cwd) else a for a in cmd[1:]))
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


# Variable impedance: the push on the right arm in each phase (controller
# mode, along -x2) and its length. The policy's defaults that the experiment
# keeps (the translational range, the reference deviation VI_SIGMA_POS_DEFAULT_M)
# come from the schema.
VI_PUSH_N = PERTURB_FORCE_N
VI_PUSH_S = 0.5


def mean_stiffness(log, arm, part="kp"):
    """Mean of a sim log's (or gain profile's) three stiffness eigenvalues over time, 1/s^2."""
    return np.mean([log[f"{arm}_{part}_{i}"] for i in range(3)], axis=0)


def right_spread(demos):
    """t and the demonstrations' RMS distance to their mean, right hand, object frame."""
    t, P, _, mu, _, _, _ = demos_in_object(demos, "r")
    return t, np.sqrt(np.mean(np.sum((P - mu) ** 2, axis=-1), axis=0))


def variable_impedance_setup(R, out, model, demos, t_end):
    """The phases and the policy's calibration. Phases: the VI_PUSH_S window of
    largest and of smallest mean spread of the right hand (its start in
    [0.3 s, t_end - VI_PUSH_S - 0.3 s], away from the start transient and the
    end). Calibration: the translational reference deviation that gives the
    right arm, over the task, the median stiffness of its fixed gain (k scales
    with sigma_ref^2 inside [k_min, k_max]), so that the two runs differ in how
    the stiffness is spread over the task, not in its level."""
    t, spread = right_spread(demos)
    dt = t[1] - t[0]
    n = max(1, int(round(VI_PUSH_S / dt)))
    mean = np.convolve(spread, np.ones(n) / n, mode="valid")  # mean over [t_i, t_i + VI_PUSH_S)
    ok = (t[:len(mean)] >= 0.3) & (t[:len(mean)] <= t_end - VI_PUSH_S - 0.3)
    idx = np.nonzero(ok)[0]
    i_var, i_agree = idx[np.argmax(mean[idx])], idx[np.argmin(mean[idx])]
    phases = {"varied": [float(t[i_var]), float(t[i_var]) + VI_PUSH_S],
              "agreed": [float(t[i_agree]), float(t[i_agree]) + VI_PUSH_S]}
    r = R.run("inspect", model, "--gain-profile", "csv", what="gain profile (policy defaults)")
    prof_path = os.path.join(out, "gain_profile_default.csv")
    with open(prof_path, "w") as f:
        f.write(r.stdout)
    prof = load_csv(prof_path)
    k_right = mean_stiffness(prof, "r")
    r = R.run("inspect", model, "--json", what="model gains")
    kp_fixed = float(json.loads(r.stdout)["gains"]["right"]["kp"][0])
    sigma = VI_SIGMA_POS_DEFAULT_M * math.sqrt(kp_fixed / float(np.median(k_right)))
    pushes = [f"arm=right,t0={a:.3f},t1={b:.3f},fx=0,fy={-VI_PUSH_N},fz=0,tx=0,ty=0,tz=0,mode=controller"
              for a, b in phases.values()]
    return {"phases": phases, "pushes": pushes, "gains": ["--gains", "variable", "--sigma-pos", f"{sigma:.6g}"],
            "sigma_pos_m": sigma, "kp_fixed_right": kp_fixed, "spread": (t, spread)}


def variable_impedance_metrics(vi, logs, demos, op, oq):
    """Nominal tracking of both gain policies (to the demonstrations' mean), and
    per phase the right hand's largest deviation from its unpushed run, the
    controller's largest reaction to the push (the change of the commanded
    acceleration on the unit mass, N), the mean stiffness and the demonstrations'
    spread there."""
    fixed_a, var_a = logs.get("unperturbed_P2"), logs.get("vi_unperturbed_variable")
    runs = {"fixed": (fixed_a, logs.get("vi_perturbed_fixed")), "variable": (var_a, logs.get("vi_perturbed_variable"))}
    if any(a is None or b is None for a, b in runs.values()):
        return {"failed": True}
    res = {"sigma_pos_m": vi["sigma_pos_m"], "kp_fixed_right": vi["kp_fixed_right"], "push_N": VI_PUSH_N,
           "phases_s": vi["phases"], "nominal": {}}
    nf, nv = spread_metrics(fixed_a, op, oq, demos), spread_metrics(var_a, op, oq, demos)
    for hand in ("left", "right"):
        key = f"{hand}_to_mean_rmse_m"
        res["nominal"][f"{hand}_fixed_m"], res["nominal"][f"{hand}_variable_m"] = nf[key], nv[key]
        res["nominal"][f"{hand}_ratio"] = nv[key] / nf[key]
    t_s, spread = vi["spread"]
    for ph, (t0, t1) in vi["phases"].items():
        m_s = (t_s >= t0) & (t_s < t1)
        out = {"demos_spread_m": float(np.mean(spread[m_s]))}
        for name, (a, b) in runs.items():
            n = min(len(a["t"]), len(b["t"]))
            t = b["t"][:n]
            w = (t >= t0) & (t < t1 + VI_PUSH_S)  # the push and as long again to settle
            dev = np.linalg.norm(pose(b, "r")[0][:n] - pose(a, "r")[0][:n], axis=-1)
            acc = np.stack([b[f"r_acc_{c}"][:n] - a[f"r_acc_{c}"][:n] for c in "xyz"], axis=-1)
            k = mean_stiffness(b, "r")[:n]
            out[f"{name}_deviation_m"] = float(np.max(dev[w]))
            out[f"{name}_reaction_N"] = float(np.max(np.linalg.norm(acc[w], axis=-1)))
            out[f"{name}_stiffness"] = float(np.mean(k[(t >= t0) & (t < t1)]))
        out["deviation_ratio"] = out["variable_deviation_m"] / out["fixed_deviation_m"]
        res[ph] = out
    k = mean_stiffness(var_a, "r")
    res["stiffness_right"] = {"min": float(np.min(k)), "median": float(np.median(k)), "max": float(np.max(k))}
    # The profile over time, every 0.1 s: mean translational and rotational eigenvalue per arm.
    every = max(1, int(round(0.1 / (var_a["t"][1] - var_a["t"][0]))))
    res["stiffness_profile"] = {"t": [float(x) for x in var_a["t"][::every]]}
    for arm in ("l", "r"):
        for part in ("kp", "ko"):
            res["stiffness_profile"][f"{arm}_{part}_mean"] = [float(x) for x in mean_stiffness(var_a, arm, part)[::every]]
    res["gain_source_variable_share"] = float(np.mean(var_a["gain_source"] == "variable"))
    return res


def fixed_point_agreement(fixed, double):
    """Worst distance between the fixed-point and the double run of the same
    scene, tick by tick: attractors and measured end-effector poses (both
    logs are the runtime's own output; nothing is recomputed here)."""
    if fixed is None or double is None:
        return {"failed": True}
    n = min(len(fixed["t"]), len(double["t"]))
    res = {}
    for what, get_pose in (("att", attractor), ("ee", pose)):
        dp, da = 0.0, 0.0
        for arm in ("l", "r"):
            pf, qf = get_pose(fixed, arm)
            pd, qd = get_pose(double, arm)
            dp = max(dp, float(np.max(np.linalg.norm(pf[:n] - pd[:n], axis=1))))
            da = max(da, float(np.max(qangle(qf[:n], qd[:n]))))
        res[f"{what}_pos_max_mm"] = 1000.0 * dp
        res[f"{what}_ang_max_deg"] = math.degrees(da)
    return res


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
    ap.add_argument("--order", default=MAIN_ORDER, help="order of the headline experiments (`bipose schema --json`)")
    args = ap.parse_args()
    load_schema(args.bipose)
    if args.order not in ORDERS:
        ap.error(f"--order must be one of {', '.join(ORDERS)}")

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

    def sim(name, model, op, oq, order="product-then-gmr", perturb=None, gains=(), arm_points=False, runtime=()):
        path = os.path.join(out, f"{name}.csv")
        extra = list(gains)
        if arm_points:  # the arms as point chains, for the snapshot figure
            extra += ["--arm-points", os.path.join(out, f"{name}_arm_points.csv")]
        for spec in perturb or []:
            extra += ["--perturb", spec]
        extra += list(runtime)
        r = R.run("sim", model, "--object-pose", fmt_pose(op, oq), "--order", order, *extra, "-o", path,
                  what=f"reproduction {name}", allow_failure=True)
        logs[name] = load_csv(path) if r is not None else None
        return logs[name]

    ref = demos[0]
    op0, oq0 = object_pose(ref)
    t_end = ref["t"][-1]

    # 1. Nominal reproduction (object frame of demonstration 0), both orders.
    for order in ORDERS:
        sim(f"nominal_P2_{order}", models[2], op0, oq0, order, arm_points=order == main_order)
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

    # 5. Variable impedance (beyond the paper): the same P = 2 model with the
    #    stiffness from the attractor covariance (docs/runtime.md "Variable
    #    impedance"), pushed on the right arm in the phase where the
    #    demonstrations varied most and in the one where they agreed most.
    #    The fixed-gain unperturbed run is unperturbed_P2 (experiment 2).
    vi = variable_impedance_setup(R, out, models[2], demos, t_end)
    sim("vi_unperturbed_variable", models[2], op0, oq0, main_order, gains=vi["gains"])
    sim("vi_perturbed_fixed", models[2], op0, oq0, main_order, perturb=vi["pushes"])
    sim("vi_perturbed_variable", models[2], op0, oq0, main_order, perturb=vi["pushes"], gains=vi["gains"])

    # 6. The fixed-point runtime in the loop (docs/fixed-point.md): the
    #    nominal, perturbed and extrapolated runs of the P = 2 model with
    #    fx::ReproducerQ against the double runtime, both gmr-then-product
    #    (the only order of the fixed-point runtime).
    fixed_runs = {"nominal": ((op0, oq0), None, "nominal_P2_gmr-then-product"),
                  "perturbation": ((op0, oq0), [pert, pert_rot], "perturbed_P2_gmr-then-product"),
                  "extrapolation": ((opx, oqx), None, "extrapolation_P2_gmr-then-product")}
    sim("perturbed_P2_gmr-then-product", models[2], op0, oq0, "gmr-then-product", perturb=[pert, pert_rot])
    for name, ((op, oq), per, _) in fixed_runs.items():
        sim(f"fixed_point_{name}_P2", models[2], op, oq, "gmr-then-product", perturb=per, runtime=("--runtime", "fixed"))

    # ------------------------------------------------------------ metrics
    M = {}

    M["order"] = main_order
    M["nominal"] = {"P2": nominal_metrics(logs[f"nominal_P2_{main_order}"], ref)}
    M["nominal"]["P2"].update(spread_metrics(logs[f"nominal_P2_{main_order}"], op0, oq0, demos))
    M["nominal_loo"] = {"P2": nominal_metrics(logs["nominal_loo_P2"], held)}
    M["nominal_loo"]["P2"].update(spread_metrics(logs["nominal_loo_P2"], oph, oqh, demos[:-1]))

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
    # How the P = 2 model weighs its frames over the task (bipose inspect
    # --frame-relevance), summarised at the marks and in the perturbation
    # windows (where the formation holds); the quasi-static drift prediction
    # from the orientation weights in the torque window.
    rel = frame_relevance(R, models[2])
    if rel is not None:
        with open(os.path.join(out, "frame_relevance.json"), "w") as f:
            json.dump(rel, f)
        phases = {"start_mark": (0.0, MARK_WINDOW_S), "force_window": (t0p, t1p), "torque_window": (t0r, t1r),
                  "end_mark": (t_end - MARK_WINDOW_S, t_end)}
        M["frame_relevance"] = {ph: relevance_over(rel, a, b) for ph, (a, b) in phases.items()}
        M["frame_relevance"]["phases_s"] = {ph: [a, b] for ph, (a, b) in phases.items()}
        tw = M["frame_relevance"]["torque_window"]
        wl, wr = tw["l_att_q"]["partner"], tw["r_att_q"]["partner"]
        M["frame_relevance"]["predicted_drift_ratio"] = (1 - wl) / (1 - wl * wr)
    p1, p2 = M["perturbation"]["P1"], M["perturbation"]["P2"]
    if "failed" not in p1 and "failed" not in p2 and p1["rel_orient_drift_rad"] > 0:
        M["perturbation"]["drift_ratio_P2_P1"] = p2["rel_orient_drift_rad"] / p1["rel_orient_drift_rad"]
        if "frame_relevance" in M:
            M["perturbation"]["drift_ratio_error"] = (M["perturbation"]["drift_ratio_P2_P1"]
                                                      - M["frame_relevance"]["predicted_drift_ratio"])

    def extrapolation_metrics(log):
        """The reproduction in the new area against the demonstrations' mean
        orientation in O: its yaw in W relative to that mean placed in the
        nominal area (the area's -45 degree turn), and the angle in the new
        area's frame (zero if it generalises)."""
        if log is None:
            return {"failed": True}
        res = {}
        for arm, name in (("l", "left"), ("r", "right")):
            t, _, _, _, _, mu_q, _ = demos_in_object(demos, arm)
            m = t <= log["t"][-1]
            p, q = pose(log, arm)
            q = interp_quat(log["t"], q, t[m])
            ref_w = qmul(np.broadcast_to(oq0, mu_q[m].shape), mu_q[m])
            rel = hemi(qmul(q, qconj(ref_w)), np.array([1.0, 0, 0, 0]))
            res[f"{name}_yaw_offset_rad"] = float(np.mean(yaw_of(rel)))
            _, lq = in_object(np.zeros((m.sum(), 3)), q, opx, oqx)
            res[f"{name}_ang_err_obj_deg"] = float(np.degrees(np.sqrt(np.mean(qangle(lq, mu_q[m]) ** 2))))
        return res

    M["extrapolation"] = {"P2": extrapolation_metrics(logs[f"extrapolation_P2_{main_order}"])}

    M["orders"] = {}
    for order in ORDERS:
        M["orders"][order] = {"nominal": spread_metrics(logs[f"nominal_P2_{order}"], op0, oq0, demos),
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
    M["variable_impedance"] = variable_impedance_metrics(vi, logs, demos, op0, oq0)
    M["fixed_point"] = {name: fixed_point_agreement(logs.get(f"fixed_point_{name}_P2"), logs.get(ref_name))
                        for name, (_, _, ref_name) in fixed_runs.items()}
    M["perturbation_window_s"] = [t0p, t1p, t0r, t1r]
    M["failed_runs"] = [{"command": c, "reason": r} for c, r in R.failures]
    M["wall_time_s"] = time.time() - t_start
    M["demonstrations"] = len(demos)
    M["states"] = int(args.states)

    with open(os.path.join(out, "metrics.json"), "w") as f:
        json.dump(M, f, indent=2, sort_keys=True)
    print(f"[experiments] metrics -> {os.path.join(out, 'metrics.json')}", flush=True)

    # ------------------------------------------------------------ figures
    figs = make_figures(out, demos, logs, ref, (op0, oq0), (opx, oqx), (t0p, t1p, t0r, t1r), main_order, rel, vi)

    # ------------------------------------------------------------ results.md
    md = args.results_md or os.path.join(out, "results.md")
    write_results(md, out, M, figs, R.commands)
    print(f"[experiments] results -> {md}", flush=True)
    print(f"[experiments] finished in {time.time() - t_start:.0f} s", flush=True)


# ---------------------------------------------------------------- figures

GREY, RED, BLUE = "0.7", "tab:red", "tab:blue"


def make_figures(out, demos, logs, ref, nominal_obj, extra_obj, window, main_order, rel, vi):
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
        # Fig. 4: perturbation; positions and attractors of both arms along x2, force.
        fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for r, (arm, name) in enumerate((("r", "right"), ("l", "left"))):
            for d in demos[:1]:
                ax[r].plot(d["t"], pose(d, arm)[0][:, 1], color=GREY, lw=1, label="demonstration 1")
            for P, ls in ((2, "-"), (1, "--")):
                b = logs[f"perturbed_P{P}"]
                ax[r].plot(b["t"], pose(b, arm)[0][:, 1], color=BLUE, ls=ls, label=f"{name} x2, P = {P}")
                ax[r].plot(b["t"], attractor(b, arm)[0][:, 1], color=RED, ls=ls, lw=0.8,
                           label=f"{name} attractor x2, P = {P}")
            ax[r].set_ylabel(f"{name} EE x2 [m]")
        b = logs["perturbed_P2"]
        for c, name in ((0, "fx"), (1, "fy"), (2, "fz")):
            col = f"pert_f{'xyz'[c]}"
            if col in b:
                ax[2].plot(b["t"], b[col], label=name)
        ax[2].set_ylabel("force on right EE [N]")
        ax[2].set_xlabel("t [s]")
        for a in ax:
            a.axvspan(t0p, t1p, color="0.92")
            a.legend(fontsize=7)
        fig.suptitle("Perturbation of the right end-effector: with P = 2 (solid) the left attractor follows it, "
                     "with P = 1 (dashed) not", fontsize=10)
        save(fig, "fig4_perturbation_position.png",
             "Perturbation (Fig. 4): both end-effectors and their attractors along x2, applied force")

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
        # Extrapolation, top view.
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
        save(fig, "extrapolation_topview.png", "Extrapolation: end-effector paths seen from above, old and new sweep-area frames")

    def euler_figure(in_area, name, caption, title):
        # Fig. 6 / 7: the three Euler angles (about x3, x2, x1) of each
        # end-effector, unwrapped; demonstrations (each in its own area)
        # against the reproduction in the new area, in W or in the area frame.
        fig, ax = plt.subplots(2, 3, figsize=(12, 6), sharex=True)

        def angles(q, op, oq, ref=None):
            # Unwrapped in time, and on the branch (2 pi) nearest to `ref` at t = 0.
            if in_area:
                _, q = in_object(np.zeros((len(q), 3)), q, op, oq)
            e = np.unwrap(euler_zyx(continuous(q)), axis=0)
            if ref is not None:
                e -= 2 * np.pi * np.round((e[0] - ref) / (2 * np.pi))
            return e

        for r, (arm, aname) in enumerate((("l", "left"), ("r", "right"))):
            ref0 = angles(pose(demos[0], arm)[1], *object_pose(demos[0]))[0]
            for d in demos:
                e = angles(pose(d, arm)[1], *object_pose(d), ref0)
                for c in range(3):
                    ax[r, c].plot(d["t"], e[:, c], color=GREY, lw=1, label="demonstrations" if d is demos[0] else None)
            e = angles(pose(ex, arm)[1], opx, oqx, ref0)
            ea = angles(attractor(ex, arm)[1], opx, oqx, ref0)
            for c, lab in enumerate(("alpha (x3)", "beta (x2)", "gamma (x1)")):
                ax[r, c].plot(ex["t"], ea[:, c], color=RED, lw=0.8, label="attractor, new area")
                ax[r, c].plot(ex["t"], e[:, c], color=BLUE, lw=1.5, label="reproduction, new area")
                ax[r, c].set_ylabel(f"{aname} {lab} [rad]")
        ax[0, 0].legend(fontsize=7)
        for c in range(3):
            ax[1, c].set_xlabel("t [s]")
        fig.suptitle(title, fontsize=10)
        save(fig, name, caption)

    def fig_5():
        euler_figure(False, "fig6_extrapolation_euler_base.png",
                     "Extrapolation (Fig. 6): Euler angles of each end-effector in the base frame",
                     "Extrapolation, base frame: the reproduction in the new area (turned -45 deg) leaves the "
                     "demonstrations' band by the area's turn")
        euler_figure(True, "fig7_extrapolation_euler_area.png",
                     "Extrapolation (Fig. 7): Euler angles of each end-effector in its area frame",
                     "Extrapolation, area frame: the reproduction in the new area lies in the demonstrations' band")

    def fig_relevance():
        if rel is None:
            return
        fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
        t = np.array(rel["t"])
        for i, b in enumerate(rel["blocks"]):
            a = ax[i // 2, i % 2]
            for f, col in zip(rel["frames"], (BLUE, RED)):
                a.plot(t, rel["weight"][b["name"]][f], color=col, lw=1.5, label=f"{f} frame")
            a.plot(t, np.mean([rel["reg_share"][b["name"]][f] for f in rel["frames"]], axis=0), color=GREY, lw=1,
                   ls=":", label="share of reg in the variance")
            a.axvspan(t0p, t1p, color="0.92")
            a.axvspan(t0r, t1r, color="0.85")
            a.set_title(BLOCK_LABELS.get(b["name"], b["name"]), fontsize=9)
            a.set_ylim(0, 1)
        ax[0, 0].legend(fontsize=7)
        for a in ax[1]:
            a.set_xlabel("t [s]")
        for a in ax[:, 0]:
            a.set_ylabel("weight")
        fig.suptitle("Frame relevance of the P = 2 model (bipose inspect --frame-relevance); "
                     "force and torque windows shaded", fontsize=10)
        save(fig, "fig_frame_relevance.png", "Frame relevance over the task: each frame's weight per output block")

    def fig_variable_impedance():
        a_f, a_v = logs.get("unperturbed_P2"), logs.get("vi_unperturbed_variable")
        b_f, b_v = logs.get("vi_perturbed_fixed"), logs.get("vi_perturbed_variable")
        if any(x is None for x in (a_f, a_v, b_f, b_v)):
            return
        fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        ts, spread = vi["spread"]
        ax[0].plot(ts, spread * 1000, color="k", lw=1.5)
        ax[0].set_ylabel("demos' spread [mm]")
        ax[0].set_title("right hand: the demonstrations' RMS distance to their mean (object frame)", fontsize=9)
        ax[1].plot(b_v["t"], mean_stiffness(b_v, "r"), color=RED, lw=1.5, label="variable (mean eigenvalue)")
        ax[1].plot(b_f["t"], mean_stiffness(b_f, "r"), color=BLUE, lw=1.5, label="fixed")
        ax[1].set_ylabel("stiffness [1/s^2]")
        ax[1].legend(fontsize=7)
        for name, a, b, col in (("fixed", a_f, b_f, BLUE), ("variable", a_v, b_v, RED)):
            n = min(len(a["t"]), len(b["t"]))
            ax[2].plot(b["t"][:n], 1000 * np.linalg.norm(pose(b, "r")[0][:n] - pose(a, "r")[0][:n], axis=-1),
                       color=col, lw=1.5, label=name)
        ax[2].set_ylabel("deviation [mm]")
        ax[2].set_xlabel("t [s]")
        ax[2].legend(fontsize=7)
        for a in ax:
            for ph, (t0, t1) in vi["phases"].items():
                a.axvspan(t0, t1, color="0.9" if ph == "varied" else "0.8")
        fig.suptitle(f"Variable impedance: {VI_PUSH_N:g} N pushes on the right arm where the demonstrations varied "
                     "(light) and agreed (dark)", fontsize=10)
        save(fig, "fig_variable_impedance.png",
             "Variable impedance: demonstrations' spread, right-arm stiffness, deviation under the pushes")

    def fig_snapshots():
        # The nominal reproduction in the plant, seen obliquely: both arms as
        # their chains of link-frame origins (`bipose sim --arm-points`), a
        # pedestal under each shoulder, the end-effector frames (x1 red, x2
        # green, x3 blue) and the broom, the handle from the Cardan (right
        # end-effector) through the left hand down to the floor.
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401
        times = np.linspace(0.0, ref["t"][-1], 6)
        fig = plt.figure(figsize=(16, 4.4))
        pl, ql = pose(nom, "l")
        pr, qr = pose(nom, "r")
        pts_path = os.path.join(out, f"nominal_P2_{main_order}_arm_points.csv")
        chains = load_csv(pts_path) if os.path.exists(pts_path) else None
        for i, ts in enumerate(times):
            a = fig.add_subplot(1, len(times), i + 1, projection="3d")
            k = int(np.argmin(np.abs(nom["t"] - ts)))
            if chains is not None:
                j = int(np.argmin(np.abs(chains["t"] - ts)))
                for arm in ("l", "r"):
                    n = len([c for c in chains if c.startswith(f"{arm}_pt") and c.endswith("_x")])
                    c = np.array([[chains[f"{arm}_pt{m}_{x}"][j] for x in "xyz"] for m in range(n)])
                    a.plot([c[0, 0], c[0, 0]], [c[0, 1], c[0, 1]], [0.0, c[0, 2]], color="0.3", lw=4)
                    a.plot(c[:, 0], c[:, 1], c[:, 2], color="0.45", lw=3, marker="o", ms=2.5)
            a.plot(pl[:k + 1, 0], pl[:k + 1, 1], pl[:k + 1, 2], color=GREY, lw=0.8)
            a.plot(pr[:k + 1, 0], pr[:k + 1, 1], pr[:k + 1, 2], color=GREY, lw=0.8)
            c, l = pr[k], pl[k]
            u = (l - c) / np.linalg.norm(l - c)
            head = c + u * (c[2] / max(1e-6, -u[2]))
            a.plot([c[0], head[0]], [c[1], head[1]], [c[2], head[2]], color="saddlebrown", lw=3)
            for p, q in ((pl[k], ql[k]), (pr[k], qr[k])):
                for e, col in ((0, "r"), (1, "g"), (2, "b")):
                    v = np.zeros(3)
                    v[e] = 0.08
                    tip = p + qrot(q, v)
                    a.plot([p[0], tip[0]], [p[1], tip[1]], [p[2], tip[2]], color=col, lw=1.5)
            o = op0 + qrot(oq0, np.array([0.25, 0, 0]))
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

    for f in (fig_0, fig_1, fig_2, fig_3, fig_5, fig_relevance, fig_snapshots, fig_4, fig_variable_impedance):
        try:
            f()
        except (TypeError, KeyError, IndexError, ValueError, AttributeError) as e:  # a failed run has no log
            print(f"[experiments] figure skipped ({f.__name__}): {e!r}", flush=True)
            plt.close("all")
    return figs


# ---------------------------------------------------------------- results.md

# The goals: (metric in metrics.json, goal, check or None for reported, where
# the threshold comes from). The paper's claims are qualitative; every number
# is this project's. tests/experiments/check_goals.py asserts these same rows.
GOALS = [
    ("nominal.P2.left_to_mean_rmse_m", f"<= {NOMINAL_POS_RMSE_MAX_M:g}", lambda v: v <= NOMINAL_POS_RMSE_MAX_M,
     "project: the former 1 cm nominal tolerance, now against the demonstrations' mean (their own spread is several cm)"),
    ("nominal.P2.right_to_mean_rmse_m", f"<= {NOMINAL_POS_RMSE_MAX_M:g}", lambda v: v <= NOMINAL_POS_RMSE_MAX_M,
     "as above"),
    ("nominal.P2.left_to_mean_ang_deg", f"<= {NOMINAL_ANG_MAX_DEG:g}", lambda v: v <= NOMINAL_ANG_MAX_DEG,
     "project: the former 2 degree tolerance, against the mean"),
    ("nominal.P2.right_to_mean_ang_deg", f"<= {NOMINAL_ANG_MAX_DEG:g}", lambda v: v <= NOMINAL_ANG_MAX_DEG,
     "as above"),
    ("nominal.P2.left_in_envelope_share", ">= 0.9", lambda v: v >= 0.9,
     "project: a demonstration lies inside its +-2 sigma band 95% of the time (normal spread); 0.9 leaves room "
     "for 4 demonstrations' noisy sigma"),
    ("nominal.P2.right_in_envelope_share", ">= 0.9", lambda v: v >= 0.9, "as above"),
    ("nominal.P2.left_pos_rmse_m", "reported", None, "against demonstration 1 alone: includes its own stroke variation"),
    ("nominal.P2.right_pos_rmse_m", "reported", None, "as above"),
    ("nominal.P2.left_ang_err_deg", "reported", None, "as above"),
    ("nominal.P2.right_ang_err_deg", "reported", None, "as above"),
    ("nominal.P2.left_demos_to_mean_rmse_m", "reported", None, "the demonstrations' own spread, for scale"),
    ("nominal_loo.P2.left_to_mean_rmse_m", "reported", None, "model without the last demonstration, in its area"),
    ("nominal_loo.P2.right_to_mean_rmse_m", "reported", None, "as above"),
    ("nominal_loo.P2.left_in_envelope_share", "reported", None, "as above"),
    ("perturbation.P2.left_shift_ratio", ">= 0.8", lambda v: v >= 0.8,
     "paper (Fig. 4): with P = 2 the left arm follows the pushed right arm; 0.8 is this project's 'follows'"),
    ("perturbation.P1.left_shift_ratio", "<= 0.2 (abs)", lambda v: abs(v) <= 0.2,
     "paper: with P = 1 it keeps its course; 0.2 is this project's 'does not follow'"),
    ("perturbation.drift_ratio_P2_P1", "<= 0.7", lambda v: v <= 0.7,
     "paper (Fig. 5): P = 2 keeps the relative orientation better; with a rigid grip both hands weigh the "
     "partner alike and the quasi-static bound is 1 / (1 + w) >= 0.5; 0.7 is this project's"),
    ("perturbation.drift_ratio_error", "<= 0.1 (abs)", lambda v: abs(v) <= 0.1,
     "project: measured minus the frame relevance's quasi-static prediction; the model explains the drift"),
    ("perturbation.P2.rel_orient_drift_rad", "reported", None, ""),
    ("perturbation.P1.rel_orient_drift_rad", "reported", None, "= T / Ko when nothing follows"),
    ("extrapolation.P2.left_yaw_offset_rad", "-0.785 +- 0.1", lambda v: abs(v + 0.785) <= 0.1,
     "paper (Fig. 6): the orientation turns with the area (-45 degrees); 0.1 rad is this project's"),
    ("extrapolation.P2.right_yaw_offset_rad", "-0.785 +- 0.1", lambda v: abs(v + 0.785) <= 0.1, "as above"),
    ("extrapolation.P2.left_ang_err_obj_deg", "<= 3", lambda v: v <= 3,
     "paper (Fig. 7): in the new area frame the motion is the demonstrated one; 3 degrees is this project's"),
    ("extrapolation.P2.right_ang_err_obj_deg", "<= 3", lambda v: v <= 3, "as above"),
    ("frame_relevance.torque_window.l_att_p.partner", "reported", None, "partner weight, left position, formation phase"),
    ("frame_relevance.start_mark.l_att_p.partner", "reported", None, "the same at the start mark"),
    ("variable_impedance.nominal.left_ratio", "1 +- 0.1", lambda v: abs(v - 1) <= 0.1,
     "issue of the variable gains: nominal tracking (RMSE to the demonstrations' mean) equal within 10%"),
    ("variable_impedance.nominal.right_ratio", "1 +- 0.1", lambda v: abs(v - 1) <= 0.1, "as above"),
    ("variable_impedance.varied.deviation_ratio", "reported", None,
     "variable / fixed deviation of the right hand under the push where the demonstrations varied"),
    ("variable_impedance.agreed.deviation_ratio", "reported", None, "the same where they agreed"),
    ("quat_norm_violation_max", "(0, 0.05)", lambda v: 0.0 < v < 0.05,
     "project: measured at all, and the GMR quaternions stay near unit norm"),
]
# The fixed-point runtime in the loop against the double one (docs/fixed-point.md).
FIXED_POS_MAX_MM, FIXED_ANG_MAX_DEG = 0.1, 0.05
for _run in ("nominal", "perturbation", "extrapolation"):
    GOALS += [
        (f"fixed_point.{_run}.att_pos_max_mm", f"<= {FIXED_POS_MAX_MM:g}", lambda v: v <= FIXED_POS_MAX_MM,
         "project: the fixed-point runtime's closed loop agrees with the double one (worst tick, both arms)"
         if _run == "nominal" else "as above"),
        (f"fixed_point.{_run}.att_ang_max_deg", f"<= {FIXED_ANG_MAX_DEG:g}", lambda v: v <= FIXED_ANG_MAX_DEG,
         "as above"),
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
             "| metric | value | goal | met | where the threshold comes from |", "|---|---|---|---|---|"]
    for name, goal, check, source in GOALS:
        v = get(M, name)
        if v is None:
            lines.append(f"| `{name}` | n/a | {goal} | | {source} |")
            continue
        met = "" if check is None else ("yes" if check(v) else "**no**")
        lines.append(f"| `{name}` | {v:.4g} | {goal} | {met} | {source} |")
    lines += ["", "## Both reproduction orders", "", "| order | nominal L/R pos RMSE to the demonstrations' mean [m] | nominal L/R ang to the mean [deg] | "
              "extrapolation L/R yaw offset [rad] | extrapolation L/R ang in object [deg] |", "|---|---|---|---|---|"]
    def cell(r, key, fmt):
        v = r.get(key)
        return format(v, fmt) if v is not None else "failed"

    for order, r in M["orders"].items():
        n, e = r["nominal"], r["extrapolation"]
        lines.append(f"| {order} | {cell(n, 'left_to_mean_rmse_m', '.4f')} / {cell(n, 'right_to_mean_rmse_m', '.4f')} | "
                     f"{cell(n, 'left_to_mean_ang_deg', '.2f')} / {cell(n, 'right_to_mean_ang_deg', '.2f')} | "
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
    fr = M.get("frame_relevance")
    if fr is not None:
        names = list(BLOCK_LABELS)
        lines += ["## Frame relevance", "",
                  "Partner-frame weight of each output block of the P = 2 model (`bipose inspect --frame-relevance`, "
                  "definition in docs/training.md \"Frame relevance\"; the object frame's weight is 1 minus it), "
                  "averaged over each phase, with the share of the training regularisation in the conditional "
                  "variance (mean over the two frames); `frame_relevance` in metrics.json, figure below.", "",
                  "| phase | t [s] | " + " | ".join(BLOCK_LABELS[n] for n in names) + " |",
                  "|---|---|" + "---|" * len(names)]
        for ph in ("start_mark", "force_window", "torque_window", "end_mark"):
            a, b = fr["phases_s"][ph]
            lines.append(f"| {ph.replace('_', ' ')} | {a:.1f}-{b:.1f} | " + " | ".join(
                f"{fr[ph][n]['partner']:.2f} (reg {100 * fr[ph][n]['reg_share']:.0f}%)" for n in names) + " |")
        lines.append("")
        tw = fr["torque_window"]
        wl, wr = tw["l_att_q"]["partner"], tw["r_att_q"]["partner"]
        r = get(M, "perturbation.drift_ratio_P2_P1")
        lines += [f"At the marks every demonstration is at the same place in the area, so the object frame is as "
                  f"precise as the grip and both weigh about half. Between them the strokes differ in the area "
                  f"while the grip is rigid, and the partner frame takes over. **Quasi-static drift.** Under the "
                  f"torque on the right hand the left attractor turns with the right hand by wL (partner weight of "
                  f"the left orientation) and the right attractor with the left hand by wR; at rest the relative "
                  f"drift is (1 - wL) / (1 - wL wR) of P = 1's. With the torque window's weights wL = {wl:.2f}, "
                  f"wR = {wr:.2f}: predicted {fr['predicted_drift_ratio']:.2f}, measured "
                  f"{r if r is None else format(r, '.2f')} (max over the run). The grip is rigid, so both hands vary "
                  f"alike in the area and wL = wR = w: the prediction is 1 / (1 + w), at best 1/2. The measurement "
                  f"lies above it because the pair is not at rest: with both attractors following the other hand, "
                  f"the common turn is held only by the object frame's weight, keeps growing over the 1.5 s window, "
                  f"and each hand lags its attractor by Kw/Ko times that speed (notes below).", ""]
    vi = M.get("variable_impedance")
    if vi is not None and "failed" not in vi:
        nm = vi["nominal"]
        lines += ["## Variable impedance", "",
                  f"The P = 2 model with the stiffness from the attractor covariance (`bipose sim --gains variable "
                  f"--sigma-pos {vi['sigma_pos_m']:.4g}`, policy in docs/runtime.md \"Variable impedance\"; the "
                  f"other parameters at their defaults) against its fixed gains. The reference deviation is "
                  f"calibrated so that the right arm's median stiffness over the task equals its fixed gain "
                  f"({vi['kp_fixed_right']:g} 1/s^2): the runs differ in where the stiffness is, not in its level. "
                  f"A {vi['push_N']:g} N push (controller mode, along -x2, {VI_PUSH_S:g} s) on the right arm in the "
                  f"window where the demonstrations' right hands varied most and in the one where they agreed most "
                  f"(`variable_impedance` in metrics.json).", "",
                  f"Nominal tracking, RMSE to the demonstrations' mean: left {1000 * nm['left_fixed_m']:.2f} mm fixed, "
                  f"{1000 * nm['left_variable_m']:.2f} mm variable (ratio {nm['left_ratio']:.2f}); right "
                  f"{1000 * nm['right_fixed_m']:.2f} / {1000 * nm['right_variable_m']:.2f} mm "
                  f"(ratio {nm['right_ratio']:.2f}). Right-arm stiffness over the variable run: "
                  f"{vi['stiffness_right']['min']:.0f} to {vi['stiffness_right']['max']:.0f} 1/s^2 "
                  f"(median {vi['stiffness_right']['median']:.0f}); the policy's own gains on "
                  f"{100 * vi['gain_source_variable_share']:.1f}% of the ticks.", "",
                  "| phase | t [s] | demos' spread [mm] | stiffness fixed / variable [1/s^2] | "
                  "deviation fixed / variable [mm] | ratio | controller reaction fixed / variable [N] |",
                  "|---|---|---:|---:|---:|---:|---:|"]
        for ph in ("varied", "agreed"):
            r = vi[ph]
            a, b = vi["phases_s"][ph]
            lines.append(f"| {ph} | {a:.2f}-{b:.2f} | {1000 * r['demos_spread_m']:.1f} | "
                         f"{r['fixed_stiffness']:.0f} / {r['variable_stiffness']:.0f} | "
                         f"{1000 * r['fixed_deviation_m']:.1f} / {1000 * r['variable_deviation_m']:.1f} | "
                         f"{r['deviation_ratio']:.2f} | {r['fixed_reaction_N']:.1f} / {r['variable_reaction_N']:.1f} |")
        sv, sa = vi["varied"]["variable_stiffness"], vi["agreed"]["variable_stiffness"]
        lines += ["", f"The variable stiffness in the agreed phase is {sa / sv:.2f} times that in the varied phase, "
                  f"while the demonstrations' spread differs by "
                  f"{vi['varied']['demos_spread_m'] / max(vi['agreed']['demos_spread_m'], 1e-9):.1f} times. "
                  "The attractor covariance is the product of the two frames' Gaussians: the partner frame (the "
                  "rigid grip) is precise in every phase, so the fused covariance, and with it the stiffness, "
                  "follows the area frame's spread only as far as the product lets it (frame relevance above).", ""]
    fp = M.get("fixed_point") or {}
    if fp:
        lines += ["## Fixed-point runtime in the loop", "",
                  "The P = 2 model's nominal, perturbed (the pushes above) and extrapolated reproductions with the "
                  "fixed-point runtime in the closed loop (`bipose sim --runtime fixed`, `fx::ReproducerQ`, "
                  "docs/fixed-point.md), against the same runs with the double runtime, both in gmr-then-product "
                  "(the fixed-point runtime's order). Worst difference over every tick and both arms "
                  "(`fixed_point` in metrics.json).", "",
                  "| run | attractor position [mm] | attractor orientation [deg] | end-effector position [mm] | "
                  "end-effector orientation [deg] |", "|---|---:|---:|---:|---:|"]
        for name in ("nominal", "perturbation", "extrapolation"):
            r = fp.get(name, {"failed": True})
            if "failed" in r:
                lines.append(f"| {name} | failed | | | |")
                continue
            lines.append(f"| {name} | {r['att_pos_max_mm']:.4f} | {r['att_ang_max_deg']:.5f} | "
                         f"{r['ee_pos_max_mm']:.4f} | {r['ee_ang_max_deg']:.5f} |")
        lines.append("")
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
