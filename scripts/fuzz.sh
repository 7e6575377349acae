#!/usr/bin/env bash
# fuzz.sh - builds the libFuzzer harnesses (tests/fuzz/, clang with ASan and
# UBSan) in build-fuzz/ and runs each for a bounded time on its corpus.
#
#   scripts/fuzz.sh [SECONDS [NAME...]]
#
# SECONDS per harness (default $RESIL_FUZZ_SECONDS, else 15); NAME is one
# of spec wire opendss swmm geojson csv (default: all). The committed seeds
# in tests/fuzz/corpus/NAME/ are read, never written: inputs the fuzzer finds
# go to build-fuzz/fuzz-corpus/NAME/ (kept between runs, so later runs start
# from further), and a crash, leak, timeout (10 s) or memory blow-up
# (2 GiB) goes to build-fuzz/fuzz-findings/ and fails the script, with the
# reproducer named:  build-fuzz/tests/fuzz/fuzz_NAME FILE
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-${RESIL_FUZZ_SECONDS:-15}}
[ $# -gt 0 ] && shift
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(spec wire opendss swmm geojson csv)

CC=clang cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRESIL_FUZZ=ON >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target fuzz_all >&2

bin=build-fuzz/tests/fuzz
mkdir -p build-fuzz/fuzz-findings
failed=0
for n in "${names[@]}"; do
  [ -x "$bin/fuzz_$n" ] || { echo "fuzz: no harness fuzz_$n" >&2; exit 2; }
  work=build-fuzz/fuzz-corpus/$n
  mkdir -p "$work"
  log=build-fuzz/fuzz-$n.log
  if "$bin/fuzz_$n" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix="build-fuzz/fuzz-findings/$n-" -print_final_stats=1 \
       "$work" "tests/fuzz/corpus/$n" >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz: $n: ${runs:-?} inputs in ${secs} s, ${cov:-cov: ?}, corpus $(ls "$work" | wc -l) + $(ls "tests/fuzz/corpus/$n" | wc -l) seeds, nothing found" >&2
  else
    failed=1
    echo "fuzz: $n FAILED; the end of $log:" >&2
    tail -40 "$log" >&2
    for f in build-fuzz/fuzz-findings/"$n"-*; do
      [ -e "$f" ] && echo "fuzz: reproduce with $bin/fuzz_$n $f" >&2
    done
  fi
done
exit $failed
