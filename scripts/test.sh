#!/usr/bin/env bash
# test.sh - the whole test suite on a fresh Debian 12 machine: installs what is
# needed, starts a throw-away PostgreSQL/PostGIS cluster under var/testdb and
# runs, in three build trees:
#
#   build/       RelWithDebInfo, warnings are errors: every test (ctest)
#   build-asan/  AddressSanitizer + UndefinedBehaviorSanitizer: the unit tests
#                and the tiny study end to end (ctest label "sanitize")
#   build-tsan/  ThreadSanitizer: the tests that run our threads (label
#                "threaded": resil run's in-process actors, the collector
#                actor, the worker's compute thread beside its socket)
#
# A sanitizer report fails the suite: each stops the program that hits it
# (halt_on_error) and is kept under build-*/sanitizer/, printed at the end of
# its phase. Then build-fuzz/ (clang, libFuzzer with ASan + UBSan) runs
# every harness of tests/fuzz for a bounded time (scripts/fuzz.sh).
# Extra arguments go to the first ctest run (e.g. -R test_utc);
# RESIL_TEST_SANITIZERS=0 skips the sanitizer trees and the fuzzing,
# RESIL_TEST_FUZZ=0 only the fuzzing. Prints each phase's
# wall time on stderr. Exits non-zero when any test fails.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
jobs=$(nproc)

phases=()
t_phase=$SECONDS
t_start=$SECONDS
phase_done() {
  phases+=("$1 $((SECONDS - t_phase))s")
  echo "test: $1 done in $((SECONDS - t_phase)) s" >&2
  t_phase=$SECONDS
}
report_times() {
  echo "test: phase times: ${phases[*]}; total $((SECONDS - t_start)) s" >&2
}

bash scripts/deps.sh
phase_done deps

bash scripts/build.sh -DRESIL_WERROR=ON
phase_done build

dbdir=var/testdb
rm -rf "$dbdir"
trap 'bash scripts/localdb.sh stop "$dbdir"; report_times' EXIT
RESIL_TEST_DB=$(bash scripts/localdb.sh start "$dbdir")
export RESIL_TEST_DB
# The chaos test (test_e2e_chaos) crashes and restarts this cluster.
export RESIL_TEST_DB_DIR=$root/$dbdir
echo "test: database $RESIL_TEST_DB" >&2
phase_done database

ctest --test-dir build --output-on-failure -j"$jobs" "$@"
phase_done tests

[ "${RESIL_TEST_SANITIZERS:-1}" = 0 ] && exit 0

# Instrumented programs run several times slower (TSan 5-15x): the
# end-to-end tests give them a heartbeat of 1 s instead of 200 ms, so that
# liveness 3 does not mistake a busy peer for a dead one.
export RESIL_TEST_HEARTBEAT_MS=1000

# Configures tree $1 with the cmake options that follow and builds target
# tests_$label: the four programs and the test programs of that ctest label.
san_build() {
  local tree=$1; shift
  # Warnings are checked in build/; sanitizer instrumentation makes GCC warn
  # about code it has rewritten, so here they are not errors.
  cmake -S . -B "$tree" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRESIL_WERROR=OFF "$@" >/dev/null
  cmake --build "$tree" -j"$jobs" --target "tests_$label" >&2
  rm -rf "$tree/sanitizer"
  mkdir -p "$tree/sanitizer"
}

# Fails (after printing them) when a sanitizer left reports in tree $1:
# a report in a child program whose exit status a test does not check
# counts too.
san_check() {
  local tree=$1 f found=0
  for f in "$tree"/sanitizer/*; do
    [ -e "$f" ] || continue
    found=1
    echo "---- $f ----" >&2
    cat "$f" >&2
  done
  [ $found = 0 ] || { echo "test: sanitizer reports in $tree/sanitizer (above)" >&2; exit 1; }
}

# ---- ASan + UBSan ------------------------------------------------------------
label=sanitize
san_build build-asan -DRESIL_ASAN=ON
phase_done asan-build
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$root/build-asan/sanitizer/ubsan"
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp:print_suppressions=0"
asan="halt_on_error=1:detect_leaks=1:log_path=$root/build-asan/sanitizer/asan"
# Unit tests with the fast unwinder, in parallel; then, one at a time, the
# database test of the label and test_weather, whose leak suppression needs
# whole stacks through eccodes (tests/lsan.supp), with the exact unwinder.
status=0
ASAN_OPTIONS="$asan" ctest --test-dir build-asan --output-on-failure -j"$jobs" \
  -L sanitize -LE db -E '^test_weather$' || status=1
ASAN_OPTIONS="$asan:fast_unwind_on_malloc=0" ctest --test-dir build-asan --output-on-failure \
  -j"$jobs" -L sanitize -R '^(test_weather|test_e2e_.*)$' || status=1
san_check build-asan
[ $status = 0 ] || exit 1
phase_done asan-tests

# ---- TSan -------------------------------------------------------------------
label=threaded
san_build build-tsan -DRESIL_TSAN=ON
phase_done tsan-build
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/tsan.supp:log_path=$root/build-tsan/sanitizer/tsan"
status=0
ctest --test-dir build-tsan --output-on-failure -L threaded || status=1
san_check build-tsan
[ $status = 0 ] || exit 1
phase_done tsan-tests

# ---- libFuzzer --------------------------------------------------------------
# Every reader of outside input for a bounded time on its committed corpus
# (scripts/fuzz.sh; $RESIL_FUZZ_SECONDS each, default 15). RESIL_TEST_FUZZ=0
# skips it. The sanitizer settings above are the ctest trees'; the harnesses
# report through libFuzzer itself.
if [ "${RESIL_TEST_FUZZ:-1}" != 0 ]; then
  env -u UBSAN_OPTIONS -u LSAN_OPTIONS -u TSAN_OPTIONS -u ASAN_OPTIONS bash scripts/fuzz.sh
  phase_done fuzz
fi
