#!/usr/bin/env bash
# Builds facecap with AddressSanitizer and UndefinedBehaviorSanitizer (FACECAP_SANITIZE, with
# every UBSan finding fatal) in build-sanitize/ and runs the test suite there. A finding (heap
# overflow, use after free, leak, signed overflow, misaligned access, ...) fails its test with
# the sanitizer's report in the test's output.
#
#   scripts/sanitize.sh            the default suite (as scripts/test.sh: all but "slow")
#   scripts/sanitize.sh --all      every test, the slow ones too
#   scripts/sanitize.sh -R REGEX   only the tests matching REGEX
#   BUILD_DIR=... JOBS=... scripts/sanitize.sh
#
# The build takes about twice as long as a Release build and the tests run 2-5x slower.
# LeakSanitizer reports leaks in facecap's code; the suppressions in scripts/lsan.supp name the
# third-party libraries whose one-time allocations it would otherwise report.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD_DIR=${BUILD_DIR:-$ROOT/build-sanitize}
JOBS=${JOBS:-2}
CTEST_ARGS=(-LE slow)
while [ $# -gt 0 ]; do
  case "$1" in
    --all) CTEST_ARGS=() ;;
    -R) CTEST_ARGS+=(-R "$2"); shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "sanitize.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done
cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFACECAP_SANITIZE=ON \
  -DFACECAP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$ROOT/scripts/lsan.supp:print_suppressions=0"
ctest --test-dir "$BUILD_DIR" "${CTEST_ARGS[@]}" -j "$JOBS" --output-on-failure --timeout 3000
