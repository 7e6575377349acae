#!/usr/bin/env bash
# collector_load.sh - the collector's ingest capacity, apart from the
# workers': one real run (resil-broker, resil-collector, 2 resil-worker, city
# area, strongest event, reference configuration) is recorded by
# bench_collector_load between the workers and the collector; then, REPEAT
# times each, a fresh database, the same study's broker and N collectors
# (N = 1, then 2) take the recorded UnitResult frames replayed at full speed.
# The rate is stored episodes over the span between the first and the last
# committed batch (resil.episodes.stored_at), as in bench/pipeline.sh; the
# median is printed.
#
#   bench/collector_load.sh [EPISODES] [REPEAT]
#
# RESIL_LOAD_RECORDING=FILE keeps the recording in FILE (and its brokers'
# lease secret in FILE.secret), and reuses them when FILE exists already (to
# replay the same frames again, e.g. under perf).
# RESIL_LOAD_SESSIONS=N gives each replaying collector N database sessions
# (--db-sessions; default the collector's own, 2).
set -euo pipefail
. "$(dirname "$0")/lib.sh"
episodes=${1:-20000}
repeat=${2:-3}
base=$(bench_cluster)
event=$("$bin/bench_engine" --strongest)
work=$(mktemp -d /tmp/resil-load-XXXXXX)
trap 'rm -rf "$work"' EXIT
spec=$work/study.json
city_study "$spec" bench-collector "$episodes"


# ---- record --------------------------------------------------------------
rec=${RESIL_LOAD_RECORDING:-$work/results.bin}
# Recorded results carry lease tokens under the recording broker's secret:
# both brokers use the one kept beside the recording (--lease-secret).
secret=$rec.secret
if [ -s "$rec" ]; then
  [ -s "$secret" ] || { echo "collector load: $rec has no $secret (made before lease tokens): delete it to record again" >&2; exit 1; }
  echo "collector load: city, event $event, reference, replaying $rec ($(stat -c %s "$rec") bytes); median of $repeat"
else
(umask 077; head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$secret")
ci=$(fresh_db "$base" resil_load_rec)
p=$(free_port)
"$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$p" --quiet --lease-secret "$secret" "$spec" \
  2>"$work/rec-broker.log" & b=$!
"$bin/bench_collector_load" record --listen "tcp://127.0.0.1:$((p + 2))" \
  --forward "tcp://127.0.0.1:$((p + 1))" --out "$rec" 2>"$work/rec.log" & r=$!
"$bin/resil-collector" --broker "tcp://127.0.0.1:$p" --bind "tcp://127.0.0.1:$((p + 1))" \
  --advertise "tcp://127.0.0.1:$((p + 2))" --db "$ci" 2>"$work/rec-collector.log" & c=$!
w=()
for i in 1 2; do "$bin/resil-worker" --broker "tcp://127.0.0.1:$p" 2>/dev/null & w+=($!); done
wait "$b"
wait "$c" "${w[@]}" 2>/dev/null || true
kill -INT "$r"; wait "$r" || true
stored=$(psql "$ci" -tAc "SELECT count(*) FROM resil.episodes")
drop_db "$base" resil_load_rec
echo "collector load: city, event $event, reference, $episodes episodes recorded ($stored stored), $(stat -c %s "$rec") bytes; median of $repeat"
[ "$stored" = "$episodes" ] || { echo "collector load: the recording run stored $stored of $episodes episodes" >&2; exit 1; }
fi

# ---- replay --------------------------------------------------------------
replay_once() { # collectors -> episodes_per_s
  local n=$1 ci p b cs=() to=() i
  ci=$(fresh_db "$base" resil_load_rep)
  p=$(free_port)
  "$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$p" --quiet --lease-secret "$secret" \
    "$spec" 2>"$work/rep-broker.log" & b=$!
  for i in $(seq 1 "$n"); do
    "$bin/resil-collector" --broker "tcp://127.0.0.1:$p" --bind "tcp://127.0.0.1:$((p + i))" \
      ${RESIL_LOAD_SESSIONS:+--db-sessions "$RESIL_LOAD_SESSIONS"} \
      --db "$ci" 2>>"$work/rep-collector.log" & cs+=($!)
    to+=(--to "tcp://127.0.0.1:$((p + i))")
  done
  # The broker stores the study (and its area) before its first unit: wait
  # until the study row exists, so that the collectors can store episodes.
  until [ "$(psql "$ci" -tAc "SELECT count(*) FROM resil.studies" 2>/dev/null)" = 1 ]; do sleep 0.2; done
  "$bin/bench_collector_load" replay --in "$rec" "${to[@]}" >/dev/null
  wait "$b" || true
  wait "${cs[@]}" 2>/dev/null || true
  echo "$(steady_rate "$ci") $(psql "$ci" -tAc "SELECT count(*) FROM resil.episodes")"
}


for n in 1 2; do
  rates=()
  for k in $(seq 1 "$repeat"); do
    read -r rate count < <(replay_once "$n")
    [ "$count" = "$episodes" ] || echo "collector load: replay stored $count of $episodes episodes" >&2
    rates+=("$rate")
  done
  echo "collectors=$n  episodes/s=$(printf '%s\n' "${rates[@]}" | median) (runs: ${rates[*]})"
done
drop_db "$base" resil_load_rep
