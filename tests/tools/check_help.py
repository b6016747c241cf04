"""Every subcommand's `--help`: exits 0, names every option its parser reads
(found in tools/cmd_*.cpp), and gives a default (or says "required") for every
option that takes a value. Subcommands this build lacks (demos and sim without
Simbody) are skipped.

usage: check_help.py BIPOSE TOOLS_DIR
"""
import glob
import os
import re
import subprocess
import sys

OPTION = re.compile(r'ap\.(options|option|option_or|flag)\("(-[-a-z0-9]+)"')
NAME = re.compile(r'BIPOSE_SUBCOMMAND\(\s*\w+\s*,\s*"([a-z]+)"')


def entries(text):
    """Option entries of a help text: a line '  -x ...' plus its deeper-indented continuation lines."""
    out, cur = [], None
    for line in text.splitlines():
        if re.match(r"^  -", line):
            cur = [line]
            out.append(cur)
        elif cur is not None and re.match(r"^ {4,}\S", line):
            cur.append(line)
        else:
            cur = None
    return [" ".join(e) for e in out]


def built_subcommands(bipose):
    """The subcommands this binary has (`bipose --help`): a build without Simbody has no demos or sim."""
    text = subprocess.run([bipose, "--help"], capture_output=True, text=True).stdout
    return set(re.findall(r"^  ([a-z]+)  ", text, re.M))


def main():
    bipose, tools = sys.argv[1], sys.argv[2]
    failures, checked = [], 0
    built = built_subcommands(bipose)
    if not built:
        failures.append("bipose --help lists no subcommands")
    for path in sorted(glob.glob(os.path.join(tools, "cmd_*.cpp"))):
        src = open(path).read()
        m = NAME.search(src)
        if not m:
            continue
        cmd = m.group(1)
        if cmd not in built:
            print(f"skipped: bipose {cmd} is not in this build ({os.path.basename(path)})")
            continue
        for flag in ("--help", "-h"):
            r = subprocess.run([bipose, cmd, flag], capture_output=True, text=True)
            if r.returncode != 0 or not r.stdout.startswith("usage: bipose " + cmd):
                failures.append(f"bipose {cmd} {flag}: exit {r.returncode}, stdout starts {r.stdout[:40]!r}")
        text = subprocess.run([bipose, cmd, "--help"], capture_output=True, text=True).stdout
        ents = entries(text)
        for kind, opt in sorted(set(OPTION.findall(src)), key=lambda x: x[1]):
            if opt in ("--help", "-h"):
                continue
            checked += 1
            mine = [e for e in ents if re.search(r"(^|[\s|])" + re.escape(opt) + r"(?![-a-z0-9])", e)]
            if not mine:
                failures.append(f"bipose {cmd} --help does not list {opt} ({os.path.basename(path)})")
            elif kind != "flag" and not any("default" in e or "required" in e for e in mine):
                failures.append(f"bipose {cmd} --help: {opt} takes a value but gives no default")
    for f in failures:
        print("FAILED:", f)
    print(f"{checked} options checked, {len(failures)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
