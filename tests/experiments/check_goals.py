#!/usr/bin/env python3
"""Asserts the goals of the paper's experiments on DIR/metrics.json written by
`bipose experiments`: every goal row that has a check is met (the rows,
thresholds and verdicts are the C++ pipeline's, tools/experiments/report.cpp,
the same docs/results.md prints), no run failed, and the frame relevance was
computed and changes over the task."""
import json
import sys


def get(M, dotted):
    v = M
    for k in dotted.split("."):
        if not isinstance(v, dict) or k not in v:
            return None
        v = v[k]
    return v


M = json.load(open(sys.argv[1]))
failures = []
passed = 0


def check(name, ok, detail):
    global passed
    if ok:
        passed += 1
    else:
        failures.append(f"{name}: {detail}")


goals = M.get("goals") or []
check("goal rows present", len(goals) > 0, "metrics.json has no goals")
for g in goals:
    if g["met"] is None:  # reported only
        continue
    check(g["metric"], g["met"] is True and g["value"] is not None,
          f"{g['value']} not {g['goal']} ({g['source']})")
check("no failed runs", not M["failed_runs"], str(M["failed_runs"]))
# The demonstrations make the frames' relevance change over the task: the
# partner frame decides the left position more between the marks than at them.
form = get(M, "frame_relevance.force_window.l_att_p.partner")
mark = get(M, "frame_relevance.start_mark.l_att_p.partner")
check("frame relevance changes over the task (left position: force window >= start mark + 0.05)",
      form is not None and mark is not None and form >= mark + 0.05, f"force window {form}, start mark {mark}")
for f in failures:
    print("FAILED:", f)
print(f"{passed} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
