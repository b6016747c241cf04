#!/usr/bin/env python3
"""Cross-checks metrics.json of `bipose experiments` against an independent
numpy computation from the same CSV logs: the nominal spread metrics, the
extrapolation's yaw offset and area-frame angle, and the perturbation's shift
ratio. The C++ pipeline (tools/experiments/analysis.cpp) is the one
implementation the results use; this is a test of it, and agrees to 1e-9
relative (both work in double on the same samples).

usage: check_metrics.py DIR
"""
import glob
import json
import os
import sys

import numpy as np


def load_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    out = {}
    for i, name in enumerate(header):
        try:
            out[name] = np.array([float(r[i]) for r in rows])
        except ValueError:
            pass
    return out


def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qconj(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qangle(a, b):
    d = qmul(qconj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def qrot(q, v):
    # The rotation matrix route (the C++ uses the cross-product form).
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    return np.einsum("...ij,...j->...i", R, v)


def continuous(q):
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def hemi(q, ref):
    s = np.sign(np.sum(q * ref, axis=-1, keepdims=True))
    s[s == 0] = 1
    return q * s


def pose(log, pre):
    return (np.stack([log[f"{pre}_p{c}"] for c in "xyz"], -1), np.stack([log[f"{pre}_q{c}"] for c in "wxyz"], -1))


def interp(ts, x, t):
    return np.stack([np.interp(t, ts, x[:, i]) for i in range(x.shape[1])], -1)


def interp_quat(ts, q, t):
    q = interp(ts, continuous(q), t)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def in_object(p, q, op, oq):
    c = np.broadcast_to(qconj(oq), q.shape)
    return qrot(c, p - op), qmul(c, q)


def demos_in_object(demos, arm):
    n = min(len(d["t"]) for d in demos)
    P, Q = [], []
    for d in demos:
        op, oq = (x[0] for x in pose(d, "o"))
        p, q = in_object(*pose(d, arm), op, oq)
        P.append(p[:n])
        Q.append(continuous(q[:n]))
    P, Q = np.array(P), np.array(Q)
    Q = np.array([hemi(q, Q[0, 0]) for q in Q])
    mu_q = Q.mean(0)
    mu_q /= np.linalg.norm(mu_q, axis=-1, keepdims=True)
    sd_a = np.sqrt(np.sum([qangle(q, mu_q) ** 2 for q in Q], 0) / max(1, len(demos) - 1))
    return demos[0]["t"][:n], P, P.mean(0), P.std(0, ddof=1), mu_q, sd_a


def main():
    out = sys.argv[1]
    M = json.load(open(os.path.join(out, "metrics.json")))
    demos = [load_csv(f) for f in sorted(glob.glob(os.path.join(out, "demos", "*.csv")))]
    op0, oq0 = (x[0] for x in pose(demos[0], "o"))
    order = M["order"]
    mine = {}
    nom = load_csv(os.path.join(out, f"nominal_P2_{order}.csv"))
    for arm, hand in (("l", "left"), ("r", "right")):
        t, P, mu_p, sd_p, mu_q, sd_a = demos_in_object(demos, arm)
        m = t <= nom["t"][-1]
        p, q = pose(nom, arm)
        lp, lq = in_object(interp(nom["t"], p, t[m]), interp_quat(nom["t"], q, t[m]), op0, oq0)
        ang = qangle(lq, mu_q[m])
        inside = np.all(np.abs(lp - mu_p[m]) <= np.maximum(2 * sd_p[m], 0.01), -1) & (ang <= np.maximum(2 * sd_a[m], np.radians(2.0)))
        mine[f"nominal.P2.{hand}_to_mean_rmse_m"] = np.sqrt(np.mean(np.sum((lp - mu_p[m]) ** 2, -1)))
        mine[f"nominal.P2.{hand}_to_mean_ang_deg"] = np.degrees(np.sqrt(np.mean(ang ** 2)))
        mine[f"nominal.P2.{hand}_in_envelope_share"] = np.mean(inside)
        # Extrapolation into the area of metrics.json's "areas".
        ex = load_csv(os.path.join(out, f"extrapolation_P2_{order}.csv"))
        opx, oqx = np.array(M["areas"]["extrapolation"]["p"]), np.array(M["areas"]["extrapolation"]["q"])
        mx = t <= ex["t"][-1]
        qx = interp_quat(ex["t"], pose(ex, arm)[1], t[mx])
        rel = hemi(qmul(qx, qconj(qmul(np.broadcast_to(oq0, mu_q[mx].shape), mu_q[mx]))), np.array([1.0, 0, 0, 0]))
        w, x, y, z = np.moveaxis(rel, -1, 0)
        mine[f"extrapolation.P2.{hand}_yaw_offset_rad"] = np.mean(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))
        _, lqx = in_object(np.zeros((mx.sum(), 3)), qx, opx, oqx)
        mine[f"extrapolation.P2.{hand}_ang_err_obj_deg"] = np.degrees(np.sqrt(np.mean(qangle(lqx, mu_q[mx]) ** 2)))
    for P in (2, 1):
        a, b = load_csv(os.path.join(out, f"unperturbed_P{P}.csv")), load_csv(os.path.join(out, f"perturbed_P{P}.csv"))
        n = min(len(a["t"]), len(b["t"]))
        t0, t1 = M["perturbation_window_s"][:2]
        d_right = b["r_py"][:n] - a["r_py"][:n]
        d_left = b["l_att_py"][:n] - a["l_att_py"][:n]
        i = int(np.argmax(np.where((b["t"][:n] >= t0) & (b["t"][:n] < t1), np.abs(d_right), -1.0)))
        mine[f"perturbation.P{P}.left_shift_ratio"] = d_left[i] / d_right[i]
    failed = 0
    for key, v in mine.items():
        c = M
        for k in key.split("."):
            c = c[k]
        ok = abs(c - v) <= 1e-9 * max(1.0, abs(v))
        failed += not ok
        print(f"{key}: C++ {c:.12g}, numpy {v:.12g}: {'ok' if ok else 'FAILED'}")
    print(f"{len(mine) - failed} agree, {failed} differ")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
