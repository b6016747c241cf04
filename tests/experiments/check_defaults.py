"""Every default, in closed loop: `bipose demos --seed S -o D`, `bipose train D -o M`
with no other option, then `bipose sim M` on the first demonstration's object pose,
once with no order option and once with the other order. Each hand must reproduce the
demonstrations (their mean in the object frame; the strokes differ like a person's)
within the nominal goal of docs/results.md (1 cm RMSE, 2 degrees RMS angle), for
every seed. The files the tools write start with the columns of
`bipose schema --json` (core/include/bipose/core/columns.hpp).

usage: check_defaults.py BIPOSE OUT_DIR [SEED ...]   (seeds 1 2 by default)
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "scripts"))
import experiments as E  # noqa: E402  (the pipeline's metrics and runner: one definition)

POS_RMSE_MAX_M = E.NOMINAL_POS_RMSE_MAX_M
ANG_RMS_MAX_DEG = E.NOMINAL_ANG_MAX_DEG


def check_header(path, expected):
    """1 when the file's first columns are not the schema's (core/columns.hpp)."""
    with open(path) as f:
        head = f.readline().strip().split(",")
    if head[:len(expected)] == expected:
        return 0
    print(f"{path}: columns {head[:len(expected)]} differ from the schema's {expected}: FAILED")
    return 1


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    bipose, out = sys.argv[1], os.path.abspath(sys.argv[2])
    E.load_schema(bipose)
    seeds = sys.argv[3:] or ["1", "2"]
    os.makedirs(out, exist_ok=True)
    R = E.Runner(bipose, out)
    failed = 0
    for seed in seeds:
        demos = os.path.join(out, f"demos_{seed}")
        model = os.path.join(out, f"model_{seed}.bpm")
        R.run("demos", "--seed", seed, "-o", demos, what=f"demonstrations, seed {seed}")
        R.run("train", demos, "--quiet", "-o", model, what=f"training with the defaults, seed {seed}")
        files = sorted(os.path.join(demos, f) for f in os.listdir(demos) if f.endswith(".csv"))
        failed += check_header(files[0], E.DEMO_COLUMNS)
        group = [E.load_csv(f) for f in files]
        op, oq = E.object_pose(group[0])
        pose = E.fmt_pose(op, oq)
        other = [o for o in E.ORDERS if o != E.MAIN_ORDER]
        # The sim's default order is the headline order (E.MAIN_ORDER).
        for label, extra in [("default order", [])] + [(o, ["--order", o]) for o in other]:
            log = os.path.join(out, f"sim_{seed}_{label.replace(' ', '_')}.csv")
            R.run("sim", model, "--object-pose", pose, *extra, "--quiet", "-o", log, what=f"sim, {label}")
            failed += check_header(log, E.DEMO_COLUMNS + E.ATTRACTOR_COLUMNS[1:])
            m = E.spread_metrics(E.load_csv(log), op, oq, group)
            for hand in ("left", "right"):
                pos, ang = m[f"{hand}_to_mean_rmse_m"], m[f"{hand}_to_mean_ang_deg"]
                ok = pos <= POS_RMSE_MAX_M and ang <= ANG_RMS_MAX_DEG
                failed += not ok
                print(f"seed {seed}, {label}, {hand}: {pos * 1000:.2f} mm RMSE (<= {POS_RMSE_MAX_M * 1000:g}), "
                      f"{ang:.2f} deg RMS (<= {ANG_RMS_MAX_DEG:g}) from the demonstrations' mean: {'ok' if ok else 'FAILED'}")
    print(f"{failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
