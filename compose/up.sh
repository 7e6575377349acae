#!/usr/bin/env bash
# up.sh - runs a study with the three programs as separate processes on this
# machine, the way they are laid out across machines: one broker, C
# collectors, N workers, over tcp on loopback (the broker on port P, the
# collectors on P+1 .. P+C). Prints the summary table.
#
#   compose/up.sh [--db CONNINFO] [--workers N] [--collectors C] [--port P] STUDY.json
#
# Without --db it uses the project's local cluster under var/pg.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${RESIL_BIN:-$here/build/bin}
db= workers=2 collectors=1 port=5555
while [ $# -gt 1 ]; do
  case "$1" in
    --db) db=$2; shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --collectors) collectors=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    *) echo "up.sh: unknown option $1" >&2; exit 1 ;;
  esac
done
study=${1:?usage: compose/up.sh [--db CONNINFO] [--workers N] [--collectors C] [--port P] STUDY.json}
[ -n "$db" ] || db=$(bash "$here/scripts/localdb.sh" start "$here/var/pg")

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

"$bin/resil-broker" --db "$db" --bind "tcp://127.0.0.1:$port" "$study" & broker=$!
for i in $(seq 1 "$collectors"); do
  "$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + i))" --db "$db" & pids+=($!)
done
for i in $(seq 1 "$workers"); do
  "$bin/resil-worker" --broker "tcp://127.0.0.1:$port" --name "local-$i" & pids+=($!)
done
wait "$broker"
wait "${pids[@]}" 2>/dev/null || true
trap - EXIT
"$bin/resil" report --db "$db" "$study"
