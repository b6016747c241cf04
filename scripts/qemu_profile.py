#!/usr/bin/env python3
"""Guest instructions per function of a bare-metal image under QEMU.

Runs the image as toolchain/qemu-run.sh does (-icount shift=0), with QEMU's
`-d in_asm,exec,nochain` log: every translated block once with its
instructions, then every execution of a block with the symbol it starts in.
Instructions per block times executions, summed per symbol, is a flat profile
of the whole run (start-up and every measured order included; a block that
runs into the next function counts for the one it starts in).

  /usr/bin/python3 scripts/qemu_profile.py mps2-an386 build/cortex-m4f/tests/target/replay/replay_target.elf
  /usr/bin/python3 scripts/qemu_profile.py MACHINE IMAGE.elf --top 60

The log is large (about 700 MB for the replay image) and written to a
temporary file that is removed afterwards.
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

INSN = re.compile(r"^0x[0-9a-f]+:")


def profile(log):
    size, counts = {}, collections.Counter()
    pending = None
    with open(log, errors="replace") as f:
        for line in f:
            if line.startswith("IN:"):
                pending = 0
            elif pending is not None and INSN.match(line):
                pending += 1
            elif line.startswith("Trace"):
                parts = line.split()  # Trace N: HOST_TB [flags/pc/...] SYMBOL
                host = parts[2]
                if pending is not None:
                    size[host] = pending
                    pending = None
                counts[" ".join(parts[4:]) or "?"] += size.get(host, 0)
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("machine")
    ap.add_argument("image")
    ap.add_argument("--top", type=int, default=40)
    a = ap.parse_args()
    fd, log = tempfile.mkstemp(suffix=".qemu.log")
    os.close(fd)
    try:
        cmd = ["qemu-system-arm", "-M", a.machine, "-nographic", "-monitor", "none", "-serial", "none",
               "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", a.image,
               "-d", "in_asm,exec,nochain", "-D", log]
        rc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1200).returncode
        if rc != 0:
            sys.exit(f"qemu_profile: {a.image} exited with {rc}")
        counts = profile(log)
    finally:
        os.remove(log)
    total = sum(counts.values())
    names = list(counts)
    try:
        demangled = subprocess.run(["c++filt"], input="\n".join(names), capture_output=True, text=True,
                                   check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        demangled = names
    pretty = dict(zip(names, demangled)) if len(demangled) == len(names) else {n: n for n in names}
    print(f"{total:,} guest instructions")
    for name, n in counts.most_common(a.top):
        print(f"{n:>12,} {100.0 * n / total:5.1f}%  {pretty[name][:160]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
