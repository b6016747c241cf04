#!/usr/bin/env bash
# Regenerates the firmware replay image's data on purpose (committed, so the
# cross builds need no host tools and the instruction-count gate sees the same
# model every time): demonstrations -> a K = 10, P = 2 model -> `bipose export
# --cpp` -> testkit/data/model_k10p2_trained.cpp, and the first 300 rows of
# demonstration 1 as the input trace -> testkit/data/trace.cpp.
#   scripts/gen-target-data.sh [BUILD_DIR]     (default build/release)
set -euo pipefail
cd "$(dirname "$0")/.."
bipose=${1:-build/release}/tools/bipose
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bipose" demos -o "$tmp/demos" --seed 1 --quiet
"$bipose" train "$tmp/demos" --states 10 --frames 2 --quiet -o "$tmp/model.bpm"
"$bipose" export "$tmp/model.bpm" --cpp testkit/data/model_k10p2_trained.cpp --name bipose_replay_model
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" tools/scripts/trace_to_cpp.py "$tmp/demos/demo_01.csv" --rows 300 -o testkit/data/trace.cpp
echo "gen-target-data: wrote testkit/data/{model_k10p2_trained.cpp,trace.cpp}"
