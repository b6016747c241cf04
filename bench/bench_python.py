#!/usr/bin/python3
"""The Python package's speed against the C++ runtime, in one run on one model.

  /usr/bin/python3 bench/bench_python.py [--build-dir build/release] [--repeats 7] [--json OUT]

The model and trace are the host gate's (bench/gate_tick.cpp, docs/performance.md's
"trained K=10 P=2" rows): testkit/data/model_k10p2_trained.cpp and the 300-row trace of
testkit/data/trace.cpp, read from their C++ sources. The trace is resampled linearly to
the number of ticks over the same 3 s (quaternions renormalised), so every tick moves
the arms and the object and time only advances.

For each precision and order, in interleaved rounds (medians over --repeats):
  batch     Reproducer.reproduce over --ticks rows, against the runtime's tick alone
            over the same rows (Reproducer._native_seconds: the same compiled
            reproducer, its inputs converted beforehand): the batch's tick rate as a
            fraction of the native rate;
  tick      one Reproducer.tick call per row from a Python loop over --tick-rows rows
            (arguments prepared beforehand: row views of float64 arrays), minus the
            native tick over the same rows: the cost a Python caller adds per call,
            with fresh output arrays and with out= arrays.
Times are the thread's CPU time (time.thread_time, CLOCK_THREAD_CPUTIME_ID natively): the
machine is shared. The ratios come from one run; absolute times move with its load.
"""
import argparse
import json
import os
import re
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = [("double", "product-then-gmr"), ("double", "gmr-then-product"), ("float", "product-then-gmr"),
         ("float", "gmr-then-product"), ("fixed", "gmr-then-product")]


def c_array(path, pattern):
    """The initialiser of a generated C++ array, as the matched number strings."""
    with open(path) as f:
        src = f.read()
    body = src[src.index("= {") + 3:src.rindex("};")]
    return re.findall(pattern, body)


def gate_model_and_trace(np):
    model = bytes(int(x, 16) for x in c_array(os.path.join(ROOT, "testkit", "data", "model_k10p2_trained.cpp"),
                                              r"0x([0-9a-fA-F]{2})"))
    vals = c_array(os.path.join(ROOT, "testkit", "data", "trace.cpp"), r"([-+0-9.eE]+)f")
    # The trace is float; the gate converts each value to the tick's scalar (bipose_target::trace_input).
    tr = np.array([float(v) for v in vals], dtype=np.float32).astype(np.float64).reshape(-1, 34)
    # testkit/include/bipose/testkit/trace.hpp: t, left {p q v w}, right {p q v w}, object {p q}.
    poses = np.concatenate([tr[:, 0:8], tr[:, 14:21], tr[:, 27:34]], axis=1)  # the demonstration columns
    rates = np.concatenate([tr[:, 8:14], tr[:, 21:27]], axis=1)              # l_v l_w r_v r_w
    return model, poses, rates


def resample(np, poses, rates, n):
    t = np.linspace(poses[0, 0], poses[-1, 0], n)
    P = np.stack([np.interp(t, poses[:, 0], poses[:, c]) for c in range(poses.shape[1])], axis=1)
    P[:, 0] = t
    for q in (4, 11, 18):  # l_q, r_q, o_q (w first)
        P[:, q:q + 4] /= np.linalg.norm(P[:, q:q + 4], axis=1, keepdims=True)
    V = np.stack([np.interp(t, poses[:, 0], rates[:, c]) for c in range(rates.shape[1])], axis=1)
    return np.ascontiguousarray(P), np.ascontiguousarray(V)


def bench_case(bipose, np, model, P, V, Pt, Vt, precision, order, repeats):
    r = bipose.Reproducer(model, precision, order)
    _, _, st = r.reproduce(P, V)
    bad = sorted({bipose.status_name(int(s)) for s in st} - {"ok", "time_clamped"})
    if bad:
        raise SystemExit(f"bench_python: {precision} {order}: the trace gives {bad}")
    n, m = len(P), len(Pt)
    # Per-row arguments of the tick loop, made before it is timed (views, no copies).
    L = np.ascontiguousarray(np.concatenate([Pt[:, 1:8], Vt[:, 0:6]], axis=1))
    R = np.ascontiguousarray(np.concatenate([Pt[:, 8:15], Vt[:, 6:12]], axis=1))
    O = np.ascontiguousarray(Pt[:, 15:22])
    args = [(float(Pt[i, 0]), L[i], R[i], O[i]) for i in range(m)]
    out = (np.empty(14), np.empty(12))
    batch, native, tick_new, tick_out, tick_native = [], [], [], [], []
    tick = r.tick
    for _ in range(repeats):
        t0 = time.thread_time()
        r.reproduce(P, V)
        batch.append(time.thread_time() - t0)
        native.append(r._native_seconds(P, V, 1)[0])
        r.reset()
        t0 = time.thread_time()
        for a in args:
            tick(*a)
        tick_new.append(time.thread_time() - t0)
        r.reset()
        t0 = time.thread_time()
        for t, l, rr, o in args:
            tick(t, l, rr, o, out)
        tick_out.append(time.thread_time() - t0)
        tick_native.append(r._native_seconds(Pt, Vt, 1)[0])
    med = statistics.median
    return {
        "precision": precision, "order": order, "ticks": n, "tick_rows": m, "repeats": repeats,
        "batch_ns": med(batch) / n * 1e9, "native_ns": med(native) / n * 1e9,
        # Rate ratio per round (each round's batch and native run back to back), then the median.
        "batch_rate_ratio": med(nv / b for nv, b in zip(native, batch)),
        "tick_ns": med(tick_new) / m * 1e9, "tick_out_ns": med(tick_out) / m * 1e9,
        "tick_native_ns": med(tick_native) / m * 1e9,
        "tick_overhead_ns": med((p - nv) / m * 1e9 for p, nv in zip(tick_new, tick_native)),
        "tick_out_overhead_ns": med((p - nv) / m * 1e9 for p, nv in zip(tick_out, tick_native)),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--ticks", type=int, default=100000, help="rows of the batch (default 1e5)")
    ap.add_argument("--tick-rows", type=int, default=20000, help="rows of the per-call loop")
    ap.add_argument("--only", default="", help="PRECISION[:ORDER]: one case")
    ap.add_argument("--json", help="write the figures here")
    a = ap.parse_args()
    sys.path.insert(0, os.path.join(os.path.abspath(a.build_dir), "python"))
    import numpy as np
    import bipose

    raw, poses, rates = gate_model_and_trace(np)
    model = bipose.Model.from_bytes(raw, "testkit/data/model_k10p2_trained.cpp")
    P, V = resample(np, poses, rates, a.ticks)
    Pt, Vt = resample(np, poses, rates, a.tick_rows)
    rows = []
    for prec, order in CASES:
        if a.only and a.only not in (prec, f"{prec}:{order}"):
            continue
        r = bench_case(bipose, np, model, P, V, Pt, Vt, prec, order, a.repeats)
        rows.append(r)
        print(f"{prec:6s} {order:16s} batch {r['batch_ns']:7.0f} ns/tick, native {r['native_ns']:7.0f}: "
              f"rate {100 * r['batch_rate_ratio']:5.1f}% | tick() {r['tick_ns']:6.0f} ns, out= {r['tick_out_ns']:6.0f}, "
              f"native {r['tick_native_ns']:6.0f}: +{r['tick_overhead_ns']:4.0f} / +{r['tick_out_overhead_ns']:4.0f} ns",
              flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"model": model.name, "cases": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
