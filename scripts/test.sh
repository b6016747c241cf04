#!/usr/bin/env bash
# README command (2): installs what is missing, builds, and runs every test.
# Steps: host release build + CTest (unit, property, CLI, simulation and the
# paper's experiments); install + find_package consumer; Cortex-M4F, M7 and M3
# (soft-float) cross builds with their target tests under QEMU; the Cortex-M
# gates; the host instruction-count gate (callgrind); ASan+UBSan build + CTest
# of the non-simulation suites; bounded libFuzzer runs.
#
# Each step's wall time is printed when it ends, and the table of all steps
# with the total at the end (also on failure); the table is written to
# build/test-steps.md. docs/ci-time.md keeps the reference figures.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${BIPOSE_JOBS:-$(nproc)}

steps=()
secs=()
cur=""
cur_start=0
bg_failed=""
t_all=$(date +%s)
end_step() {
  [ -n "$cur" ] || return 0
  local d=$(( $(date +%s) - cur_start ))
  steps+=("$cur")
  secs+=("$d")
  printf -- '-- %s: %d s\n' "$cur" "$d"
  cur=""
}
step() {  # step NAME [DESCRIPTION]
  end_step
  cur=$1
  cur_start=$(date +%s)
  printf '\n== %s ==\n' "$1${2:+: $2}"
}
summary() {
  local rc=$?
  local failed=${cur:-$bg_failed}
  end_step
  local total=$(( $(date +%s) - t_all ))
  local table
  table=$(
    printf '| step | seconds |\n|---|---:|\n'
    for i in "${!steps[@]}"; do printf '| %s | %d |\n' "${steps[$i]}" "${secs[$i]}"; done
    printf '| **total** | **%d** (%d min %02d s) |\n' "$total" $((total / 60)) $((total % 60))
  )
  printf '\n== step times ==\n%s\n' "$table"
  mkdir -p build && printf '%s\n' "$table" >build/test-steps.md
  if [ "$rc" -ne 0 ]; then
    printf '\ntest.sh: FAILED in step "%s" (exit %d)\n' "$failed" "$rc"
  fi
}
trap summary EXIT

# A step that runs beside the next ones (it needs one core, they use the
# rest): bg_start NAME CMD... starts it with its output in build/NAME.log;
# bg_wait NAME prints that log and its duration, and fails if it failed.
declare -A bg_pid bg_t0
bg_start() {
  local name=$1
  shift
  mkdir -p build
  bg_t0[$name]=$(date +%s)
  printf '\n== %s: started beside the next steps (log build/%s.log) ==\n' "$name" "${name// /-}"
  # The subshell writes its own end time, so the table shows how long the
  # step ran, not how long the foreground made it wait.
  (
    rc=0
    "$@" || rc=$?
    date +%s >"build/${name// /-}.end"
    exit "$rc"
  ) >"build/${name// /-}.log" 2>&1 &
  bg_pid[$name]=$!
}
bg_wait() {
  local name=$1 rc=0
  wait "${bg_pid[$name]}" || rc=$?
  local t1
  t1=$(cat "build/${name// /-}.end" 2>/dev/null || date +%s)
  local d=$(( t1 - bg_t0[$name] ))
  printf '\n== %s (ran beside the steps above) ==\n' "$name"
  cat "build/${name// /-}.log"
  steps+=("$name (beside)")
  secs+=("$d")
  printf -- '-- %s: %d s\n' "$name" "$d"
  [ "$rc" -eq 0 ] || bg_failed=$name
  return "$rc"
}

step "dependencies" "Debian packages (scripts/install-deps.sh)"
bash scripts/install-deps.sh

step "host release build"
cmake --preset release >/dev/null
cmake --build build/release -j "$jobs"

# The Cortex-M cross builds and their QEMU tests need nothing of the host
# build: they run beside the host tests and the install check (whose CTest
# tail leaves a core idle), and are waited for before the gates.
cortex() {
  for target in cortex-m4f cortex-m7 cortex-m3; do
    echo "-- $target: cross build (-fno-exceptions -fno-rtti), target tests under QEMU"
    cmake --preset "$target" >/dev/null
    cmake --build "build/$target" -j "$jobs"
    ctest --test-dir "build/$target" --output-on-failure -j "$jobs"
  done
}
end_step
bg_start "cortex-m4f m7 m3 builds + QEMU tests" cortex

step "host release tests"
ctest --test-dir build/release --output-on-failure -j "$jobs"

step "install + consumer" "cmake --install, then a find_package(bipose) project"
bash scripts/test-install.sh build/release

# The opt-in x86-64-v3 build (AVX2, FMA: 32-byte lanes) is gated too, where
# the CPU can run it; only its callgrind drivers are built.
have_v3=0
if grep -qw avx2 /proc/cpuinfo && grep -qw fma /proc/cpuinfo; then have_v3=1; fi
if [ "$have_v3" -eq 1 ]; then
  step "x86-64-v3 gate drivers" "release-v3 preset (-march=x86-64-v3), gate_tick and gate_train only"
  cmake --preset release-v3 >/dev/null
  cmake --build build/release-v3 -j "$jobs" --target gate_tick gate_train
fi

# The gates are sequential QEMU and callgrind runs (deterministic counts,
# whatever else runs): they take one core beside the sanitizer build.
py=/usr/bin/python3; [ -x "$py" ] || py=python3
gates() {
  echo "-- Cortex-M gates: replay vs host, no heap, no double soft-float, sizes, stack, instructions per tick"
  "$py" scripts/target_gates.py
  echo "-- host callgrind gate: instruction counts vs bench/budgets/host.json (+5%)"
  "$py" scripts/bench_gate.py --build-dir build/release
  if [ "$have_v3" -eq 1 ]; then
    echo "-- host callgrind gate, x86-64-v3 build: vs bench/budgets/host-v3.json (+5%)"
    "$py" scripts/bench_gate.py --build-dir build/release-v3 --budget bench/budgets/host-v3.json
  else
    echo "-- x86-64-v3 gate skipped: this CPU has no AVX2 and FMA"
  fi
}
end_step
bg_wait "cortex-m4f m7 m3 builds + QEMU tests"
bg_start "gates" gates

step "ASan+UBSan build" "AddressSanitizer + UndefinedBehaviorSanitizer (-Og -g1), no simulation"
cmake --preset debug-asan -DBIPOSE_BUILD_SIM=OFF >/dev/null
cmake --build build/asan -j "$jobs"
end_step
bg_wait "gates"

# The fuzzers' clang build needs nothing of the sanitizer tests: it runs beside them.
bg_start "libFuzzer build" bash scripts/fuzz.sh --build-only

step "ASan+UBSan tests"
ctest --test-dir build/asan --output-on-failure -j "$jobs"

end_step
bg_wait "libFuzzer build"

step "libFuzzer" "clang, ASan+UBSan, 30 s per harness; scripts/fuzz.sh --long for more"
bash scripts/fuzz.sh --time 30

end_step
printf '\n== all test steps passed ==\n'
