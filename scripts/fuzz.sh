#!/usr/bin/env bash
# Bounded libFuzzer run of every harness in fuzz/ (docs/reliability.md).
#
#   scripts/fuzz.sh                 60 s per harness (fuzz_cli_files and fuzz_cli_args half), 2 harnesses at a time (CI, README command 2)
#   scripts/fuzz.sh --long          1 h per harness, corpus kept between runs in build/fuzz/work/
#   scripts/fuzz.sh --time 600 fuzz_model_file     one harness, 10 min
#   scripts/fuzz.sh --merge         afterwards, minimise the grown corpus into fuzz/corpus/<harness>/
#
# Options: --time S (seconds per harness), --jobs J (harnesses in parallel,
# default 2), --long, --merge, --build-only (configure and build, run nothing), then optional harness names (fuzz_model_file,
# fuzz_bimanual_csv, fuzz_generic_csv, fuzz_cli_files, fuzz_cli_args). Builds build/fuzz with clang
# (-fsanitize=fuzzer,address,undefined) first. Exits non-zero when a harness
# crashed; the reproducer is in build/fuzz/artifacts/<harness>/ and the log in
# build/fuzz/logs/<harness>.log. Reproduce one: build/fuzz/fuzz/<harness> FILE.
set -euo pipefail
cd "$(dirname "$0")/.."

time_per=60
jobs=2
long=0
merge=0
build_only=0
harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) time_per=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --long) long=1; time_per=3600; shift ;;
    --merge) merge=1; shift ;;
    --build-only) build_only=1; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    fuzz_*) harnesses+=("$1"); shift ;;
    *) echo "fuzz.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ ${#harnesses[@]} -gt 0 ] || harnesses=(fuzz_model_file fuzz_bimanual_csv fuzz_generic_csv fuzz_cli_files fuzz_cli_args)

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
B=build/fuzz
if [ ! -f "$B/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBIPOSE_BUILD_FUZZ=ON \
    -DBIPOSE_BUILD_SIM=OFF -DBIPOSE_BUILD_TESTS=OFF -DBIPOSE_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$B" --target "${harnesses[@]}" -j "${BIPOSE_JOBS:-2}"
[ "$build_only" = 0 ] || exit 0

mkdir -p "$B/logs" "$B/artifacts" "$B/work"
# Seconds for one harness: fuzz_cli_files and fuzz_cli_args have few paths to
# find and get half each (in the bounded run they take, one after the other,
# the slot the first CSV harness frees, so the run's wall time stays that of
# two rounds).
budget() {
  if { [ "$1" = fuzz_cli_files ] || [ "$1" = fuzz_cli_args ]; } && [ "$long" = 0 ]; then
    echo $(( (time_per + 1) / 2 ))
  else
    echo "$time_per"
  fi
}
run_one() {
  local h=$1 name=${1#fuzz_}
  local work="$B/work/$name" art="$B/artifacts/$name/"
  if [ "$long" = 0 ]; then rm -rf "$work"; fi
  mkdir -p "$work" "$art"
  local dict=()
  [ -f "fuzz/$name.dict" ] && dict=(-dict="fuzz/$name.dict")
  local maxlen=4096 secs
  secs=$(budget "$h")
  if [ "$name" = model_file ] || [ "$name" = cli_files ]; then maxlen=16384; fi
  # -timeout: an input slower than 10 s is a finding; -rss_limit_mb bounds memory.
  "$B/fuzz/$h" -max_total_time="$secs" -max_len="$maxlen" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$art" "${dict[@]}" "$work" "fuzz/corpus/$name" \
    >"$B/logs/$name.log" 2>&1
}

declare -A rc
pids=()
names=()
for h in "${harnesses[@]}"; do
  run_one "$h" & pids+=($!); names+=("$h")
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
done
status=0
for i in "${!pids[@]}"; do
  if wait "${pids[$i]}"; then rc[${names[$i]}]=0; else rc[${names[$i]}]=$?; status=1; fi
done

printf '\n%-20s %10s %12s %8s %10s  %s\n' harness seconds execs exec/s corpus result
for h in "${harnesses[@]}"; do
  name=${h#fuzz_}
  log="$B/logs/$name.log"
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  eps=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  corp=$(find "$B/work/$name" -type f | wc -l)
  res=ok
  [ "${rc[$h]}" = 0 ] || res="CRASH (see $log, $B/artifacts/$name/)"
  printf '%-20s %10s %12s %8s %10s  %s\n' "$h" "$(budget "$h")" "${execs:-?}" "${eps:-?}" "$corp" "$res"
done

if [ "$merge" = 1 ]; then
  for h in "${harnesses[@]}"; do
    name=${h#fuzz_}
    "$B/fuzz/$h" -merge=1 "fuzz/corpus/$name" "$B/work/$name" >"$B/logs/$name.merge.log" 2>&1
    echo "merged into fuzz/corpus/$name: $(find "fuzz/corpus/$name" -type f | wc -l) files"
  done
fi
exit $status
