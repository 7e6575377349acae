#!/usr/bin/env bash
# pipeline.sh - through-the-pipeline benchmark: the city area, one strong
# event, one configuration (the reference, or the reference with POLICY as
# its restoration policy), run by resil-broker + resil-collector
# + 1 and then 2 resil-worker processes over loopback tcp into the local
# PostgreSQL. Reports episodes/s and each worker's peak RSS (from
# /proc/PID/status VmHWM, sampled until the worker exits), beside the
# engine's in-process rate on one core over the same episodes. REPEAT rounds
# (default 3), each into fresh databases; medians and within-round ratios.
#
#   bench/pipeline.sh [EPISODES] [REPEAT] [POLICY]
set -euo pipefail
. "$(dirname "$0")/lib.sh"
episodes=${1:-200}
repeat=${2:-3}
policy=${3:-}
config='{"name": "reference"}'
[ -z "$policy" ] || config="{\"name\": \"$policy\", \"policy\": \"$policy\"}"
base=$(bench_cluster)
event=$("$bin/bench_engine" --strongest)
spec=$(mktemp /tmp/resil-bench-XXXXXX.json)
city_study "$spec" bench-pipeline "$episodes" "$config"

run_once() { # workers -> "episodes_per_s wall_seconds peak_kb"
  local n=$1 port db
  port=$(free_port)
  db="resil_bench_$$"
  local ci
  ci=$(fresh_db "$base" "$db")
  local t0 t1 wp=() peak=0
  t0=$(date +%s.%N)
  "$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$port" --quiet "$spec" 2>/dev/null & local b=$!
  "$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + 1))" --db "$ci" 2>/dev/null & local c=$!
  for i in $(seq 1 "$n"); do "$bin/resil-worker" --broker "tcp://127.0.0.1:$port" 2>/dev/null & wp+=($!); done
  while kill -0 "$b" 2>/dev/null; do
    for p in "${wp[@]}"; do k=$(proc_kb "$p" VmHWM); [ -n "$k" ] && [ "$k" -gt "$peak" ] && peak=$k; done
    sleep 0.2
  done
  wait "$b"; t1=$(date +%s.%N)
  wait "$c" "${wp[@]}" 2>/dev/null || true
  # Steady-state rate (steady_rate): study setup (generation, storing the
  # area, blob fetch) is not counted; the wall time including it is
  # reported too.
  local rate
  rate=$(steady_rate "$ci")
  drop_db "$base" "$db"
  echo "$rate $(awk "BEGIN {print $t1 - $t0}") $peak"
}


# Rounds, each: the engine in-process on one core (bench_engine, the same
# episodes), then 1 worker, then 2 workers. Interleaved so that a slow spell
# of a shared machine falls on all three alike; the ratios are taken within
# each round and their median printed.
echo "pipeline benchmark: city, event $event, ${policy:-reference}, $episodes episodes, $repeat rounds"
inproc=() r1=() r2=() s1=() s2=() p1=() p2=() q1=() q2=()
for r in $(seq 1 "$repeat"); do
  inproc+=("$("$bin/bench_engine" "$episodes" city "" "${policy:-proximity}" 2>&1 | awk '/episodes\/s/ {print $6}')")
  read -r e s p < <(run_once 1); r1+=("$e"); s1+=("$s"); p1+=("$p")
  read -r e s p < <(run_once 2); r2+=("$e"); s2+=("$s"); p2+=("$p")
  q1+=("$(awk "BEGIN {print ${r1[-1]} / ${inproc[-1]}}")")
  q2+=("$(awk "BEGIN {print ${r2[-1]} / ${r1[-1]}}")")
done
med() { printf '%s\n' "$@" | median; }
printf 'in-process  episodes/s=%s (one core; runs: %s)\n' "$(med "${inproc[@]}")" "${inproc[*]}"
for n in 1 2; do
  if [ "$n" = 1 ]; then rates=("${r1[@]}") secs=("${s1[@]}") peaks=("${p1[@]}")
  else rates=("${r2[@]}") secs=("${s2[@]}") peaks=("${p2[@]}"); fi
  printf 'workers=%d  episodes/s=%s (steady state; runs: %s)  wall=%.1f s (incl. setup)  worker peak RSS=%.1f MiB\n' \
    "$n" "$(med "${rates[@]}")" "${rates[*]}" "$(med "${secs[@]}")" "$(awk "BEGIN {print $(med "${peaks[@]}") / 1024}")"
done
printf '1 worker / in-process: %.2fx (median of the rounds: %s)\n' "$(med "${q1[@]}")" "${q1[*]}"
printf '2 workers / 1 worker:  %.2fx (median of the rounds: %s)\n' "$(med "${q2[@]}")" "${q2[*]}"
rm -f "$spec"
