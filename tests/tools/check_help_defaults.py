"""Every default a `--help` prints reads back as the default: for each option
whose entry says "(default V)" (or "; default V)"), the subcommand run with
`OPTION V` writes the same bytes as without it (its files and its stdout).
A default printed from the wrong field (an object pose printed x,y,z,w for
w,x,y,z) fails here. Defaults in words that mean "absent" (none, off) are not
values and are skipped; "+-V" (a spread of demos) reads back as V.

Inputs come from the tool: `bipose demos` (two demonstrations) and `bipose train`.
Without the simulation (no demos, no sim) the script skips, exit 77.
`experiments` is skipped (minutes per run); its defaults are those of demos, train and sim.

usage: check_help_defaults.py BIPOSE WORK_DIR   (files in a fresh folder below WORK_DIR, removed at the end)
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_help import built_subcommands, entries  # noqa: E402

DEFAULT = re.compile(r"[(;] ?default ([^;)]*)[;)]")
ABSENT = {"none", "off", "on", "parameters"}


def printed_defaults(text):
    """(option, value) for each entry of a help text that prints a default value."""
    out = []
    for e in entries(text):
        opt = e.split()[0]
        for m in DEFAULT.finditer(e):
            words = m.group(1).split()
            if not words:
                continue
            v = words[-1] if words[0] == "the" else words[0]  # "the nominal area X"
            v = v.rstrip(",:")
            if v.startswith("+-"):
                v = v[2:]
            if v in ABSENT or not v:
                continue
            out.append((opt, v))
            break
    return out


def run(args):
    return subprocess.run(args, capture_output=True, text=True)


def snapshot(out_path):
    """The bytes a run wrote at out_path (a file, or every file of a folder),
    its own path replaced (export records its command line)."""
    def clean(b):
        return b.replace(out_path.encode(), b"OUT")
    if os.path.isdir(out_path):
        return {n: clean(open(os.path.join(out_path, n), "rb").read()) for n in sorted(os.listdir(out_path))}
    return clean(open(out_path, "rb").read()) if os.path.exists(out_path) else None


def main():
    bipose, parent = sys.argv[1], os.path.abspath(sys.argv[2])
    os.makedirs(parent, exist_ok=True)
    work = tempfile.mkdtemp(dir=parent)  # its own: two runs at once do not share files
    built = built_subcommands(bipose)
    if "demos" not in built or "sim" not in built:
        print("skipped: bipose built without the simulation (no demos to train from)")
        shutil.rmtree(work, ignore_errors=True)
        sys.exit(77)
    demos = os.path.join(work, "demos")
    model = os.path.join(work, "m.bpm")
    for args in (["demos", "--count", "2", "--quiet", "-o", demos], ["train", demos, "--quiet", "-o", model]):
        r = run([bipose] + args)
        if r.returncode != 0:
            shutil.rmtree(work, ignore_errors=True)
            raise SystemExit(f"check_help_defaults: bipose {' '.join(args)} failed: {r.stderr}")
    demo = os.path.join(demos, sorted(os.listdir(demos))[0])

    # Per subcommand: the run (OUT is where it writes), the options it cannot
    # take alone (with the companion that lets them act), the options whose
    # default replaces an argument of the run, and options not checked (why).
    cases = {
        "train": dict(run=["train", demos, "--quiet", "-o", "OUT"],
                      companion={"--seed": ["--init", "kmeans"], "--smooth-order": ["--smooth", "5"]}),
        "sim": dict(run=["sim", model, "--quiet", "--duration", "0.05", "-o", "OUT"],
                    companion={o: ["--gains", "variable"] for o in
                               ("--k-pos", "--k-rot", "--sigma-pos", "--sigma-rot", "--zeta", "--rate-fraction",
                                "--gain-update")},
                    replaces={"--duration": 2}),
        "regress": dict(run=["regress", model, "--poses", demo, "-o", "OUT"]),
        "inspect": dict(run=["inspect", model, "--frame-relevance", "csv"]),
        "export": dict(run=["export", model, "--cpp", "OUT"]),
        "demos": dict(run=["demos", "--count", "1", "--quiet", "-o", "OUT"], replaces={"--count": 2},
                      skip={"--count": "4 demonstrations twice cost 16 s; --count N is an integer the parser "
                                       "checks (tests/train: integer options)"}),
    }
    failures, checked, n = [], 0, 0
    for cmd in sorted(built):
        text = run([bipose, cmd, "--help"]).stdout
        defaults = printed_defaults(text)
        if cmd not in cases:
            if defaults:
                print(f"skipped: bipose {cmd} ({len(defaults)} printed defaults; not run here)")
            continue
        c = cases[cmd]
        base_cache = {}

        def outcome(extra, drop=None):
            nonlocal n
            n += 1
            out = os.path.join(work, f"{cmd}_{n}")
            args = [a if a != "OUT" else out for a in c["run"]]
            if drop is not None:
                i = args.index(drop)
                del args[i:i + c["replaces"][drop]]
            r = run([bipose] + args + extra)
            return r.returncode, r.stdout.replace(out, "OUT"), r.stderr.replace(out, "OUT"), snapshot(out)

        # One run per group with all its defaults at once; a group that
        # differs is run option by option, to name the one that does.
        groups = {}
        for opt, value in defaults:
            if opt in c.get("skip", {}):
                print(f"skipped: bipose {cmd} {opt} {value}: {c['skip'][opt]}")
                continue
            comp = tuple(c.get("companion", {}).get(opt, []))
            drop = opt if opt in c.get("replaces", {}) else None
            groups.setdefault((comp, drop), []).append((opt, value))
        for (comp, drop), opts in groups.items():
            base = outcome(list(comp), drop)
            checked += len(opts)
            if base[0] != 0:
                failures.append(f"bipose {cmd} {' '.join(comp)} (the run itself) failed: {base[2].strip()}")
                continue
            together = [w for ov in opts for w in ov]
            if len(opts) > 1:
                got = outcome(list(comp) + together, drop)
                if got[0] == 0 and got[1] == base[1] and got[3] == base[3]:
                    print(f"ok: bipose {cmd} {' '.join(list(comp) + together)}")
                    continue
            for opt, value in opts:
                got = outcome(list(comp) + [opt, value], drop)
                what = f"bipose {cmd} {' '.join(list(comp) + [opt, value])}"
                if got[0] != 0:
                    failures.append(f"{what}: the printed default is refused: {got[2].strip()}")
                elif got[1] != base[1] or got[3] != base[3]:
                    failures.append(f"{what}: the printed default is not the default (the output differs)")
                else:
                    print(f"ok: {what}")
    for f in failures:
        print("FAILED:", f)
    print(f"{checked} printed defaults checked, {len(failures)} failed")
    shutil.rmtree(work, ignore_errors=True)
    sys.exit(1 if failures or checked == 0 else 0)


if __name__ == "__main__":
    main()
