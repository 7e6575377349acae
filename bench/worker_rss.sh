#!/usr/bin/env bash
# worker_rss.sh - a real resil-worker process's memory over a long study:
# resil-broker + resil-collector + one resil-worker over loopback tcp into a
# fresh database of the local PostgreSQL, on the city area with every
# bundled event and the reference configuration, EPISODES episodes per
# event. While it runs, the worker's VmRSS and VmHWM (/proc/PID/status) are
# printed each time the stored episodes pass 10^3, 10^4, 10^5, ...; a flat
# VmRSS column is a worker that does not grow.
#
#   bench/worker_rss.sh [EPISODES_PER_EVENT [UNIT]]     defaults: 20000 50
set -euo pipefail
. "$(dirname "$0")/lib.sh"
episodes=${1:-20000}
unit=${2:-50}
base=$(bench_cluster)
db="resil_bench_rss_$$"
ci="$base dbname=$db"
spec=$(mktemp /tmp/resil-bench-rss-XXXXXX.json)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -f "$spec"
  drop_db "$base" "$db"
}
trap cleanup EXIT
cat >"$spec" <<JSON
{"name": "bench-worker-rss", "seed": 1, "episodes": $episodes, "unit_episodes": $unit,
 "area": {"generator": "synthetic", "preset": "city", "seed": 7},
 "events": ["all"], "configs": [{"name": "reference"}]}
JSON
fresh_db "$base" "$db" >/dev/null
port=$(free_port)
"$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$port" --quiet "$spec" 2>/dev/null &
b=$!; pids+=("$b")
"$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + 1))" \
  --db "$ci" 2>/dev/null &
pids+=($!)
"$bin/resil-worker" --broker "tcp://127.0.0.1:$port" 2>/dev/null &
w=$!; pids+=("$w")

echo "worker memory: city, 5 events x $episodes episodes, units of $unit, one worker"
printf '%12s %10s %12s %12s\n' episodes seconds "VmRSS MiB" "VmHWM MiB"
# Marks 1, 2 and 5 times each power of ten; the last reading before the
# worker leaves is printed too.
marks=(1000 2000 5000)
t0=$(date +%s)
last=""
while kill -0 "$b" 2>/dev/null && kill -0 "$w" 2>/dev/null; do
  n=$(psql "$ci" -tAc "SELECT count(*) FROM resil.episodes" 2>/dev/null || echo 0)
  rss=$(proc_kb "$w" VmRSS); hwm=$(proc_kb "$w" VmHWM)
  if [ -n "$rss" ] && [ -n "$hwm" ]; then
    line=$(printf '%12d %10d %12.1f %12.1f' "${n:-0}" $(($(date +%s) - t0)) \
      "$(awk "BEGIN {print $rss / 1024}")" "$(awk "BEGIN {print $hwm / 1024}")")
    if [ "${n:-0}" -ge "${marks[0]}" ]; then
      echo "$line"; last=""
      while [ "${marks[0]}" -le "${n:-0}" ]; do marks=("${marks[@]:1}" $((marks[0] * 10))); done
    else
      last=$line
    fi
  fi
  sleep 1
done
[ -z "$last" ] || echo "$last"
wait "$b" || true
