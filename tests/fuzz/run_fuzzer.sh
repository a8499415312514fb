#!/usr/bin/env bash
# One bounded libFuzzer run for ctest (tests/fuzz/CMakeLists.txt):
#   run_fuzzer.sh FUZZER SEED_DIR WORK_DIR ARTIFACT_DIR [libFuzzer flags...]
# WORK_DIR is emptied first and takes the inputs libFuzzer adds; SEED_DIR (the committed corpus)
# is only read. Crash/timeout/OOM/leak reproducers go to ARTIFACT_DIR. Exits non-zero on a finding.
# With FACECAP_FUZZ_SKIP_FINDINGS=1 in the environment, the corpus's finding_* files (reproducers
# of findings not fixed yet) are left out of the seeds.
set -euo pipefail
fuzzer=$1 seeds=$2 work=$3 artifacts=$4
shift 4
rm -rf "$work"
mkdir -p "$work" "$artifacts"
if [ "${FACECAP_FUZZ_SKIP_FINDINGS:-0}" = 1 ]; then
  filtered=$work.seeds
  rm -rf "$filtered"
  mkdir -p "$filtered"
  find "$seeds" -maxdepth 1 -type f ! -name 'finding_*' -exec cp {} "$filtered/" \;
  seeds=$filtered
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
exec "$fuzzer" "$@" -print_final_stats=1 -artifact_prefix="$artifacts/" "$work" "$seeds"
