#!/usr/bin/env bash
# worker_exits.sh - many worker exits, for exit-time memory errors (issue 10
# item 7: one worker in 57 once aborted with "double free or corruption"
# right after the broker's Bye). Runs ROUNDS studies (default 50) of the
# tiny spec cut to a few episodes, each with WORKERS resil-worker processes
# (default 4), a resil-broker and a resil-collector over loopback tcp, and
# counts the exits that were not 0 and every log line of a sanitizer or of
# glibc's heap checks. Point RESIL_BIN at an instrumented build's bin/ (for
# example build-asan/bin, which scripts/test.sh builds) to catch what glibc
# alone would not.
#
#   RESIL_BIN=build-asan/bin bench/worker_exits.sh [ROUNDS] [WORKERS]
set -euo pipefail
. "$(dirname "$0")/lib.sh"
rounds=${1:-50}
workers=${2:-4}
base=$(bench_cluster)
tmp=$(mktemp -d /tmp/resil-exits-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
spec=$tmp/exits.json
cat >"$spec" <<JSON
{"name": "exits", "seed": 5, "episodes": 16, "unit_episodes": 1,
 "area": {"generator": "synthetic", "preset": "tiny", "seed": 3},
 "events": ["all"], "configs": [{"name": "reference"}]}
JSON
export ASAN_OPTIONS="${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$here/tests/lsan.supp:print_suppressions=0}"
db="resil_exits_$$"
bad_exits=0 reports=0 exits=0
for r in $(seq 1 "$rounds"); do
  fresh_db "$base" "$db" >/dev/null
  ci="$base dbname=$db"
  bp=$(free_port); cp=$(free_port)
  log=$tmp/round-$r.log
  "$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$bp" --quiet --heartbeat 200 \
    --min-workers "$workers" "$spec" >>"$log" 2>&1 &
  broker=$!
  "$bin/resil-collector" --broker "tcp://127.0.0.1:$bp" --bind "tcp://127.0.0.1:$cp" \
    --db "$ci" --heartbeat 200 >>"$log" 2>&1 &
  collector=$!
  pids=()
  for w in $(seq 1 "$workers"); do
    "$bin/resil-worker" --broker "tcp://127.0.0.1:$bp" --name "w$w" --heartbeat 200 >>"$log" 2>&1 &
    pids+=($!)
  done
  for p in "$broker" "$collector" "${pids[@]}"; do
    rc=0; wait "$p" || rc=$?
    exits=$((exits + 1))
    [ "$rc" -eq 0 ] || { bad_exits=$((bad_exits + 1)); echo "worker_exits: round $r: pid $p exited $rc" >&2; }
  done
  n=$(grep -cE 'AddressSanitizer|LeakSanitizer|runtime error|double free|corruption|free\(\)' "$log" || true)
  if [ "$n" -gt 0 ]; then
    reports=$((reports + n))
    cp "$log" "/tmp/resil-exits-round-$r.log"
    echo "worker_exits: round $r: $n report lines, log kept in /tmp/resil-exits-round-$r.log" >&2
  fi
done
drop_db "$base" "$db"
echo "worker_exits: $rounds rounds, $exits exits ($((rounds * workers)) workers), $bad_exits not 0, $reports report lines"
[ "$bad_exits" -eq 0 ] && [ "$reports" -eq 0 ]
