#!/usr/bin/env bash
# Regenerates the target images' data on purpose (committed, so the cross
# builds need no host tools and the instruction-count gates see the same
# models and trace every time):
#   replay   demonstrations (seed 1) -> a K = 10, P = 2 model -> `bipose export
#            --cpp` -> testkit/data/model_k10p2_trained.cpp, and the first 300
#            rows of demonstration 1 as the input trace -> testkit/data/trace.cpp
#            (tests/tools/make_target_data.cpp computes it, tools/scripts/trace_to_cpp.py
#            formats it);
#   factory  the float32 K = 10, P = 2 factory model -> tests/target/runtime/model_k10p2.cpp.
#
#   scripts/gen-target-data.sh [--check | --dry-run] [--only replay|factory] [BUILD_DIR]
#                                                    (default build/release)
#
# --dry-run and --check write nothing in the tree: they generate into a
# temporary folder and compare with the committed files; --dry-run only names
# each that differs, --check also exits 1 (CTest tools:target-data:*). The
# factory model is checked byte for byte. The replay model and trace are a
# recorded snapshot the instruction-count gates and tests are calibrated on,
# and the simulator's and trainer's output has moved since it was recorded, so
# CTest only proves that their pipeline runs (--dry-run); regenerating them is
# a deliberate change that goes with new budgets. Needs BUILD_DIR's
# tools/bipose (built with the simulation for `bipose demos`; else exit 77,
# skipped) and tests/tools/make_target_data. Every tool runs inside the
# temporary folder on repository-relative names, so no generated file records
# a path of this machine.
set -euo pipefail
check=0 dry=0 only=""
while [ $# -gt 0 ]; do
  case "$1" in
    --check) check=1 dry=1; shift ;;
    --dry-run) dry=1; shift ;;
    --only) only=${2:-}; shift 2 ;;
    -*) echo "gen-target-data: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
case "$only" in "" | replay | factory) ;; *) echo "gen-target-data: --only replay or factory, not '$only'" >&2; exit 2 ;; esac
cd "$(dirname "$0")/.."
root=$PWD
build=$(cd "${1:-build/release}" && pwd)
bipose=$build/tools/bipose
maker=$build/tests/tools/make_target_data
for exe in "$bipose" "$maker"; do
  [ -x "$exe" ] || { echo "gen-target-data: $exe is not built" >&2; exit 2; }
done
py=/usr/bin/python3; [ -x "$py" ] || py=python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
quiet() { if [ $dry = 1 ]; then "$@" >/dev/null; else "$@"; fi; }

files=()
if [ "$only" != factory ]; then
  if ! "$bipose" --help | grep -q '^  demos '; then
    echo "gen-target-data: $bipose has no 'demos' (built without the simulation)" >&2
    exit 77
  fi
  (
    cd "$tmp"
    mkdir -p testkit/data
    "$bipose" demos -o demos --seed 1 --quiet
    # --reg 1e-4: the regulariser the committed model was trained with (the
    # gates' budgets and the target measurements are of that model).
    "$bipose" train demos --states 10 --frames 2 --reg 1e-4 --quiet -o model.bpm
    quiet "$bipose" export model.bpm --cpp testkit/data/model_k10p2_trained.cpp --name bipose_replay_model
    "$maker" trace demos/demo_01.csv --rows 300 -o trace.csv
    "$py" "$root/tools/scripts/trace_to_cpp.py" trace.csv -o testkit/data/trace.cpp
  )
  files+=(testkit/data/model_k10p2_trained.cpp testkit/data/trace.cpp)
fi
if [ "$only" != replay ]; then
  (
    cd "$tmp"
    mkdir -p tests/target/runtime
    "$maker" factory-model -o factory_k10p2_f32.bpm
    quiet "$bipose" export factory_k10p2_f32.bpm --cpp tests/target/runtime/model_k10p2.cpp --name bipose_target_model
  )
  files+=(tests/target/runtime/model_k10p2.cpp)
fi

status=0
for f in "${files[@]}"; do
  if [ $dry = 1 ]; then
    if cmp -s "$tmp/$f" "$f"; then
      echo "gen-target-data: $f is what this script generates now"
    else
      echo "gen-target-data: $f differs from what this script generates now" \
           "($(diff "$tmp/$f" "$f" | grep -c '^[<>]') lines differ)" >&2
      [ $check = 0 ] || status=1
    fi
  else
    cp "$tmp/$f" "$f"
    echo "gen-target-data: wrote $f"
  fi
done
exit $status
