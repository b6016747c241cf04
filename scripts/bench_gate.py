#!/usr/bin/env python3
"""Host half of the benchmark gate: deterministic instruction counts.

Runs the gate drivers (bench/gate_tick.cpp, bench/gate_train.cpp) under
`valgrind --tool=callgrind --collect-atstart=no`; the drivers switch collection
on only around the measured code (CALLGRIND_TOGGLE_COLLECT), so the count is
the code under test, not process start-up. Counts are compared against
bench/budgets/host.json with a tolerance (default +5%). The same ticks written
the straightforward way are counted too: the ratio is the deterministic
speed-up, and product-then-gmr's must stay >= 20x. A count above
budget * (1 + tolerance) fails with the benchmark, the budget and the measured
count. A count well below the budget passes with a hint to --update. The
file's "ceilings" are absolute goals with no tolerance (product-then-gmr's
double tick <= 35k); --update keeps them and refuses a count above one.

  /usr/bin/python3 scripts/bench_gate.py                        # check build/bench (exit 1 on a regression)
  /usr/bin/python3 scripts/bench_gate.py --update --note "why"  # re-measure on purpose, rewrite
                                                                # bench/budgets/host.json (commit it)
  /usr/bin/python3 scripts/bench_gate.py --only tick --json     # subset; machine-readable result

--update configures (if needed) and builds the two drivers in BUILD_DIR first
(release flags, -j2; --no-build to skip); the check builds nothing (CI has built
them: scripts/test.sh runs `scripts/bench_gate.py --build-dir build/release`).

Instruction counts depend on the compiler, its flags and Eigen's version: the
budget file records the compiler that produced it, and the check warns when
the current build used another one.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TICKS = 300  # one pass over the 300-row target trace (testkit/data/trace.cpp)

# name -> (driver, args, divisor, unit)
CASES = {}
for _s in ("float", "double"):
    for _o in ("product-then-gmr", "gmr-then-product"):
        CASES[f"tick.{_s}.{_o}"] = ("gate_tick", [_s, _o, str(TICKS)], TICKS, "insn/tick")
# The same ticks with every component formed (the time weights' floor at 0):
# the bound of a tick at any t, which the trace's own ticks stay under.
for _s in ("float", "double"):
    CASES[f"tick.{_s}.product-then-gmr.every-component"] = (
        "gate_tick", [_s, "product-then-gmr", str(TICKS), "every-component"], TICKS, "insn/tick")
# The generic path (bipose::evaluate) at P = 3, K = 10, D = 15 (random factory model, frame 0 moving).
for _o in ("product-then-gmr", "gmr-then-product"):
    CASES[f"generic.double.{_o}.K10P3"] = ("gate_tick", ["double", _o, "100", "10", "3", "generic"], 100, "insn/call")
# 2 demonstrations x 4 s at 100 Hz (800 samples), K = 10, P = 2, exactly 10 EM iterations.
CASES["train.2x4s.K10.it10"] = ("gate_train", ["2", "4", "10", "10"], 1, "insn")

# Baselines, not budgets: the same ticks written the straightforward way
# (testkit/include/bipose/testkit/straightforward.hpp; no cache, so 100 ticks are representative).
# Their counts divided by the runtime's are the deterministic speed-up ratios;
# product-then-gmr, the default order, must keep at least MIN_RATIO (the
# runtime's goal of 20x, counted in instructions instead of noisy wall time).
BASELINE_TICKS = 100
BASELINES = {}
for _s in ("float", "double"):
    for _o in ("product-then-gmr", "gmr-then-product"):
        BASELINES[f"tick.{_s}.{_o}"] = ("gate_tick", [_s, _o, str(BASELINE_TICKS), "straightforward"], BASELINE_TICKS)
MIN_RATIO = {"product-then-gmr": 20.0}


def _callgrind(exe, args, read, extra=()):
    """Runs exe under callgrind (collection toggled by the driver around the
    measured code) and returns read(path of the output file)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no", *extra, f"--callgrind-out-file={out}", exe] + args
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            msg = (p.stdout.strip().splitlines() or ["(no output)"])[-1]
            # Killed by a signal: valgrind's own account says why (SIGILL: an
            # instruction valgrind cannot decode, with its address).
            why = [ln for ln in p.stderr.splitlines() if "did not recognise" in ln or "Illegal opcode" in ln
                   or "signal" in ln]
            if p.returncode < 0 and why:
                msg += " | valgrind: " + " ".join(w.strip("= ") for w in why[:3])
            raise RuntimeError(f"{os.path.basename(exe)} {' '.join(args)} exited {p.returncode}: {msg}")
        return read(out)


def _totals(line, exe, args):
    if line is None:
        raise RuntimeError(f"no 'totals:' line from callgrind for {exe} {' '.join(args)}")
    return int(line.split()[1])


def callgrind_count(exe, args):
    """Instructions collected by callgrind in one run of exe (Ir 'totals')."""
    def read(path):
        with open(path) as f:
            return _totals(next((line for line in f if line.startswith("totals:")), None), exe, args)
    return _callgrind(exe, args, read)


# Multiply instructions and their lanes (x86-64: SSE/AVX multiplies and FMAs;
# an FMA is one multiply-add). Packed ones count a lane each.
_MULTIPLY = re.compile(r"v?(mul|fn?m(add|sub)\d*)(s|p)(s|d)$")


def _lanes(mnemonic, operands):
    if not _MULTIPLY.match(mnemonic):
        return 0
    if mnemonic[-2] == "s":  # scalar: mulsd, vfmadd231sd, ...
        return 1
    width = 32 if "%ymm" in operands else 16
    return width // (8 if mnemonic.endswith("d") else 4)


def callgrind_profile(exe, args):
    """One callgrind run of exe (collection toggled around the measured code, as
    callgrind_count) with per-instruction counts: {"insn": Ir totals, "mults": the
    floating-point multiplications the code executed (every multiply or FMA
    instruction of exe itself, objdump's disassembly, times its lanes; libm's
    exp and atan2 are not counted), "mults_by_function": {name: mults}}."""
    own = os.path.realpath(exe)

    def read(path):
        ob, fn, skip, total = None, None, False, None
        self_cost = {}  # (address, function) -> Ir of exe's own instructions
        with open(path) as f:
            for line in f:
                c = line[:1]
                if line.startswith("ob="):
                    ob = os.path.realpath(line[3:].strip())
                elif line.startswith("fn="):
                    fn = line[3:].strip()
                elif line.startswith("calls="):
                    skip = True  # the next cost line is the call's inclusive cost
                elif line.startswith("totals:"):
                    total = line
                elif c.isdigit():
                    if skip:
                        skip = False
                    elif ob == own:
                        fields = line.split()
                        key = (int(fields[0], 16), fn)
                        self_cost[key] = self_cost.get(key, 0) + int(fields[-1])
        return _totals(total, exe, args), self_cost

    total, self_cost = _callgrind(exe, args, read,
                                  ("--dump-instr=yes", "--compress-pos=no", "--compress-strings=no"))
    dis = subprocess.run(["objdump", "-d", "--no-show-raw-insn", exe], stdout=subprocess.PIPE, text=True,
                         check=True).stdout
    lanes = {}
    for line in dis.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(\S+)\s*(.*)", line)
        if m:
            k = _lanes(m.group(2), m.group(3))
            if k:
                lanes[int(m.group(1), 16)] = k
    by_fn = {}
    for (addr, name), n in self_cost.items():
        k = lanes.get(addr, 0)
        if k:
            by_fn[name] = by_fn.get(name, 0) + n * k
    return {"insn": total, "mults": sum(by_fn.values()), "mults_by_function": by_fn}


def compiler_id(build_dir):
    try:
        with open(os.path.join(build_dir, "CMakeCache.txt")) as f:
            cache = f.read()
        m = re.search(r"^CMAKE_CXX_COMPILER:\w+=(.*)$", cache, re.M)
        cxx = m.group(1) if m else "c++"
        ver = subprocess.run([cxx, "--version"], stdout=subprocess.PIPE, text=True).stdout.splitlines()[0]
        bt = re.search(r"^CMAKE_BUILD_TYPE:\w+=(.*)$", cache, re.M)
        return f"{ver} ({bt.group(1) if bt else '?'})"
    except (OSError, IndexError):
        return "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build", "bench"))
    ap.add_argument("--bin-dir", help="directory of gate_tick/gate_train (default BUILD_DIR/bench)")
    ap.add_argument("--budget", default=os.path.join(ROOT, "bench", "budgets", "host.json"))
    ap.add_argument("--tolerance", type=float, default=None, help="fraction above budget allowed (default: file's, else 0.05)")
    ap.add_argument("--update", action="store_true", help="write the measured counts as the new budgets")
    ap.add_argument("--only", default="", help="run only cases whose name contains this")
    ap.add_argument("--json", action="store_true", help="print the measured counts as JSON")
    ap.add_argument("--note", help="with --update: where the counts come from (kept in the file)")
    ap.add_argument("--no-build", action="store_true", help="with --update: do not build the drivers first")
    a = ap.parse_args()
    bin_dir = a.bin_dir or os.path.join(a.build_dir, "bench")
    if a.update and not a.no_build and not a.bin_dir:
        if not os.path.exists(os.path.join(a.build_dir, "CMakeCache.txt")):
            subprocess.run(["cmake", "-S", ROOT, "-B", a.build_dir, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release"],
                           check=True, stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--build", a.build_dir, "-j2", "--target", "gate_tick", "gate_train"], check=True)

    budget = {}
    if os.path.exists(a.budget):
        with open(a.budget) as f:
            budget = json.load(f)
    tol = a.tolerance if a.tolerance is not None else float(budget.get("tolerance", 0.05))
    limits = budget.get("budgets", {})
    # Absolute goals (insn, no tolerance), kept across --update: the
    # budgets follow the code, the ceilings hold a promise.
    ceilings = budget.get("ceilings", {})
    cxx = compiler_id(a.build_dir)
    if not a.update and budget.get("compiler") and budget["compiler"] != cxx:
        print(f"bench_gate: warning: budgets were measured with '{budget['compiler']}', this build uses '{cxx}'")

    measured, failures = {}, []
    for name, (driver, args, div, unit) in CASES.items():
        if a.only and a.only not in name:
            continue
        exe = os.path.join(bin_dir, driver)
        if not os.path.exists(exe):
            failures.append(f"{name}: driver {exe} not built (cmake --build {a.build_dir} --target {driver})")
            continue
        try:
            n = round(callgrind_count(exe, args) / div)
        except RuntimeError as e:
            failures.append(f"{name}: {e}")
            continue
        measured[name] = n
        if name in ceilings and n > int(ceilings[name]):
            failures.append(f"{name}: measured {n} {unit} > ceiling {int(ceilings[name])} {unit} (the goal in {a.budget})")
        if a.update:
            print(f"  {name:40s} {n:>12d} {unit}")
            continue
        if name not in limits:
            failures.append(f"{name}: no budget in {a.budget} (measured {n} {unit}; run --update)")
            continue
        b = int(limits[name])
        lim = b * (1.0 + tol)
        rel = (n - b) / b * 100.0
        if n > lim:
            failures.append(f"{name}: measured {n} {unit} > budget {b} {unit} + {tol * 100:.0f}% = {lim:.0f} ({rel:+.1f}%)")
            state = "FAIL"
        else:
            state = "ok"
        hint = "  (well under budget: consider --update)" if n < b * (1.0 - tol) else ""
        if name in ceilings:
            hint += f"  (goal <= {int(ceilings[name])}: {'met' if n <= int(ceilings[name]) else 'FAIL'})"
        print(f"  {state:4s} {name:40s} {n:>12d} {unit:9s} budget {b:>12d} ({rel:+.1f}%){hint}")

    # Straightforward baselines of the measured tick cases, and the ratios.
    baseline, ratios = {}, {}
    for name, (driver, args, div) in BASELINES.items():
        if name not in measured:
            continue
        try:
            baseline[name] = round(callgrind_count(os.path.join(bin_dir, driver), args) / div)
        except RuntimeError as e:
            failures.append(f"straightforward {name}: {e}")
            continue
        ratios[name] = baseline[name] / measured[name]
        order = name.split(".")[2]
        floor = MIN_RATIO.get(order)
        ok = floor is None or ratios[name] >= floor
        goal = f"(goal >= {floor:.0f}x)" if floor else "(reported)"
        print(f"  {'ok' if ok else 'FAIL':4s} ratio {name:34s} straightforward {baseline[name]:>9d} / runtime "
              f"{measured[name]:>7d} = {ratios[name]:5.1f}x {goal}")
        if not ok:
            failures.append(f"ratio {name}: {ratios[name]:.1f}x < {floor:.0f}x (straightforward {baseline[name]} insn/tick)")

    if a.json:
        print(json.dumps({"counts": measured, "straightforward": baseline, "ratios": ratios}, indent=2, sort_keys=True))
    if a.update:
        if failures:
            for f in failures:
                print(f"bench_gate: FAIL {f}")
            print("bench_gate: budgets NOT updated")
            return 1
        limits.update(measured)
        out = {
            "tolerance": tol,
            "compiler": cxx,
            "ticks": TICKS,
            "how": "scripts/bench_gate.py --update (valgrind callgrind Ir, collection toggled around the measured code)",
            "note": a.note if a.note is not None else budget.get("note", ""),
            "budgets": dict(sorted(limits.items())),
            **({"ceilings": dict(sorted(ceilings.items()))} if ceilings else {}),
            "straightforward_insn_per_tick": dict(sorted(baseline.items())),
        }
        os.makedirs(os.path.dirname(a.budget), exist_ok=True)
        with open(a.budget, "w") as f:
            json.dump(out, f, indent=2)
            f.write("\n")
        print(f"bench_gate: wrote {a.budget}")
        return 0
    for f in failures:
        print(f"bench_gate: FAIL {f}")
    if failures:
        print("bench_gate: if the change is intended: /usr/bin/python3 scripts/bench_gate.py --update --note \"why\" "
              "and commit bench/budgets/host.json")
        return 1
    print(f"bench_gate: {len(measured)} host instruction counts within budget (+{tol * 100:.0f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
