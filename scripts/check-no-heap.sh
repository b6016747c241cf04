#!/usr/bin/env bash
# Checks a linked Cortex-M image for heap and exception machinery:
#   malloc, calloc, realloc, free, _sbrk, _sbrk_r, _malloc_r, operator new/new[]
#   (_Znwj, _Znaj and their nothrow/aligned forms), __cxa_allocate_exception.
# With --no-soft-double it also fails on double-precision soft-float helpers
# (__aeabi_d*, __adddf3, ...): the float runtime must not need them on an FPU
# that only has single precision (Cortex-M4F). Exit 0 clean, 1 with the list.
#   scripts/check-no-heap.sh [--no-soft-double] IMAGE.elf
set -euo pipefail
no_double=0
if [[ "${1:-}" == "--no-soft-double" ]]; then
  no_double=1
  shift
fi
image=${1:?usage: check-no-heap.sh [--no-soft-double] IMAGE.elf}
nm=${NM:-arm-none-eabi-nm}
[[ -f "$image" ]] || { echo "check-no-heap: $image: no such file" >&2; exit 2; }
syms=$("$nm" "$image" | awk '{print $NF}')
bad=$(grep -E '^(malloc|calloc|realloc|free|_sbrk|_sbrk_r|_malloc_r|_calloc_r|_realloc_r|_free_r|_Zn[wa][jm].*|__cxa_allocate_exception|__cxa_throw)$' <<<"$syms" || true)
status=0
if [[ -n "$bad" ]]; then
  echo "check-no-heap: $image links heap/exception symbols: $(tr '\n' ' ' <<<"$bad")" >&2
  status=1
fi
dbl=$(grep -E '^(__aeabi_d[a-z0-9]*|__aeabi_[fil]2d|__aeabi_[lu]*l2d|__(add|sub|mul|div)df3|__(extendsfdf2|truncdfsf2)|__fix(uns)?dfsi|__float(un)?sidf)$' <<<"$syms" | sort -u || true)
if [[ -n "$dbl" ]]; then
  if [[ $no_double == 1 ]]; then
    echo "check-no-heap: $image links double soft-float helpers: $(tr '\n' ' ' <<<"$dbl")" >&2
    status=1
  else
    echo "check-no-heap: note: double soft-float helpers present: $(tr '\n' ' ' <<<"$dbl")"
  fi
fi
[[ $status == 0 ]] && echo "check-no-heap: $image: no heap symbols$([[ $no_double == 1 ]] && echo ', no double soft-float')"
exit $status
