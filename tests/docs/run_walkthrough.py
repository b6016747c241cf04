#!/usr/bin/env python3
"""Runs a walk-through's commands as a test (docs/real-data.md).

usage: run_walkthrough.py BUILD_DIR DOC.md [--update]

The rule, here only: a command block is a fenced block opened with ```sh; each of
its lines is one command whose first word is a program of PROGRAMS. The next fenced
block without a language, before the following command block, is what that block's
commands print (standard output and error together). Every command block runs, in
the doc's order, in one fresh temporary folder (later commands read what earlier
ones wrote), with the build's tool; a word that starts with one of FROM_SOURCE (the
doc's ../shared data, the project's scripts) is taken relative to the source tree,
the folder the doc's commands are written for. Each command must exit 0, and each
output block must match what its commands print now, word by word (whitespace is
not compared). --update rewrites the output blocks with what they print instead.

Exit 77 (skipped) when the data the doc reads (a ../ path) is not there.
"""
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time

SOURCE = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
FROM_SOURCE = ("../", "tools/scripts/")
FENCE = re.compile(r"^```(\S*)\s*$")


def programs(build):
    """The first words a command may have, and what runs for each."""
    tool = os.path.join(build, "tools", "bipose")
    return {"bipose": tool, "python3": sys.executable, "/usr/bin/python3": sys.executable}


def blocks(lines):
    """(language, first content line index, content lines) of each fenced block."""
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not FENCE.match(lines[j]):
            j += 1
        if j == len(lines):
            sys.exit(f"line {i + 1}: fenced block never closed")
        out.append((m.group(1), i + 1, lines[i + 1:j]))
        i = j + 1
    return out


def from_source(word):
    """A word (or an --option=value's value) the doc means relative to the source tree, made absolute."""
    key, eq, value = word.partition("=") if word.startswith("-") else ("", "", word)
    if value.startswith(FROM_SOURCE):
        value = os.path.normpath(os.path.join(SOURCE, value))
    return key + eq + value


def main():
    args = [a for a in sys.argv[1:] if a != "--update"]
    update = len(args) != len(sys.argv) - 1
    if len(args) != 2:
        sys.exit(__doc__.strip().splitlines()[2])
    build, doc = os.path.abspath(args[0]), os.path.abspath(args[1])
    progs = programs(build)
    rel = os.path.relpath(doc, SOURCE)
    with open(doc) as f:
        lines = f.read().split("\n")

    # Command blocks with the output block that follows each (or None).
    steps = []
    for lang, start, content in blocks(lines):
        if lang == "sh":
            steps.append([start, content, None])
        elif lang == "" and steps and steps[-1][2] is None:
            steps[-1][2] = (start, content)
    if not steps:
        sys.exit(f"{rel}: no command block (```sh)")

    commands, data = [], set()  # per command block [(doc line, argv)]; the ../ paths they read
    for start, content, _ in steps:
        commands.append([])
        for k, line in enumerate(content):
            words = shlex.split(line, comments=True)
            if not words:
                continue
            if words[0] not in progs:
                sys.exit(f"{rel}:{start + k + 1}: a command runs one of {sorted(progs)}, not '{words[0]}'")
            argv = [progs[words[0]]] + [from_source(w) for w in words[1:]]
            data |= {from_source(v) for v in (w.partition("=")[2] if w.startswith("-") else w for w in words[1:])
                     if v.startswith("../")}
            commands[-1].append((start + k + 1, argv))
    absent = sorted(p for p in data if not os.path.exists(p))
    if absent:
        print(f"{rel}: skipped, {absent[0]} is not there")
        return 77

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(build, "python")] + [p for p in [env.get("PYTHONPATH")] if p])
    failures, edits = [], {}
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bipose-walkthrough-") as tmp:
        for (start, _, output), block in zip(steps, commands):
            printed = []
            for line_no, argv in block:
                t = time.monotonic()
                r = subprocess.run(argv, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                print(f"{rel}:{line_no}: {time.monotonic() - t:.2f} s, exit {r.returncode}: {lines[line_no - 1].strip()}")
                if r.returncode != 0:
                    failures.append(f"{rel}:{line_no}: exit {r.returncode}: {lines[line_no - 1].strip()}\n{r.stdout}")
                printed += r.stdout.rstrip("\n").split("\n") if r.stdout else []
            if output is None:
                continue
            out_start, shown = output
            if update:
                edits[out_start] = (len(shown), printed)
                continue
            for k in range(max(len(shown), len(printed))):
                want = shown[k] if k < len(shown) else "(nothing)"
                got = printed[k] if k < len(printed) else "(nothing)"
                if want.split() != got.split():
                    failures.append(
                        f"{rel}:{out_start + k + 1}: the doc shows\n  {want}\nbut the command block at {rel}:{start} prints\n"
                        f"  {got}\n(regenerate: {' '.join(shlex.quote(a) for a in [sys.executable] + sys.argv[:1] + args)}"
                        f" --update, then read the diff of {rel})")
                    break
    print(f"{rel}: {sum(map(len, commands))} commands in {time.monotonic() - t0:.2f} s")
    if update and edits and not failures:  # a failed command's output is no output to show
        for out_start in sorted(edits, reverse=True):
            count, printed = edits[out_start]
            lines[out_start:out_start + count] = printed
        with open(doc, "w") as f:
            f.write("\n".join(lines))
        print(f"{rel}: {len(edits)} output blocks rewritten")
    for f in failures:
        print(f, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
