#!/usr/bin/python3
"""Generates docs/performance.md and docs/figures/perf_*.png.

One command, re-runnable after any runtime/training change (it configures and
builds what it needs in BUILD_DIR, -j2, only the bench targets):

  /usr/bin/python3 scripts/perf_report.py            # build/bench, full report (~10 min on 2 shared cores)
  /usr/bin/python3 scripts/perf_report.py --build-dir build/h-bench --note "runtime at abc123"

Every number in the document is measured here by the real code path or read
from a committed measurement file (tests/target/budgets.json, written by
scripts/target_gates.py), next to the command that reproduces it:
  - host instruction counts: valgrind callgrind on bench/gate_tick.cpp and
    bench/gate_train.cpp (scripts/bench_gate.py's drivers): deterministic, used
    for every plot and for the gate;
  - wall clock: Google Benchmark suites bench_runtime, bench_train, bench_sim
    (median and max over repetitions, CPU time): indicative only on a shared
    machine;
  - the opt-in x86-64-v3 build (preset release-v3, if configured): its
    instruction counts, and its tick against the baseline build's in
    interleaved rounds of one run (their ratio);
  - the Python package (where BUILD_DIR has it): bench/bench_python.py, its batch and
    its tick() against the native tick in one run (--python-only: that section alone,
    replaced in the existing page);
  - the arithmetic the tick executes: the floating-point multiplications of the
    same callgrind runs, per instruction (bench_gate.callgrind_profile: every
    multiply or FMA instruction executed, times its lanes), in total and by
    function. Nothing is modelled by hand.
"""
import argparse
import json
import statistics
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_gate  # noqa: E402
from generated_docs import DOCS  # noqa: E402  (what the page describes)

ROOT = bench_gate.ROOT
# The precisions in the page's order (double rows first); the orders, from `bipose schema --json`
# (load_schema), and the gate's tick cases, every precision with every order.
SCALARS = ("double", "float")
ORDERS = SHORT = TICKS = None
TARGETS = ["gate_tick", "gate_train", "bench_runtime", "bench_train", "bench_sim", "bipose"]


def load_schema(build_dir):
    global ORDERS, SHORT, TICKS
    exe = os.path.join(build_dir, "tools", "bipose")
    schema = json.loads(subprocess.run([exe, "schema", "--json"], stdout=subprocess.PIPE, check=True,
                                       text=True).stdout)
    ORDERS = tuple(schema["orders"])
    SHORT = {o: "".join(w[0] for w in o.split("-")) for o in ORDERS}  # ptg, gtp
    TICKS = [(s, o) for s in SCALARS for o in ORDERS]


# ----------------------------------------------------------------------------
# measurements
# ----------------------------------------------------------------------------
def ensure_built(build_dir, targets):
    if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
        subprocess.run(["cmake", "-S", ROOT, "-B", build_dir, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release"], check=True,
                       stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", build_dir, "-j2", "--target"] + targets, check=True)


def cg(bin_dir, driver, args, div=1):
    return round(bench_gate.callgrind_count(os.path.join(bin_dir, driver), args) / div)


def cgp(bin_dir, driver, args, div=1):
    """(insn, multiplications, {function: multiplications}) per call, one callgrind run."""
    r = bench_gate.callgrind_profile(os.path.join(bin_dir, driver), args)
    return (round(r["insn"] / div), round(r["mults"] / div),
            {f: n / div for f, n in r["mults_by_function"].items()})


def gbench(exe, args):
    """Runs a Google Benchmark executable; returns {run_name: {aggregate: benchmark dict}}."""
    if not os.path.exists(exe):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "gb.json")
        cmd = [exe, f"--benchmark_out={out}", "--benchmark_out_format=json", "--benchmark_report_aggregates_only=true"] + args
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            print(p.stderr, file=sys.stderr)
            return None
        with open(out) as f:
            js = json.load(f)
    res = {}
    for b in js["benchmarks"]:
        if b.get("error_occurred"):
            res.setdefault(b["run_name"], {})["error"] = b.get("error_message", "error")
            continue
        agg = b.get("aggregate_name", "single")
        res.setdefault(b["run_name"], {})[agg] = b
    return res


def fit_affine(meas, model):
    """Least-squares (c, d) in meas ≈ c·model + d: c instructions per multiplication, d the
    K-independent work (input checks, frames, dynamical system, status)."""
    n = len(meas)
    mx, my = sum(model) / n, sum(meas) / n
    sxx = sum((x - mx) ** 2 for x in model)
    c = sum((x - mx) * (y - my) for x, y in zip(model, meas)) / sxx if sxx else 0.0
    return c, my - c * mx


def git_rev():
    try:
        rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True).stdout.strip()
        paths = DOCS["docs/performance.md"][1]
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", *paths],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True).stdout.strip()
        if not rev:
            return "(not a git checkout)"
        described = "/".join(p for p in paths if not p.startswith(":"))
        return rev + (f" + uncommitted changes in {described}" if dirty else "")
    except OSError:
        return "(unknown)"


# The revision whose gate budgets stand for the runtime before the kernel
# layer (one factorisation and solve module, structure-of-arrays ticks, the
# generic path on the same kernels): the "before" column of that section.
BEFORE_KERNEL_LAYER = "b3fd16b"


def budgets_at(rev, path):
    """A budgets file as committed at rev (None without git or that revision)."""
    try:
        p = subprocess.run(["git", "-C", ROOT, "show", f"{rev}:{path}"], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
        return json.loads(p.stdout) if p.returncode == 0 else None
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------
# the Python package (bench/bench_python.py)
# ----------------------------------------------------------------------------
PY_HEADING = "## The Python package against the native tick (bench/bench_python.py)"


def python_bench(build_dir, reps):
    """bench/bench_python.py's figures ({"model", "cases"}), or None without the package built."""
    if not os.path.exists(os.path.join(build_dir, "python", "bipose", "__init__.py")):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "py.json")
        p = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "bench_python.py"), "--build-dir", build_dir,
                            "--repeats", str(reps), "--json", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
        if p.returncode != 0:
            print(p.stderr, file=sys.stderr)
            return None
        with open(out) as f:
            return json.load(f)


def python_rows(py, cmd):
    """The summary table's rows of the Python package."""
    rows = []
    for c in py["cases"]:
        rows.append(f"| Python batch `reproduce` of {c['ticks']:,} ticks, {c['precision']} {c['order']}: tick rate / native "
                    f"tick rate (ns/tick batch, native) | **{100 * c['batch_rate_ratio']:.0f}%** ({c['batch_ns']:,.0f}, "
                    f"{c['native_ns']:,.0f}) | {cmd} |")
        rows.append(f"| Python `tick()` call, {c['precision']} {c['order']}: ns above the native tick, new outputs / "
                    f"`out=` arrays | **{c['tick_overhead_ns']:,.0f} / {c['tick_out_overhead_ns']:,.0f}** | {cmd} |")
    return rows


def python_section(py, cmd, reps):
    L = [PY_HEADING + "\n"]
    w = L.append
    w(f"Measured at git {git_rev()}.\n")
    w(f"{cmd}: the host gate's trained K = 10, P = 2 model and its 300-row trace (testkit/data, as")
    w("`gate_tick`), resampled to the rows of each measurement over the same 3 s, so every tick moves. *Native*")
    w("is the runtime's tick alone over the same rows, compiled in the same extension (`Reproducer._native_seconds`:")
    w("inputs converted before the loop; the extension's capacity, K <= 64); the batch and the Python loop convert")
    w("theirs. Thread CPU time, medians")
    w(f"over {reps} interleaved rounds; each round's ratio is taken within the round, so the machine's load cancels.")
    w(f"The per-call cost is a Python loop of `tick(t, left, right, object)` over {py['cases'][0]['tick_rows']:,} rows (arguments prepared")
    w("as float64 row views), minus the native tick over the same rows: with new output arrays, and with `out=`")
    w("arrays written in place.\n")
    w("| precision | order | batch ns/tick | native ns/tick | batch rate / native | tick() ns | tick(out=) ns | native ns | above native: new / out= |")
    w("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for c in py["cases"]:
        w(f"| {c['precision']} | {c['order']} | {c['batch_ns']:,.0f} | {c['native_ns']:,.0f} | {100 * c['batch_rate_ratio']:.0f}% | "
          f"{c['tick_ns']:,.0f} | {c['tick_out_ns']:,.0f} | {c['tick_native_ns']:,.0f} | {c['tick_overhead_ns']:,.0f} / "
          f"{c['tick_out_overhead_ns']:,.0f} |")
    w("")
    w("A float64 C-contiguous numpy argument is read in place from the array object (no call into numpy), the")
    w("status string is made once, the GIL is kept for a tick (releasing it costs more than it saves) and released")
    w("for a batch. What remains of a call is pybind11's dispatch, the output arrays and the tuple, and the Python")
    w("loop itself.\n")
    return L


def python_only(a, bd):
    """--python-only: measures the Python package and replaces that section (and its summary rows) in the page."""
    py = python_bench(bd, a.reps)
    if py is None:
        print("perf_report: no Python package in " + bd, file=sys.stderr)
        return 1
    cmd = f"`/usr/bin/python3 bench/bench_python.py --build-dir {os.path.relpath(bd, ROOT)} --repeats {a.reps}`"
    with open(a.o) as f:
        lines = f.read().split("\n")
    lines = [ln for ln in lines if not ln.startswith("| Python ")]
    if PY_HEADING in lines:
        i = lines.index(PY_HEADING)
        j = next(k for k in range(i + 1, len(lines)) if lines[k].startswith("## "))
        del lines[i:j]
    else:
        i = lines.index("## The gate (README command (2))")
    lines[i:i] = "\n".join(python_section(py, cmd, a.reps)).split("\n")
    # The summary rows go at the end of the "Every figure" table.
    t = lines.index("## Every figure")
    end = next(k for k in range(t + 3, len(lines)) if not lines[k].startswith("|"))
    lines[end:end] = python_rows(py, cmd)
    with open(a.o, "w") as f:
        f.write("\n".join(lines))
    print(f"wrote {a.o} (Python section only)")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build", "bench"))
    ap.add_argument("--no-build", action="store_true", help="do not configure/build the bench targets")
    ap.add_argument("--note", default="", help="extra note on what was measured (printed in the doc)")
    ap.add_argument("--no-wallclock", action="store_true", help="skip the Google Benchmark suites")
    ap.add_argument("--reps", type=int, default=5, help="Google Benchmark repetitions (default 5)")
    ap.add_argument("--v3-build-dir", default=os.path.join(ROOT, "build", "release-v3"),
                    help="the x86-64-v3 build (preset release-v3) measured beside it; skipped if not configured")
    ap.add_argument("--python-only", action="store_true",
                    help="measure only the Python package (bench/bench_python.py; builds bipose_python) and "
                         "replace its section and rows in the existing page")
    ap.add_argument("-o", default=os.path.join(ROOT, "docs", "performance.md"))
    a = ap.parse_args()
    bd = os.path.abspath(a.build_dir)
    if a.python_only:
        if not a.no_build and os.path.isdir(os.path.join(bd, "python")):
            ensure_built(bd, ["bipose_python"])
        return python_only(a, bd)
    bin_dir = os.path.join(bd, "bench")
    rel_bd = os.path.relpath(bd, ROOT)
    rb = rel_bd + "/bench"  # for the commands printed in the doc
    if not a.no_build:
        ensure_built(bd, TARGETS)
    v3d = os.path.abspath(a.v3_build_dir)
    have_v3 = os.path.exists(os.path.join(v3d, "CMakeCache.txt"))
    if have_v3 and not a.no_build:
        ensure_built(v3d, ["gate_tick", "bench_runtime"])
    if not a.no_build and os.path.isdir(os.path.join(bd, "python")):
        ensure_built(bd, ["bipose_python"])  # the Python package, where it is configured
    load_schema(bd)
    figdir = os.path.join(ROOT, "docs", "figures")
    os.makedirs(figdir, exist_ok=True)
    try:
        with open("/proc/loadavg") as f:
            load = " ".join(f.read().split()[:3])
    except OSError:
        load = "?"
    cxx = bench_gate.compiler_id(bd)

    print("perf_report: callgrind, gate cases", flush=True)
    prof = {(s, o): cgp(bin_dir, "gate_tick", [s, o, "300"], 300) for s, o in TICKS}
    host = {k: v[0] for k, v in prof.items()}
    # With every component formed (the time weights' floor at 0): the bound of a tick at any t.
    every = {s: cg(bin_dir, "gate_tick", [s, "product-then-gmr", "300", "every-component"], 300)
             for s in SCALARS}
    nsf = bench_gate.BASELINE_TICKS
    host_sf = {(s, o): cg(bin_dir, "gate_tick", [s, o, str(nsf), "straightforward"], nsf)
               for s, o in TICKS}
    v3 = {}
    if have_v3:
        print("perf_report: callgrind, x86-64-v3 build", flush=True)
        v3p = {(s, o): cgp(os.path.join(v3d, "bench"), "gate_tick", [s, o, "300"], 300)
               for s, o in TICKS}
        v3 = {k: v[0] for k, v in v3p.items()}
    with open(os.path.join(ROOT, "tests", "target", "budgets.json")) as f:
        tb = json.load(f)
    print("perf_report: callgrind, K and P sweeps", flush=True)
    Ks = [1, 2, 3, 4, 6, 8, 10, 12, 14, 16]
    sweepKp = {(P, o, K): cgp(bin_dir, "gate_tick", ["double", o, "100", str(K), str(P)], 100)
               for P in (1, 2) for o in ORDERS for K in Ks}
    sweepK = {k: v[0] for k, v in sweepKp.items()}
    KsG = [1, 4, 10, 16]
    sweepGp = {(P, o, K): cgp(bin_dir, "gate_tick", ["double", o, "100", str(K), str(P), "generic"], 100)
               for P in (1, 2, 3) for o in ORDERS for K in KsG}
    sweepG = {k: v[0] for k, v in sweepGp.items()}
    print("perf_report: callgrind, training", flush=True)
    IT = 3
    tr_demos = {n: cg(bin_dir, "gate_train", [str(n), "4", "10", str(IT)]) for n in (1, 2, 4)}
    tr_secs = {s: cg(bin_dir, "gate_train", ["2", str(s), "10", str(IT)]) for s in (2, 4, 8)}
    tr_K = {K: cg(bin_dir, "gate_train", ["2", "4", str(K), str(IT)]) for K in (2, 5, 10, 15)}

    gb_rt = gb_tr = gb_sim = gb_py = None
    if not a.no_wallclock:
        print("perf_report: bench_runtime", flush=True)
        gb_rt = gbench(os.path.join(bin_dir, "bench_runtime"), [f"--benchmark_repetitions={a.reps}", "--benchmark_min_time=0.05"])
        print("perf_report: bench_train", flush=True)
        gb_tr = gbench(os.path.join(bin_dir, "bench_train"), [f"--benchmark_repetitions={a.reps}", "--benchmark_min_time=0.01"])
        if have_v3:
            # Baseline and x86-64-v3 ticks interleaved, three rounds: their ratio is measured in one run.
            print("perf_report: bench_runtime, baseline and x86-64-v3", flush=True)
            flt = "--benchmark_filter=BM_tick<(double|float)>/order:[01]/obj_moves:0$"
            rounds = [(gbench(os.path.join(bin_dir, "bench_runtime"), [flt, "--benchmark_repetitions=3", "--benchmark_min_time=0.3"]),
                       gbench(os.path.join(v3d, "bench", "bench_runtime"), [flt, "--benchmark_repetitions=3", "--benchmark_min_time=0.3"]))
                      for _ in range(3)]
        print("perf_report: bench_python", flush=True)
        gb_py = python_bench(bd, a.reps)
        print("perf_report: bench_sim", flush=True)
        gb_sim = gbench(os.path.join(bin_dir, "bench_sim"), [f"--benchmark_repetitions={a.reps}", "--benchmark_min_time=0.2"])

    def gb_cell(res, name, unit="us"):
        """(median, max) of CPU time and the max of worst_us, or None."""
        if not res or name not in res or "median" not in res[name]:
            return None
        med, mx = res[name]["median"], res[name].get("max", res[name]["median"])
        scale = {"us": {"us": 1, "ms": 1e3, "ns": 1e-3}, "ms": {"ms": 1, "us": 1e-3, "ns": 1e-6}}[unit]
        f = scale[med["time_unit"]]
        return med["cpu_time"] * f, mx["cpu_time"] * f, mx.get("worst_us")

    rt_cmd = f"`{rb}/bench_runtime --benchmark_repetitions={a.reps} --benchmark_filter='%s'`"

    def vs_straightforward(fast, slow, row, speedup, cmd):
        """Where a bench_runtime benchmark and its straightforward counterpart both ran: row(fast cell, slow
        cell), then the speed-up (the ratio of their medians) labelled speedup, with the command cmd."""
        f, sl = gb_cell(gb_rt, fast), gb_cell(gb_rt, slow)
        if f and sl:
            w(row(f, sl))
            w(f"| **speed-up** {speedup} | **{sl[0] / f[0]:.1f}×** | {cmd} |")
    tr_cmd = f"`{rb}/bench_train --benchmark_repetitions={a.reps} --benchmark_filter='%s'`"

    L = []
    w = L.append
    w("# Performance\n")
    w("Generated by `/usr/bin/python3 scripts/perf_report.py`; do not edit by hand. Every number below comes from the")
    w("command beside it. Regenerate after any runtime or training change with that one command (it builds the bench")
    w(f"targets in `build/bench` with `-j2`; `--build-dir DIR` to use another release build).\n")
    w(f"Measured on: git {git_rev()}; compiler {cxx}; load average at the start: {load} on 2 shared cores."
      + (f" {a.note}" if a.note else ""))
    w("")
    w("Two kinds of numbers: **instruction counts** (valgrind callgrind, host; QEMU -icount, target) are deterministic")
    w("and drive the plots, the model comparisons and the gate; **wall-clock** times (Google Benchmark, CPU time, median")
    w(f"and max over {a.reps} repetitions of the repetition means) are indicative only: this machine has 2 cores shared")
    w("by several builds. The *worst call* is the largest thread-CPU time of a single call in a separate pass after the")
    w("timed loop that starts from a reset (so it includes the first, cache-building tick; preemption excluded, one")
    w("clock_gettime included; on this virtual machine a worst call of milliseconds is time taken from the guest, not")
    w("work of the code); the deterministic per-tick worst case is the target's insn/tick (max).\n")

    # ------------------------------------------------------------------ summary table
    w("## Every figure\n")
    w("| figure | value | command |")
    w("|---|---:|---|")
    for s in SCALARS:
        for o in ORDERS:
            w(f"| host {s} {o}, trained K=10 P=2, insn/tick (mean of 300) | {host[(s, o)]:,} | `/usr/bin/python3 scripts/bench_gate.py --only tick.{s}.{o}` |")
        w(f"| host {s} product-then-gmr with every component formed (the bound at any t), insn/tick | {every[s]:,} | `/usr/bin/python3 scripts/bench_gate.py --only tick.{s}.product-then-gmr.every-component` |")
    for s, o in TICKS:
        w(f"| host {s} {o}, the same ticks straightforward (dense, inverses), insn/tick | {host_sf[(s, o)]:,} | `/usr/bin/python3 scripts/bench_gate.py --only tick.{s}.{o}` |")
        w(f"| **speed-up in instructions**, {s} {o} (deterministic) | **{host_sf[(s, o)] / host[(s, o)]:.1f}×** | (the two rows above) |")
    for cpu in ("cortex-m4f", "cortex-m7", "cortex-m3"):
        if cpu not in tb:
            continue
        for o in list(ORDERS) + [f"{o_}-every-component" for o_ in ORDERS]:
            for stat in ("mean", "max"):
                k = f"{o}.insn_per_tick_{stat}"
                if k in tb[cpu]:
                    w(f"| {cpu} float {o}, insn/tick ({stat}) | {tb[cpu][k]:,} | `scripts/target_gates.py` (tests/target/budgets.json) |")
    for o in ORDERS:
        mults = prof[("double", o)][1]
        w(f"| host double {o}: multiplications executed per tick, and insn per multiplication | {mults:,} ({host[('double', o)] / mults:.2f}) | `scripts/bench_gate.py`'s `callgrind_profile` on the row above |")
    for o in ORDERS:
        gi, gm, _ = sweepGp[(3, o, 10)]
        w(f"| generic path {o}, K=10 P=3 D=15, host double insn/call | {gi:,} | `{rb}/gate_tick double {o} 100 10 3 generic` under callgrind |")
        w(f"| generic path {o}: multiplications per call, and insn per multiplication | {gm:,} ({gi / gm:.2f}) | `callgrind_profile`, the same run |")
    w(f"| training: preprocess + {IT} EM iterations, 2 demos × 4 s, K=10, insn | {tr_K[10]:,} | `{rb}/gate_train 2 4 10 {IT}` under callgrind |")
    rv3 = os.path.relpath(v3d, ROOT)
    for s, o in TICKS:
        if (s, o) in v3:
            w(f"| host x86-64-v3 build (AVX2, FMA) {s} {o}, insn/tick | {v3[(s, o)]:,} | `/usr/bin/python3 scripts/bench_gate.py --build-dir {rv3} --budget bench/budgets/host-v3.json --only tick.{s}.{o}` |")
    if have_v3 and not a.no_wallclock:
        for s in SCALARS:
            for oi, o in enumerate(ORDERS):
                name = f"BM_tick<{s}>/order:{oi}/obj_moves:0"
                base = [gb_cell(r[0], name) for r in rounds]
                vec = [gb_cell(r[1], name) for r in rounds]
                if all(base) and all(vec):
                    mb, mv = statistics.median(c[0] for c in base), statistics.median(c[0] for c in vec)
                    w(f"| tick {s} {o}, object static: baseline / x86-64-v3 build, µs (median of 3 interleaved rounds) | "
                      f"{mb:.2f} / {mv:.2f} ({mb / mv:.2f}×) | `{rb}/bench_runtime` and `{rv3}/bench/bench_runtime`, --benchmark_filter='{name}' |")
    if gb_rt:
        for s in SCALARS:
            for oi, o in enumerate(ORDERS):
                for mv in (0, 1):
                    c = gb_cell(gb_rt, f"BM_tick<{s}>/order:{oi}/obj_moves:{mv}")
                    if c:
                        w(f"| tick {s} {o}, K=10 P=2, object {'moving' if mv else 'static'}: µs median / max / worst call | "
                          f"{c[0]:.2f} / {c[1]:.2f} / {c[2]:.1f} | {rt_cmd % f'BM_tick<{s}>/order:{oi}/obj_moves:{mv}'} |")
                sf = f"BM_straightforward<{s}>/order:{oi}"
                vs_straightforward(f"BM_tick<{s}>/order:{oi}/obj_moves:0", sf, lambda fast, slow: (
                    f"| straightforward tick {s} {o} (dense, inverses): µs median / max | {slow[0]:.2f} / {slow[1]:.2f} | {rt_cmd % sf} |"),
                    f"runtime vs straightforward, {s} {o} (medians)", "(the two rows above)")
            for oi, o in enumerate(ORDERS):
                gen, sf = f"BM_generic_KP<{s}>/order:{oi}/K:10/P:3", f"BM_straightforward_generic<{s}>/order:{oi}/P:3"
                vs_straightforward(gen, sf, lambda fast, slow: (
                    f"| generic evaluate {s} {o}, K=10 P=3: µs median / max / worst call | {fast[0]:.2f} / {fast[1]:.2f} / {fast[2]:.1f} | {rt_cmd % gen} |"),
                    f"generic vs straightforward, {s} {o}, P=3", rt_cmd % sf)
            for oi, o in enumerate(ORDERS):
                for K in (10, 16):
                    c = gb_cell(gb_rt, f"BM_load<{s}>/order:{oi}/K:{K}")
                    if c:
                        w(f"| model load (validate + precompute) {s} {o}, K={K} P=2: µs median / max | {c[0]:.1f} / {c[1]:.1f} | {rt_cmd % f'BM_load<{s}>/order:{oi}/K:{K}'} |")
    if gb_tr:
        c = gb_cell(gb_tr, "BM_TrainBimanual_4x8s_100Hz_K10_P2", "ms")
        if c:
            w(f"| training to convergence, 4 demos × 8 s, K=10 P=2: ms median / max | {c[0]:.0f} / {c[1]:.0f} | {tr_cmd % 'BM_TrainBimanual'} |")
        c = gb_cell(gb_tr, "BM_EMIteration_K10_P2", "ms")
        if c:
            w(f"| one EM iteration, 3200 samples, K=10 P=2: ms median / max | {c[0]:.1f} / {c[1]:.1f} | {tr_cmd % 'BM_EMIteration'} |")
        for oi, o in enumerate(ORDERS):
            c = gb_cell(gb_tr, f"BM_HostReproductionStep_K10_P2/order:{oi}")
            if c:
                w(f"| host (training library) reproduction step {o}: µs median / max | {c[0]:.1f} / {c[1]:.1f} | {tr_cmd % f'BM_HostReproductionStep_K10_P2/order:{oi}'} |")
    if gb_sim:
        for i, n in enumerate(("runge-kutta-merson", "semi-explicit-euler2")):
            c = gb_cell(gb_sim, f"BM_PlantStep/integrator:{i}")
            if c:
                st = gb_sim[f"BM_PlantStep/integrator:{i}"]["median"].get("integrator_steps_per_tick", 0)
                w(f"| Simbody plant, one 1 ms control tick ({n}): µs median / max / worst tick | {c[0]:.0f} / {c[1]:.0f} / {c[2]:.0f} "
                  f"({st:.1f} integrator steps/tick) | `{rb}/bench_sim --benchmark_repetitions={a.reps}` |")
    py_cmd = f"`/usr/bin/python3 bench/bench_python.py --build-dir {rel_bd} --repeats {a.reps}`"
    if gb_py:
        for row in python_rows(gb_py, py_cmd):
            w(row)
    if a.no_wallclock:
        w("| wall-clock figures | skipped (`--no-wallclock`) | |")
    w("")

    # ------------------------------------------------------------------ before / after
    hb = budgets_at(BEFORE_KERNEL_LAYER, "bench/budgets/host.json")
    tbb = budgets_at(BEFORE_KERNEL_LAYER, "tests/target/budgets.json")
    if hb:
        w("## Before and after the kernel layer\n")
        w(f"*Before*: the gates' budgets as committed at git {BEFORE_KERNEL_LAYER} (`git show {BEFORE_KERNEL_LAYER}:bench/budgets/host.json`,")
        w(f"`…:tests/target/budgets.json`; each is the count the gate measured at that revision). *Now*: this run")
        w("(host), tests/target/budgets.json (target). Instructions per tick or call; ratio = before / now. Before, a")
        w("tick formed every component; now it forms those whose time weight is at least epsilon times the largest")
        w("(docs/runtime.md \"Time weights\"), and the rows *every component formed* are the bound at any t.\n")
        w("| figure | before | now | ratio |")
        w("|---|---:|---:|---:|")
        rows = []
        for s_ in SCALARS:
            for o in ORDERS:
                rows.append((f"host {s_} {o}, K=10 P=2, insn/tick", hb["budgets"].get(f"tick.{s_}.{o}"), host[(s_, o)]))
            rows.append((f"host {s_} product-then-gmr, every component formed, insn/tick",
                         hb["budgets"].get(f"tick.{s_}.product-then-gmr"), every[s_]))
        for o in ORDERS:
            rows.append((f"generic path {o}, K=10 P=3 D=15, host double insn/call",
                         hb["budgets"].get(f"generic.double.{o}.K10P3"), sweepG[(3, o, 10)]))
        for cpu in ("cortex-m4f", "cortex-m3"):
            for o in ORDERS:
                for sfx in ("", "-every-component"):
                    k, kn = f"{o}.insn_per_tick_mean", f"{o}{sfx}.insn_per_tick_mean"
                    if tbb and cpu in tbb and cpu in tb and k in tbb[cpu] and kn in tb[cpu]:
                        label = f"{cpu} float {o}" + (", every component formed" if sfx else "")
                        rows.append((f"{label}, insn/tick (mean)", tbb[cpu][k], tb[cpu][kn]))
        for label, before, now in rows:
            if before:
                w(f"| {label} | {before:,} | {now:,} | {before / now:.2f}× |")
        w("")

    # ------------------------------------------------------------------ arithmetic executed
    w("## Arithmetic the tick executes\n")
    w("The floating-point multiplications of the measured code, counted from the same callgrind runs per instruction")
    w("(`scripts/bench_gate.py`'s `callgrind_profile`: every multiply or FMA instruction of the driver binary that")
    w("ran, times its lanes; an FMA is one multiply-add, a packed SSE2 `mulpd` two). A multiply-add of scalar code")
    w("is one multiplication here. libm's `exp` and `atan2` are not counted; divisions and square roots are not")
    w("multiplications. Padding lanes count as well: K = 10 fills two-double vectors exactly, but four floats (or four")
    w("doubles with AVX) take 12 lanes and eight floats 16, which is why those rows count more. The bimanual A =")
    w("blkdiag(1, R, E, R, E) is block-orthogonal, so the congruence A Λ Aᵀ touches only the lower block triangle, and")
    w("each per-component product takes one Cholesky with one forward solve at the known t (docs/runtime.md \"Storage")
    w("and kernels\"). The driver's `run` holds `tick` and what it inlines.\n")
    w("| build | order | insn/tick | multiplications/tick | insn per multiplication |")
    w("|---|---|---:|---:|---:|")
    for build, p in [("host", prof)] + ([("host x86-64-v3", v3p)] if have_v3 else []):
        for s, o in TICKS:
            i, m_, _ = p[(s, o)]
            w(f"| {build} {s} | {o} | {i:,} | {m_:,} | {i / m_:.2f} |")
    w("")

    def short(fn):
        """A function's name without namespaces, return type, arguments and template arguments."""
        head = fn.replace("(anonymous namespace)", "anonymous").split("(")[0]
        depth, out = 0, ""
        for ch in head:
            depth += ch == "<"
            if depth == 0:
                out += ch
            depth -= ch == ">"
        out = out.split()[-1] if out.split() else head
        return out.split("::")[-1]

    for o in ORDERS:
        _, total, by_fn = prof[("double", o)]
        w(f"**Where the multiplications are: host double {o}, trained K = 10, P = 2 (per tick)**\n")
        w("| function (inlined callees included) | multiplications | share |")
        w("|---|---:|---:|")
        merged = {}
        for f, n in by_fn.items():
            merged[short(f)] = merged.get(short(f), 0) + n
        rest = total
        for f, n in sorted(merged.items(), key=lambda x: -x[1])[:6]:
            w(f"| `{f}` | {n:,.0f} | {100 * n / total:.0f}% |")
            rest -= n
        w(f"| everything else | {rest:,.0f} | {100 * rest / total:.0f}% |")
        w("")
    w("On SSE2 a multiply-add of two vectors from memory is three instructions (load, multiply, add), so about 1.5")
    w("instructions per multiplication is the floor of the packed kernels; loads, stores, loop control, `exp` in the")
    w("weights, divisions, square roots, the fault checks and the dynamical system of `tick` make up the rest.\n")

    # ------------------------------------------------------------------ K and P sweeps + plots
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w("## Cost versus K (bimanual tick, host, double, callgrind)\n")
    w("Random factory models (`testkit/include/bipose/testkit/model_factory.hpp`, seed 20150928), the 300-row target trace (partner frame")
    w(f"moving, object static), 100 ticks: `{rb}/gate_tick double ORDER 100 K P` under")
    w("`valgrind --tool=callgrind --collect-atstart=no` (or `scripts/bench_gate.py`'s `callgrind_count`). Instructions")
    w("per tick; in brackets the multiplications of the same run. The fit below is instructions ≈ c·multiplications + d")
    w("(least squares over K): c the instructions per multiplication, d the K-independent work of a tick.")
    w("Wall clock of the same sweep: `BM_tick_KP` in bench_runtime (table below).\n")
    w("| K | " + " | ".join(f"P={P} {SHORT[o]}" for P in (1, 2) for o in ORDERS) + " |")
    w("|---:|" + "---:|" * 4)
    for K in Ks:
        cells = [f"{sweepK[(P, o, K)]:,} ({sweepKp[(P, o, K)][1]:,})" for P in (1, 2) for o in ORDERS]
        w(f"| {K} | " + " | ".join(cells) + " |")
    w("")
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    colors = {(1, ORDERS[0]): "tab:blue", (1, ORDERS[1]): "tab:cyan", (2, ORDERS[0]): "tab:red", (2, ORDERS[1]): "tab:orange"}
    w("| series | fitted insn per multiplication c | fixed part d (insn) | largest deviation from c·mults + d |")
    w("|---|---:|---:|---:|")
    for P in (1, 2):
        for o in ORDERS:
            meas = [sweepK[(P, o, K)] for K in Ks]
            mod = [sweepKp[(P, o, K)][1] for K in Ks]
            c, d = fit_affine(meas, mod)
            dev = max(abs(m - (c * x + d)) / m for m, x in zip(meas, mod))
            w(f"| P={P} {o} | {c:.2f} | {d:,.0f} | {dev * 100:.1f}% |")
            col = colors[(P, o)]
            ax.plot(Ks, meas, "o", color=col, label=f"measured P={P} {o}")
            ax.plot(Ks, [c * x + d for x in mod], "-", color=col, alpha=0.7, label=f"{c:.2f}·mults + {d:,.0f}")
    w("")
    ax.set_xlabel("K (components)")
    ax.set_ylabel("instructions per tick (host, double)")
    ax.set_title("bipose bimanual tick vs K (callgrind; lines: c·multiplications + d)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "perf_tick_vs_K.png"), dpi=110)
    plt.close(fig)
    w("![instructions per tick vs K](figures/perf_tick_vs_K.png)\n")
    w("A tick forms only the components whose time weight is at least epsilon times the largest (docs/runtime.md")
    w("\"Time weights\"), so the terms below count the components formed at a tick, not K. The product-then-gmr tick")
    w("with a moving partner frame grows with them by the per-component Cholesky and congruence (O(K·D³) +")
    w("O(K·P·D²)); with P = 1 (object frame alone, static) the products of every component are cached and only the")
    w("O(K·D) GMR runs per tick. gmr-then-product grows by the per-frame GMR covariance O(K·P·D²). The factory models")
    w("spread their components over the same time range, so past a few components more of them weigh nothing at any")
    w("tick and the curves level off. The bound, every component formed, is measured on the trained model (above).\n")

    w("## Cost versus P (generic path `bipose::evaluate`, host, double, callgrind)\n")
    w("The bimanual schema has P ≤ 2, so P = 3 uses the generic path with generic D = 15 factory models and dense frames:")
    w("frame 0 the partner frame (changes every call, so every component is recomputed), frame 1 the object frame,")
    w(f"frame 2 a fixed second object-like frame. `{rb}/gate_tick double ORDER 100 K P generic` under callgrind;")
    w("in brackets the multiplications of the same run (one changed frame per call).\n")
    w("| K | " + " | ".join(f"P={P} {SHORT[o]}" for o in ORDERS for P in (1, 2, 3)) + " |")
    w("|---:|" + "---:|" * 6)
    for K in KsG:
        cells = [f"{sweepG[(P, o, K)]:,} ({sweepGp[(P, o, K)][1]:,})" for o in ORDERS for P in (1, 2, 3)]
        w(f"| {K} | " + " | ".join(cells) + " |")
    w("")
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
    fitsG = {}
    for ax, o in zip(axs, ORDERS):
        meas_all, mod_all = [], []
        for K in KsG:
            meas_all += [sweepG[(P, o, K)] for P in (1, 2, 3)]
            mod_all += [sweepGp[(P, o, K)][1] for P in (1, 2, 3)]
        c, d = fit_affine(meas_all, mod_all)
        fitsG[o] = (c, d, max(abs(m - (c * x + d)) / m for m, x in zip(meas_all, mod_all)))
        for K, col in zip(KsG, ("tab:blue", "tab:green", "tab:red", "tab:purple")):
            ax.plot([1, 2, 3], [sweepG[(P, o, K)] for P in (1, 2, 3)], "o", color=col, label=f"measured K={K}")
            ax.plot([1, 2, 3], [c * sweepGp[(P, o, K)][1] + d for P in (1, 2, 3)], "-", color=col, alpha=0.7)
        ax.set_title(f"generic evaluate, {o}\n(lines: {c:.2f}·multiplications + {d:,.0f})", fontsize=9)
        ax.set_xlabel("P (task frames)")
        ax.set_xticks([1, 2, 3])
        ax.set_ylabel("instructions per call (host, double)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "perf_tick_vs_P.png"), dpi=110)
    plt.close(fig)
    w("![instructions per call vs P](figures/perf_tick_vs_P.png)\n")
    w("| order | fitted insn per multiplication c | fixed part d | largest deviation over K, P |")
    w("|---|---:|---:|---:|")
    for o in ORDERS:
        c, d, dev = fitsG[o]
        w(f"| {o} | {c:.2f} | {d:,.0f} | {dev * 100:.1f}% |")
    w("")
    w("The generic product-then-gmr path transforms every component's D × D precision with the dense A⁻¹ of each")
    w("frame that moved, from the precision's factor Z (Λ = ZᵀZ): Y = Z A⁻¹ and YᵀY, D²(D+1) per component, W components")
    w("at a time on x86-64 (the static frames are cached with their frame): cost linear in K with the D³ factor, nearly")
    w("flat in P here (one frame moves), which the bimanual block-orthogonal path avoids.")
    w("The generic gmr-then-product path is dominated by the per-frame Cholesky, L⁻¹A⁻¹ and its Gram matrix (O(P·D³))")
    w("plus the per-frame GMR (O(K·P·D²)), so it grows with P much more than with K.\n")
    w("Bimanual P = 1 → 2 (table above, K = 10): "
      + ", ".join(f"{o} {sweepK[(1, o, 10)]:,} → {sweepK[(2, o, 10)]:,}" for o in ORDERS) + " insn/tick.\n")

    # ------------------------------------------------------------------ wall clock sweeps
    if gb_rt:
        w("## Tick time versus K and P, wall clock (bench_runtime)\n")
        w(f"{rt_cmd % 'BM_tick_KP|BM_generic_KP'}: CPU time per call in µs, median (max over {a.reps} repetitions)")
        w("[worst single call]. Bimanual `BM_tick_KP`: P = 1 object alone (static), P = 2 partner moving.\n")
        w("| K | " + " | ".join(f"{s} P={P} {SHORT[o]}" for s in SCALARS for P in (1, 2) for o in ORDERS) + " |")
        w("|---:|" + "---:|" * 8)
        for K in [1, 2, 4, 6, 8, 10, 12, 14, 16]:
            cells = []
            for s in SCALARS:
                for P in (1, 2):
                    for oi, o in enumerate(ORDERS):
                        c = gb_cell(gb_rt, f"BM_tick_KP<{s}>/order:{oi}/K:{K}/P:{P}")
                        cells.append(f"{c[0]:.2f} ({c[1]:.2f}) [{c[2]:.0f}]" if c else "–")
            w(f"| {K} | " + " | ".join(cells) + " |")
        w("")
        w("Generic `BM_generic_KP` (D = 15, frame 0 moving), and `BM_straightforward_generic` at K = 10:\n")
        w("| K | " + " | ".join(f"{s} P={P} {SHORT[o]}" for s in SCALARS for o in ORDERS for P in (1, 2, 3)) + " |")
        w("|---:|" + "---:|" * 12)
        for K in KsG:
            cells = []
            for s in SCALARS:
                for oi, o in enumerate(ORDERS):
                    for P in (1, 2, 3):
                        c = gb_cell(gb_rt, f"BM_generic_KP<{s}>/order:{oi}/K:{K}/P:{P}")
                        cells.append(f"{c[0]:.1f} ({c[1]:.1f})" if c else "–")
            w(f"| {K} | " + " | ".join(cells) + " |")
        cells = []
        for s in SCALARS:
            for oi, o in enumerate(ORDERS):
                for P in (1, 2, 3):
                    c = gb_cell(gb_rt, f"BM_straightforward_generic<{s}>/order:{oi}/P:{P}")
                    g = gb_cell(gb_rt, f"BM_generic_KP<{s}>/order:{oi}/K:10/P:{P}")
                    cells.append(f"{c[0]:.1f} ({c[0] / g[0]:.1f}×)" if c and g else "–")
        w("| straightforward K=10 (speed-up) | " + " | ".join(cells) + " |")
        w("")

    # ------------------------------------------------------------------ training
    w("## Training cost versus the data (host)\n")
    w(f"Instruction counts: `{rb}/gate_train DEMOS SECONDS K {IT}` under callgrind (preprocessing + time-based init +")
    w(f"exactly {IT} EM iterations, P = 2, 100 Hz; demonstrations of `bench/synthetic_demos.hpp`).\n")
    w("| demos × seconds, K | samples | instructions | insn per sample |")
    w("|---|---:|---:|---:|")
    for n, c in tr_demos.items():
        w(f"| {n} × 4 s, K=10 | {n * 400:,} | {c:,} | {c / (n * 400):,.0f} |")
    for s, c in tr_secs.items():
        w(f"| 2 × {s} s, K=10 | {2 * s * 100:,} | {c:,} | {c / (2 * s * 100):,.0f} |")
    for K, c in tr_K.items():
        w(f"| 2 × 4 s, K={K} | 800 | {c:,} | {c / 800:,.0f} |")
    w("")
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
    ax = axs[0]
    xs = [n * 400 for n in tr_demos]
    ax.plot(xs, list(tr_demos.values()), "o-", label="more demonstrations (4 s each)")
    xs2 = [2 * s * 100 for s in tr_secs]
    ax.plot(xs2, list(tr_secs.values()), "s--", label="longer demonstrations (2 demos)")
    ax.set_xlabel("samples")
    ax.set_ylabel(f"instructions (preprocess + {IT} EM iterations)")
    ax.set_title("training vs data (K = 10, callgrind)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax = axs[1]
    ax.plot(list(tr_K.keys()), list(tr_K.values()), "o-", color="tab:red")
    ax.set_xlabel("K")
    ax.set_ylabel("instructions")
    ax.set_title("training vs K (2 × 4 s, callgrind)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "perf_train.png"), dpi=110)
    plt.close(fig)
    w("![training cost vs data and K](figures/perf_train.png)\n")
    per = [c / (n * 400) for n, c in tr_demos.items()]
    w(f"Instructions per sample stay within {min(per):,.0f}–{max(per):,.0f} from 400 to 1,600 samples: training is linear in the")
    w("number of samples, whether they come from more or from longer demonstrations (E- and M-steps are O(N·K·P·D²) per")
    w("iteration), and roughly linear in K. The number of EM iterations to convergence is data-dependent on top of that.\n")
    if gb_tr:
        w(f"Wall clock, {tr_cmd % 'BM_TrainEM10|BM_Preprocess'} (time-based init + exactly 10 EM iterations; ms, median (max)):\n")
        w("| demos | seconds | K | samples | EM10 ms | preprocess ms |")
        w("|---:|---:|---:|---:|---:|---:|")
        for d, s, K in [(1, 4, 10), (2, 4, 10), (4, 4, 10), (8, 4, 10), (4, 2, 10), (4, 8, 10), (4, 16, 10), (4, 4, 2), (4, 4, 5), (4, 4, 15), (4, 4, 20)]:
            c = gb_cell(gb_tr, f"BM_TrainEM10/demos:{d}/seconds:{s}/K:{K}", "ms")
            pp = gb_cell(gb_tr, f"BM_Preprocess/demos:{d}/seconds:{s}", "ms")
            w(f"| {d} | {s} | {K} | {d * s * 100:,} | {f'{c[0]:.1f} ({c[1]:.1f})' if c else '–'} | {f'{pp[0]:.2f} ({pp[1]:.2f})' if pp and K == 10 else ''} |")
        w("")

    if gb_py:
        L.extend(python_section(gb_py, py_cmd, a.reps))

    # ------------------------------------------------------------------ gate
    w("## The gate (README command (2))\n")
    w("`scripts/bench_gate.py` (run by `scripts/test.sh`) measures with callgrind the cases of `bench/budgets/host.json`:")
    w("the tick (float/double × both orders, trained K = 10, P = 2, 300 ticks), the generic path at P = 3, and a short")
    w("training run; it fails when a count exceeds its budget by more than the tolerance (5%), with a line naming the")
    w("benchmark, the budget and the measured count, e.g.")
    w("`bench_gate: FAIL tick.double.product-then-gmr: measured 130000 insn/tick > budget 116387 insn/tick + 5% = 122206 (+11.7%)`.")
    w("After an intended change, update the budgets and commit the file:\n")
    w("    /usr/bin/python3 scripts/bench_gate.py --update --note \"what changed\"")
    w("")
    w("`scripts/target_gates.py` gates the target counts of `tests/target/budgets.json` (QEMU -icount).")
    with open(a.o, "w") as f:
        f.write("\n".join(L) + "\n")
    print(f"wrote {a.o}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
