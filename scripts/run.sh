#!/usr/bin/env bash
# README command (1): installs what is missing, builds, and runs the main job
# end to end: demonstrations -> training -> reproduction in the Simbody plant
# -> figures, metrics.json and docs/results.md (`bipose experiments`).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/experiments}
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build build/release -j "${BIPOSE_JOBS:-$(nproc)}" --target bipose
./build/release/tools/bipose experiments -o "$out" --results-md docs/results.md
