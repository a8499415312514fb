#!/usr/bin/env bash
# Checks that the folders are the layers (scripts/check_structure.py, ARCHITECTURE.md), builds
# (incrementally) and runs the default test suite: everything but the tests labelled "slow" (run
# those with: ctest --test-dir build -L slow), then the bounded libFuzzer runs of every file
# reader (scripts/fuzz.sh --ci: a clang build in build-fuzz/, 20 000 inputs each from
# the committed corpus).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-2}
python3 scripts/check_structure.py
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$BUILD_DIR" -j "$JOBS"
ctest --test-dir "$BUILD_DIR" -LE slow -j "$JOBS" --output-on-failure --timeout 600
JOBS=$JOBS scripts/fuzz.sh --ci
