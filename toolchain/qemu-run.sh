#!/usr/bin/env bash
# Runs a bare-metal image under QEMU: semihosting output to stdout, main's
# return value as the exit code, -icount shift=0 for bit-reproducible runs.
# usage: qemu-run.sh MACHINE IMAGE.elf [args ignored]
set -euo pipefail
machine=$1
image=$2
exec timeout "${BIPOSE_QEMU_TIMEOUT:-300}" qemu-system-arm -M "$machine" -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -icount shift=0 -kernel "$image"
