#!/usr/bin/env bash
# libFuzzer runs of facecap's file readers (tests/fuzz/): configures build-fuzz with clang++ and
# the sanitizers (AddressSanitizer, UndefinedBehaviorSanitizer, libFuzzer coverage), builds only
# the fuzz targets, then runs them.
#
#   scripts/fuzz.sh --ci                     the bounded ctest runs (ctest -L fuzz: each target
#                                            FACECAP_FUZZ_RUNS=20000 iterations on its committed
#                                            corpus, seed 1); exits non-zero on any finding
#   scripts/fuzz.sh --runs N [TARGET...]     each TARGET (default: all; "ply" or "fuzz_ply") for N
#                                            iterations, one after another; prints per target the
#                                            executions, exec/s, crashes, timeouts, OOMs, leaks and
#                                            peak RSS, and exits non-zero on any finding
#   scripts/fuzz.sh --build-only             configure and build, run nothing
#   --skip-findings leave the corpus's finding_* files (reproducers of findings not fixed yet,
#                   which fail --ci and would stop a run at once) out of the seeds (also:
#                   FACECAP_FUZZ_SKIP_FINDINGS=1 in the environment of ctest -L fuzz)
#   --stop-on-finding  with --runs: one process per target that stops at its first finding
#                   (default: libFuzzer's fork mode, which records every crash, timeout and OOM
#                   as an artifact and goes on until N executions)
#   --max-time S    with --runs: stop each target after S seconds as well (libFuzzer -max_total_time)
#   --jobs J        build jobs (default $JOBS or 2)
#   --pipeline      also fuzz ParseRunConfig in fuzz_session_yaml (builds every library)
#   -h, --help      this text
#
# Every run uses -rss_limit_mb=1024 -malloc_limit_mb=1024 (no input may make a reader use more than
# memory proportional to the file), -timeout=10 (a hang is a finding) and the target's -max_len
# (64 KiB, 128 KiB for the JSON/YAML readers whose corpora hold deeply nested inputs). The
# committed corpus tests/fuzz/corpus/<name>/ is only read: libFuzzer's new inputs go to
# build-fuzz/fuzz/work/<name>/, reproducers of findings (crash-*, timeout-*, oom-*, leak-*) to
# build-fuzz/artifacts/<name>/, logs to build-fuzz/fuzz/logs/<name>.log. Reproduce one with
# build-fuzz/fuzz/fuzz_<name> FILE. Environment: BUILD_DIR (default build-fuzz), JOBS.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD_DIR=${BUILD_DIR:-$ROOT/build-fuzz}
JOBS=${JOBS:-2}
ALL=(ply obj pc2 c3d landmarks_json feature_points_json session_yaml rig_yaml)

mode="" runs="" max_time="" pipeline=OFF skip_findings=0 stop_on_finding=0 targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --ci) mode=ci ;;
    --build-only) mode=build ;;
    --runs) mode=runs; runs=${2:?--runs needs a number}; shift ;;
    --max-time) max_time=${2:?--max-time needs seconds}; shift ;;
    --jobs) JOBS=${2:?--jobs needs a number}; shift ;;
    --pipeline) pipeline=ON ;;
    --skip-findings) skip_findings=1 ;;
    --stop-on-finding) stop_on_finding=1 ;;
    -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) targets+=("${1#fuzz_}") ;;
  esac
  shift
done
if [ -z "$mode" ]; then echo "fuzz.sh: give --ci, --runs N or --build-only (try --help)" >&2; exit 2; fi
[ ${#targets[@]} -gt 0 ] || targets=("${ALL[@]}")
for t in "${targets[@]}"; do
  case " ${ALL[*]} " in *" $t "*) ;; *) echo "fuzz.sh: unknown target '$t' (${ALL[*]})" >&2; exit 2 ;; esac
done

# Release-like optimisation with debug info and assertions (Eigen's included): -O1 -g.
SAN="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCMAKE_CXX_FLAGS="$SAN" \
  -DFACECAP_BUILD_BENCHMARKS=OFF -DFACECAP_BUILD_TESTS=ON -DFACECAP_FUZZ=ON \
  -DFACECAP_FUZZ_PIPELINE="$pipeline" >/dev/null
build_targets=()
if [ "$mode" = ci ]; then build_targets=("${ALL[@]/#/fuzz_}"); else build_targets=("${targets[@]/#/fuzz_}"); fi
cmake --build "$BUILD_DIR" -j "$JOBS" --target "${build_targets[@]}"

case "$mode" in
  build) exit 0 ;;
  ci)
    if [ "$skip_findings" -eq 1 ]; then export FACECAP_FUZZ_SKIP_FINDINGS=1; fi
    exec ctest --test-dir "$BUILD_DIR" -L fuzz --output-on-failure ;;
esac

max_len_of() {
  case "$1" in landmarks_json|session_yaml|rig_yaml) echo 131072 ;; *) echo 65536 ;; esac
}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p "$BUILD_DIR/fuzz/logs"
summary=()
findings=0
for t in "${targets[@]}"; do
  work=$BUILD_DIR/fuzz/work/$t artifacts=$BUILD_DIR/artifacts/$t log=$BUILD_DIR/fuzz/logs/$t.log
  rm -rf "$work"
  mkdir -p "$work" "$artifacts"
  extra=()
  [ -z "$max_time" ] || extra+=(-max_total_time="$max_time")
  seeds=$ROOT/tests/fuzz/corpus/$t
  if [ "$skip_findings" -eq 1 ]; then
    seeds=$BUILD_DIR/fuzz/seeds/$t
    rm -rf "$seeds"
    mkdir -p "$seeds"
    find "$ROOT/tests/fuzz/corpus/$t" -maxdepth 1 -type f ! -name 'finding_*' -exec cp {} "$seeds/" \;
  fi
  echo "fuzz: $t: $runs runs (log: $log)"
  start=$(date +%s)
  marker=$BUILD_DIR/fuzz/logs/$t.start
  touch "$marker"
  mode_flags=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  [ "$stop_on_finding" -eq 0 ] || mode_flags=()
  set +e
  # By default libFuzzer's fork mode (-fork=1 -ignore_*): a crash, timeout or OOM ends only the
  # child job that met it (its reproducer is an artifact) and fuzzing goes on, so one finding does
  # not hide the others. /usr/bin/time reports the peak RSS over the fuzzer and its jobs.
  /usr/bin/time -f "peak_rss_kb %M" -o "$log.time" \
    "$BUILD_DIR/fuzz/fuzz_$t" "${mode_flags[@]}" -runs="$runs" -seed=1 \
    -max_len="$(max_len_of "$t")" -rss_limit_mb=1024 -malloc_limit_mb=1024 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "${extra[@]}" "$work" "$seeds" \
    >"$log" 2>&1
  rc=$?
  set -e
  seconds=$(( $(date +%s) - start ))
  # Executions: the single process's final stats, or fork mode's last status line ("#N: cov:").
  if [ "$stop_on_finding" -eq 0 ]; then
    execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#' || true)
  else
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
  fi
  rate=?
  if [ -n "$execs" ] && [ "$seconds" -gt 0 ]; then rate=$((execs / seconds)); fi
  peak=$(awk '/peak_rss_kb/ {printf "%d", $2 / 1024}' "$log.time" 2>/dev/null || true)
  # Artifacts of this run only (the folder keeps those of earlier runs).
  count() { find "$artifacts" -maxdepth 1 -name "$1-*" -newer "$marker" | wc -l; }
  crashes=$(count crash) timeouts=$(count timeout) ooms=$(count oom) leaks=$(count leak)
  if [ "$rc" -ne 0 ] || [ $((crashes + timeouts + ooms + leaks)) -gt 0 ]; then findings=1; fi
  line="$t: executions ${execs:-?} in ${seconds}s ($rate exec/s), crashes $crashes, timeouts $timeouts, OOMs $ooms, leaks $leaks, peak RSS ${peak:-?} MB, exit $rc"
  echo "fuzz: $line"
  summary+=("$line")
done
echo "fuzz: summary"
printf '  %s\n' "${summary[@]}"
if [ "$findings" -ne 0 ]; then
  echo "fuzz: FINDINGS: reproducers in $BUILD_DIR/artifacts/ (run build-fuzz/fuzz/fuzz_NAME FILE)" >&2
  exit 1
fi
