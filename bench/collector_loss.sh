#!/usr/bin/env bash
# collector_loss.sh - what losing the collector costs a running study: the
# city area, strongest event, reference configuration, EPISODES episodes,
# resil-broker + one resil-collector + 2 resil-worker over loopback tcp with
# the default heartbeat (1 s) and lease (120 s). Once AT episodes are stored
# the collector is killed with SIGKILL and started again at once on the same
# endpoint. Prints the longest pause between two stored batches, the units
# the broker issued again, and what its log says about the lost collector.
#
#   bench/collector_loss.sh [EPISODES] [AT]
set -euo pipefail
. "$(dirname "$0")/lib.sh"
episodes=${1:-20000}
at=${2:-3000}
base=$(bench_cluster)
event=$("$bin/bench_engine" --strongest)
work=$(mktemp -d /tmp/resil-loss-XXXXXX)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$work"' EXIT
city_study "$work/study.json" bench-collector-loss "$episodes"
port=$(free_port)
db=resil_loss_$$
ci=$(fresh_db "$base" "$db")
"$bin/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$port" --quiet "$work/study.json" \
  2>"$work/broker.log" & b=$!
collector() {
  "$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + 1))" \
    --db "$ci" 2>>"$work/collector.log" & c=$!
  pids+=("$c")
}
collector
for i in 1 2; do "$bin/resil-worker" --broker "tcp://127.0.0.1:$port" 2>/dev/null & pids+=($!); done
until [ "$(psql "$ci" -tAc "SELECT count(*) >= $at FROM resil.episodes" 2>/dev/null)" = t ]; do sleep 0.05; done
kill -9 "$c"
wait "$c" 2>/dev/null || true
collector
wait "$b"
wait "${pids[@]}" 2>/dev/null || true
echo "collector loss: city, event $event, $episodes episodes, collector killed at $at stored and restarted at once"
psql "$ci" -tAc "WITH s AS (SELECT DISTINCT stored_at FROM resil.episodes),
  g AS (SELECT stored_at - lag (stored_at) OVER (ORDER BY stored_at) AS gap FROM s)
  SELECT 'longest pause between stored batches: ' || round (extract (epoch FROM max (gap))::numeric, 2)
         || ' s; episodes stored: ' || (SELECT count(*) FROM resil.episodes) FROM g"
echo "units issued again: $(grep -c 'unit reissued' "$work/broker.log" || true)"
grep 'peer removed' "$work/broker.log" | sed 's/^.*msg=/broker: /' || true
drop_db "$base" "$db"
