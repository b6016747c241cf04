"""Every default, in closed loop: `bipose demos --seed S -o D`, `bipose train D -o M`
with no other option, then `bipose sim M` on the first demonstration's object pose,
once with no order option and once with the other order. Each hand must reproduce the
demonstrations (their mean in the object frame; the strokes differ like a person's)
within the nominal goal of docs/results.md, as `bipose score` measures it, for
every seed. The files the tools write start with the columns of
`bipose schema --json` (core/include/bipose/core/columns.hpp).

usage: check_defaults.py BIPOSE OUT_DIR [SEED ...]   (seeds 1 2 6 15 by default)

Seeds 6 and 15 were the worst of 16 at the former bimanual `--reg 1e-4` (14.6 and 13.7 mm
on the left hand: the pair drifted together in closed loop; docs/training.md "Defaults").
"""
import json
import os
import shutil
import subprocess
import sys


def run(bipose, *args):
    r = subprocess.run([bipose] + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stdout + r.stderr)
        raise SystemExit(f"check_defaults: `bipose {' '.join(map(str, args))}` failed (exit {r.returncode})")
    return r.stdout


def check_header(path, expected):
    """1 when the file's first columns are not the schema's (core/columns.hpp)."""
    with open(path) as f:
        head = f.readline().strip().split(",")
    if head[:len(expected)] == expected:
        return 0
    print(f"{path}: columns {head[:len(expected)]} differ from the schema's {expected}: FAILED")
    return 1


def first_object_pose(path, demo_cols):
    """The o_* fields of the demonstration's first row, as sim's --object-pose text."""
    with open(path) as f:
        head = f.readline().strip().split(",")
        row = f.readline().strip().split(",")
    return ",".join(row[head.index(c)] for c in demo_cols if c.startswith("o_"))


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    bipose, out = sys.argv[1], os.path.abspath(sys.argv[2])
    schema = json.loads(run(bipose, "schema", "--json"))
    demo_cols, att_cols, orders = schema["columns"]["demo"], schema["columns"]["attractor"], schema["orders"]
    seeds = sys.argv[3:] or ["1", "2", "6", "15"]
    os.makedirs(out, exist_ok=True)
    failed = 0
    for seed in seeds:
        demos = os.path.join(out, f"demos_{seed}")
        model = os.path.join(out, f"model_{seed}.bpm")
        shutil.rmtree(demos, ignore_errors=True)  # this script's own earlier set: demos refuses to mix two
        run(bipose, "demos", "--seed", seed, "-o", demos)
        run(bipose, "train", demos, "--quiet", "-o", model)
        files = sorted(os.path.join(demos, f) for f in os.listdir(demos) if f.endswith(".csv"))
        failed += check_header(files[0], demo_cols)
        # The sim's default order is the first the schema lists (the headline order).
        for label, extra in [("default order", [])] + [(o, ["--order", o]) for o in orders[1:]]:
            log = os.path.join(out, f"sim_{seed}_{label.replace(' ', '_')}.csv")
            # In the first demonstration's area (score's default frame).
            run(bipose, "sim", model, "--object-pose", first_object_pose(files[0], demo_cols), *extra, "--quiet",
                "-o", log)
            failed += check_header(log, demo_cols + att_cols[1:])
            m = json.loads(run(bipose, "score", log, "--demos", demos))
            goal = m["nominal_goal"]
            for hand in ("left", "right"):
                pos, ang, ok = m[f"{hand}_to_mean_rmse_m"], m[f"{hand}_to_mean_ang_deg"], m[f"{hand}_nominal_goal_met"]
                failed += not ok
                print(f"seed {seed}, {label}, {hand}: {pos * 1000:.2f} mm RMSE (<= {goal['pos_rmse_max_m'] * 1000:g}), "
                      f"{ang:.2f} deg RMS (<= {goal['ang_max_deg']:g}) from the demonstrations' mean: "
                      f"{'ok' if ok else 'FAILED'}")
    print(f"{failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
