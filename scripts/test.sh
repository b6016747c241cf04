#!/usr/bin/env bash
# README command (2): installs what is missing, builds, and runs every test.
# Steps: host release build + CTest (unit, property, CLI, simulation and the
# paper's experiments); install + find_package consumer; Cortex-M4F, M7 and M3
# (soft-float) cross builds with their target tests under QEMU; the Cortex-M
# gates; the host instruction-count gate (callgrind); ASan+UBSan
# build + CTest of the non-simulation suites.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${BIPOSE_JOBS:-$(nproc)}
step() { printf '\n== %s ==\n' "$*"; }

step "dependencies"
bash scripts/install-deps.sh

step "host release build"
cmake --preset release >/dev/null
cmake --build build/release -j "$jobs"

step "host release tests"
ctest --test-dir build/release --output-on-failure -j "$jobs"

step "install + find_package(bipose)"
bash scripts/test-install.sh build/release

for target in cortex-m4f cortex-m7 cortex-m3; do
  step "$target cross build (-fno-exceptions -fno-rtti) and target tests under QEMU"
  cmake --preset "$target" >/dev/null
  cmake --build "build/$target" -j "$jobs"
  ctest --test-dir "build/$target" --output-on-failure -j "$jobs"
done

step "Cortex-M gates: replay vs host, no heap, no double soft-float, sizes, stack, instructions per tick"
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" scripts/target_gates.py

step "host gate: callgrind instruction counts vs bench/budgets/host.json (+5%)"
"$py" scripts/bench_gate.py --build-dir build/release

step "AddressSanitizer + UndefinedBehaviorSanitizer"
cmake --preset debug-asan -DBIPOSE_BUILD_SIM=OFF >/dev/null
cmake --build build/asan -j "$jobs"
ctest --test-dir build/asan --output-on-failure -j "$jobs"

step "libFuzzer bounded run (clang, ASan+UBSan, 30 s per harness; scripts/fuzz.sh --long for more)"
bash scripts/fuzz.sh --time 30

step "all test steps passed"
