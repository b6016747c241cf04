#!/usr/bin/env python3
"""The generated documents, the code each one describes, and a check that none is
older than that code.

Each generated page stamps the git revision it was made from. The page is stale
when a commit after that revision changed the code it describes; `--check` lists
every stale page with the command that regenerates it and exits 1. Outside a git
checkout, or when the stamped revision is not in the history (a shallow clone),
it skips (exit 77, CTest's skip code). Uncommitted changes are not looked at: the
check is about what is committed.

usage: generated_docs.py --check
"""
import os
import re
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))

# page -> (stamp pattern, code it describes as git pathspecs, command that regenerates it)
DOCS = {
    "docs/results.md": (
        r"git revision `([0-9a-f]{7,40})`",
        ["core", "runtime", "train", "sim", "port", "tools"],
        "bash scripts/run.sh"),
    "docs/performance.md": (
        r"Measured on: git ([0-9a-f]{7,40})",
        ["core", "runtime", "train", "sim", "bench", "testkit", "python/src", "scripts/perf_report.py", "scripts/bench_gate.py",
         ":(exclude)bench/budgets"],
        "/usr/bin/python3 scripts/perf_report.py"),
    "docs/target-measurements.md": (
        r"measured at git `([0-9a-f]{7,40})`",
        ["core", "runtime", "port/include", "tests/target", "testkit", ":(exclude)tests/target/budgets.json"],
        "/usr/bin/python3 scripts/target_gates.py --update"),
}

SKIP = 77


def git(*args):
    return subprocess.run(["git", "-C", ROOT, *args], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def check():
    if git("rev-parse", "HEAD").returncode != 0:
        print("generated_docs: not a git checkout, skipped")
        return SKIP
    stale, skipped = [], []
    for page, (pattern, paths, command) in DOCS.items():
        with open(os.path.join(ROOT, page)) as f:
            m = re.search(pattern, f.read())
        if m is None:
            stale.append(f"{page}: no revision stamp (pattern {pattern!r}); regenerate: {command}")
            continue
        rev = m.group(1)
        if git("cat-file", "-e", rev + "^{commit}").returncode != 0:
            skipped.append(f"{page}: revision {rev} is not in this history")
            continue
        later = git("log", "--format=%h %s", f"{rev}..HEAD", "--", *paths).stdout.strip().splitlines()
        if later:
            stale.append(f"{page}: made at {rev}; {len(later)} later commit(s) change the code it describes "
                         f"({' '.join(p for p in paths if not p.startswith(':'))}), e.g. {later[-1][:90]}; "
                         f"regenerate: {command}")
        else:
            print(f"generated_docs: {page} is current (made at {rev})")
    for s in skipped:
        print(f"generated_docs: skipped {s}")
    for s in stale:
        print(f"generated_docs: STALE {s}")
    if stale:
        return 1
    return SKIP if skipped and len(skipped) == len(DOCS) else 0


def main():
    if sys.argv[1:] != ["--check"]:
        raise SystemExit(__doc__)
    sys.exit(check())


if __name__ == "__main__":
    main()
