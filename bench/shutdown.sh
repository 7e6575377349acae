#!/usr/bin/env bash
# shutdown.sh - how promptly `resil run` ends once its study is done. Runs
# `resil run` on a study (default studies/tiny.json) REPEAT times (default 5),
# each into a fresh database of the local PostgreSQL, and prints the medians
# of:
#   wall   the whole process, start to exit (setup and work included);
#   work   start to the broker's "study summarised" log line (the study's work:
#          planning, every unit stored, the summaries committed);
#   exit   that line to the process's exit (saying Bye, the workers and the
#          collector leaving, printing the summary table).
# It also counts the warn/error log lines over all runs (0 for a clean run).
# Then the same study through the separate programs (resil-broker,
# resil-collector and WORKERS resil-worker processes over loopback tcp):
# the median, over the runs, of the time from "study summarised" to the exit
# of the last of them.
#
#   bench/shutdown.sh [REPEAT] [STUDY.json] [WORKERS]
set -euo pipefail
. "$(dirname "$0")/lib.sh"
repeat=${1:-5}
study=${2:-$here/studies/tiny.json}
workers=${3:-2}
base=$(bench_cluster)
log=$(mktemp /tmp/resil-shutdown-XXXXXX.log)
trap 'rm -f "$log"' EXIT

# A log line's UTC timestamp (2026-01-02T03:04:05.678Z) in epoch seconds.
stamp() { date -u -d "$1" +%s.%N; }

db="resil_shutdown_$$"
ci="$base dbname=$db"

run_once() { # -> "wall work exit warnings"
  local t0 t1 rc=0
  fresh_db "$base" "$db" >/dev/null
  t0=$(date +%s.%N)
  "$bin/resil" run --db "$ci" --workers "$workers" --quiet "$study" >/dev/null 2>"$log" || rc=$?
  t1=$(date +%s.%N)
  if [ "$rc" -ne 0 ]; then
    echo "shutdown.sh: resil run exited $rc; its log:" >&2
    cat "$log" >&2
    exit 1
  fi
  local line ts
  line=$(grep 'msg="study summarised"' "$log" | tail -1)
  ts=$(stamp "${line%% *}")
  local warn
  warn=$(grep -c 'level=warn\|level=error' "$log" || true)
  awk -v a="$t0" -v b="$ts" -v c="$t1" -v w="$warn" \
    'BEGIN {printf "%.3f %.3f %.3f %d\n", c - a, b - a, c - b, w}'
}


echo "shutdown benchmark: resil run $(basename "$study"), $workers workers, median of $repeat"
walls=() works=() exits=() warns=0
for r in $(seq 1 "$repeat"); do
  read -r w k e n < <(run_once)
  printf 'run %d: wall=%.3f s  work=%.3f s  exit=%.3f s  warn/error lines=%d\n' "$r" "$w" "$k" "$e" "$n"
  walls+=("$w"); works+=("$k"); exits+=("$e"); warns=$((warns + n))
done
printf 'median: wall=%.3f s  work=%.3f s  exit after "study summarised"=%.3f s  warn/error lines (all runs)=%d\n' \
  "$(printf '%s\n' "${walls[@]}" | median)" "$(printf '%s\n' "${works[@]}" | median)" \
  "$(printf '%s\n' "${exits[@]}" | median)" "$warns"

programs_once() { # -> seconds from "study summarised" to the last program's exit
  local port out
  port=$(free_port)
  out=$(mktemp -d /tmp/resil-shutdown-XXXXXX)
  fresh_db "$base" "$db" >/dev/null
  # Each program's exit time is taken by the subshell that waited for it.
  ( "$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$port" --quiet "$study" 2>>"$log"
    date +%s.%N >"$out/broker" ) &
  ( "$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + 1))" \
      --db "$ci" 2>>"$log"; date +%s.%N >"$out/collector" ) &
  for i in $(seq 1 "$workers"); do
    ( "$bin/resil-worker" --broker "tcp://127.0.0.1:$port" --max-retries 3 2>>"$log"
      date +%s.%N >"$out/worker$i" ) &
  done
  wait
  local line ts last
  line=$(grep 'msg="study summarised"' "$log" | tail -1)
  ts=$(stamp "${line%% *}")
  last=$(cat "$out"/* | sort -n | tail -1)
  rm -rf "$out"
  : >"$log"
  awk -v a="$ts" -v b="$last" 'BEGIN {printf "%.3f\n", b - a}'
}

echo "the same study through resil-broker, resil-collector and $workers resil-worker processes"
lasts=()
for r in $(seq 1 "$repeat"); do
  e=$(programs_once)
  printf 'run %d: last program exited %.3f s after "study summarised"\n' "$r" "$e"
  lasts+=("$e")
done
printf 'median: last program exited %.3f s after "study summarised"\n' \
  "$(printf '%s\n' "${lasts[@]}" | median)"
drop_db "$base" "$db"
