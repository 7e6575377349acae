#!/usr/bin/env bash
# up.sh - runs a study with the three programs as separate processes on this
# machine, the way they are laid out across machines: one broker, C
# collectors, N workers, over tcp on loopback (the broker on port P, the
# collectors on P+1 .. P+C). Prints the summary table.
#
#   compose/up.sh [--db CONNINFO] [--workers N] [--collectors C] [--port P]
#                 [--keys DIR] STUDY.json
#
# Without --db it uses the project's local cluster under var/pg. With --keys
# every program gets a certificate from DIR (written there first when
# missing: broker, collector-1.., worker-1.., the public ones of collectors
# and workers in DIR/allow) and every link uses CURVE (docs/security.md).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${RESIL_BIN:-$here/build/bin}
db= workers=2 collectors=1 port=5555 keys=
while [ $# -gt 1 ]; do
  case "$1" in
    --db) db=$2; shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --collectors) collectors=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    --keys) keys=$2; shift 2 ;;
    *) echo "up.sh: unknown option $1" >&2; exit 1 ;;
  esac
done
study=${1:?usage: compose/up.sh [--db CONNINFO] [--workers N] [--collectors C] [--port P] [--keys DIR] STUDY.json}
[ -n "$db" ] || db=$(bash "$here/scripts/localdb.sh" start "$here/var/pg")

# key_args ROLE NAME: the options giving program NAME its keys, if any.
key_args() {
  [ -n "$keys" ] || return 0
  local role=$1 name=$2
  if [ ! -e "$keys/$name.key_secret" ]; then
    "$bin/resil" keygen --dir "$keys" "$role" "$name" >/dev/null
    if [ "$role" != broker ]; then mkdir -p "$keys/allow"; cp "$keys/$name.key" "$keys/allow/"; fi
  fi
  printf '%s\n' --cert "$keys/$name.key_secret"
  case $role in
    broker) printf '%s\n' --allow "$keys/allow" ;;
    collector) printf '%s\n' --allow "$keys/allow" --broker-key "$keys/broker.key" ;;
    worker) printf '%s\n' --broker-key "$keys/broker.key" ;;
  esac
}
if [ -n "$keys" ]; then
  # Every certificate first: the broker and the collectors read the
  # allow-list as it is when they start (and again when it changes).
  key_args broker broker >/dev/null
  for i in $(seq 1 "$collectors"); do key_args collector "collector-$i" >/dev/null; done
  for i in $(seq 1 "$workers"); do key_args worker "worker-$i" >/dev/null; done
fi

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

mapfile -t ka < <(key_args broker broker)
"$bin/resil-broker" --db "$db" --bind "tcp://127.0.0.1:$port" "${ka[@]}" "$study" & broker=$!
for i in $(seq 1 "$collectors"); do
  mapfile -t ka < <(key_args collector "collector-$i")
  "$bin/resil-collector" --broker "tcp://127.0.0.1:$port" --bind "tcp://127.0.0.1:$((port + i))" \
    --db "$db" "${ka[@]}" & pids+=($!)
done
for i in $(seq 1 "$workers"); do
  mapfile -t ka < <(key_args worker "worker-$i")
  "$bin/resil-worker" --broker "tcp://127.0.0.1:$port" --name "local-$i" "${ka[@]}" & pids+=($!)
done
wait "$broker"
wait "${pids[@]}" 2>/dev/null || true
trap - EXIT
"$bin/resil" report --db "$db" "$study"
