#!/usr/bin/env python3
"""The Cortex-M gates of README command (2) (issue 7), against a committed budget.

For each target build (cortex-m4f on QEMU mps2-an386, cortex-m7 on mps2-an500,
cortex-m3 on mps2-an385: no FPU, the float runtime on soft-float, issue 10):
  1. runs the firmware replay image (trained K = 10, P = 2 model as a const array, a
     recorded trace through port/'s ControlLoop, float runtime) under QEMU -icount;
  2. compares its attractors with the host twin's (same sources, host float runtime):
     every value within TOLERANCE;
  3. gates, each against tests/target/budgets.json, failing with a message naming the
     budget and the measured value:
       (a) no heap symbols and (b) no double soft-float on the single-precision M4F
           (scripts/check-no-heap.sh),
       (c) code and static RAM (arm-none-eabi-size),
       (d) stack high-water mark of the replay (stack painting),
       (e) guest instructions per tick under -icount, mean and worst, per order.
Update the budget on purpose with:  scripts/target_gates.py --update
"""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUDGET = os.path.join(ROOT, "tests", "target", "budgets.json")
TOLERANCE = 1e-4        # attractor values (m, quaternion components): FMA and libm differ
SLACK = 1.05            # counts may grow 5% before the gate fails
# target: (QEMU machine, no double soft-float allowed). The Cortex-M3 has no FPU:
# its float runtime links single-precision soft-float (__aeabi_f*), as expected.
TARGETS = {"cortex-m4f": ("mps2-an386", True), "cortex-m7": ("mps2-an500", False),
           "cortex-m3": ("mps2-an385", False)}


def run(cmd, **kw):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    return r.returncode, r.stdout


def parse(out):
    att, met = {}, {}
    for line in out.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "att":
            att[(f[1], int(f[2]))] = [float(v) for v in f[3:]]
        elif f[0] == "metric":
            met[f[1]] = int(f[2])
    return att, met


def main():
    update = "--update" in sys.argv
    budget = json.load(open(BUDGET)) if os.path.exists(BUDGET) else {}
    measured = {}
    problems = []
    host = os.path.join(ROOT, "build", "release", "tests", "target", "replay", "bipose_replay_host")
    rc, host_out = run([host])
    if rc != 0:
        sys.exit(f"target gates: host twin {host} failed (exit {rc}):\n{host_out}")
    host_att, _ = parse(host_out)
    for target, (machine, single_precision) in TARGETS.items():
        image = os.path.join(ROOT, "build", target, "tests", "target", "replay", "replay_target.elf")
        if not os.path.exists(image):
            problems.append(f"{target}: {image} not built")
            continue
        rc, out = run([os.path.join(ROOT, "toolchain", "qemu-run.sh"), machine, image])
        if rc != 0:
            problems.append(f"{target}: replay image failed under QEMU (exit {rc}):\n{out}")
            continue
        att, met = parse(out)
        if set(att) != set(host_att) or not att:
            problems.append(f"{target}: replay printed {len(att)} attractor rows, the host twin {len(host_att)}")
        worst = max((abs(a - b) for k in att if k in host_att for a, b in zip(att[k], host_att[k])), default=0.0)
        if worst > TOLERANCE:
            problems.append(f"{target}: attractors differ from the host float runtime by {worst:.3g} > {TOLERANCE}")
        print(f"target gates: {target}: {len(att)} attractor rows, max |target - host| = {worst:.2e} "
              f"(tolerance {TOLERANCE})")
        # (a), (b)
        args = [os.path.join(ROOT, "scripts", "check-no-heap.sh")]
        if single_precision:
            args.append("--no-soft-double")
        rc, out = run(args + [image])
        if rc != 0:
            problems.append(f"{target}: symbol gate: {out.strip()}")
        # (c)
        rc, out = run(["arm-none-eabi-size", "-A", image])
        sec = {}
        for line in out.splitlines():
            f = line.split()
            if len(f) >= 2 and f[1].isdigit():
                sec[f[0]] = int(f[1])
        m = {"flash_bytes": sec.get(".text", 0) + sec.get(".data", 0) + sec.get(".ARM.exidx", 0),
             "static_ram_bytes": sec.get(".data", 0) + sec.get(".bss", 0)}
        # (d), (e) and sizes
        for k, v in met.items():
            if k.endswith("insn_per_tick_mean") or k.endswith("insn_per_tick_max") or k in (
                    "stack_high_water_bytes", "runtime_bytes_k16_p2", "runtime_bytes_k10_p2"):
                m[k] = v
        measured[target] = m
        for k, v in sorted(m.items()):
            b = budget.get(target, {}).get(k)
            note = ""
            if b is not None and v > b * SLACK and not update:
                problems.append(f"{target}: {k} = {v} exceeds the budget {b} (+{(SLACK - 1) * 100:.0f}%) in "
                                f"tests/target/budgets.json; if intended: scripts/target_gates.py --update")
                note = "  OVER BUDGET"
            elif b is None and not update:
                problems.append(f"{target}: no budget for {k} (measured {v}); run scripts/target_gates.py --update")
            print(f"target gates: {target}: {k:40s} {v:>10d}   budget {b}{note}")
    if update:
        with open(BUDGET, "w") as f:
            json.dump(measured, f, indent=2, sort_keys=True)
            f.write("\n")
        print(f"target gates: budget written to {BUDGET}")
    if problems:
        for p in problems:
            print("target gates: FAILED:", p)
        sys.exit(1)
    print("target gates: all passed")


if __name__ == "__main__":
    main()
