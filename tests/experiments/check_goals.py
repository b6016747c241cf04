#!/usr/bin/env python3
"""Asserts the goals of the paper's experiments on DIR/metrics.json written by
`bipose experiments`: every row of GOALS in tools/scripts/experiments.py that has
a check (the same rows, thresholds and sources docs/results.md prints), and
that no run failed and the frame relevance was computed."""
import importlib.util
import json
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location(
    "experiments", os.path.join(here, "..", "..", "tools", "scripts", "experiments.py"))
experiments = importlib.util.module_from_spec(spec)
spec.loader.exec_module(experiments)

M = json.load(open(sys.argv[1]))
failures = []
passed = 0


def check(name, ok, detail):
    global passed
    if ok:
        passed += 1
    else:
        failures.append(f"{name}: {detail}")


for name, goal, test, source in experiments.GOALS:
    if test is None:
        continue
    v = experiments.get(M, name)
    check(name, v is not None and test(v), f"{v} not {goal} ({source})")
check("no failed runs", not M["failed_runs"], str(M["failed_runs"]))
fr = M.get("frame_relevance") or {}
# The demonstrations make the frames' relevance change over the task: the
# partner frame decides the left position more between the marks than at them.
form = experiments.get(M, "frame_relevance.force_window.l_att_p.partner")
mark = experiments.get(M, "frame_relevance.start_mark.l_att_p.partner")
check("frame relevance changes over the task (left position: force window >= start mark + 0.05)",
      form is not None and mark is not None and form >= mark + 0.05, f"force window {form}, start mark {mark}")
for f in failures:
    print("FAILED:", f)
print(f"{passed} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
