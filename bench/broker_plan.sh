#!/usr/bin/env bash
# broker_plan.sh - planning a large study: resil-broker on a study of
# 5 bundled events x 2 configurations x EPISODES episodes (default 10^6, so
# 10^7 in all) on the tiny area, in units of UNIT episodes (default 10),
# against a fresh database in the local PostgreSQL, with no worker: the
# broker plans, listens, and is stopped. Reports the time from the broker's
# start to its "study planned" line, its own plan_ms (the book plus reading
# what is stored), and the broker's peak RSS (VmHWM from /proc once it is
# listening), each the median of REPEAT starts (default 3).
#
# Two settings: "fresh" (the study stored, no episode yet: every start after
# the first, so migrations are not timed) and "resume" (STORED_PCT percent
# of every (event, configuration) stored as a prefix, with one unit in
# every 100 of it missing, as a broker restarted late in a study finds it;
# the rows are inserted by SQL, which takes a while for 10^7).
#
#   bench/broker_plan.sh [EPISODES [UNIT [STORED_PCT [REPEAT]]]]
#
# RESIL_BENCH_KEEP=1 leaves the database (its name is printed) for a look;
# RESIL_BIN_BEFORE=DIR also times the resil-broker in DIR on the same
# database, for before/after figures.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
episodes=${1:-1000000}
unit=${2:-10}
stored_pct=${3:-90}
repeat=${4:-3}
base=$(bench_cluster)
db="resil_bench_plan_$$"
ci="$base dbname=$db"
spec=$(mktemp /tmp/resil-bench-plan-XXXXXX.json)
log=$(mktemp /tmp/resil-bench-plan-XXXXXX.log)
cleanup() {
  rm -f "$spec" "$log"
  if [ "${RESIL_BENCH_KEEP:-0}" = 1 ]; then echo "kept database $db"; return; fi
  drop_db "$base" "$db"
}
trap cleanup EXIT
cat >"$spec" <<JSON
{"name": "bench-plan", "seed": 1, "episodes": $episodes, "unit_episodes": $unit,
 "area": {"generator": "synthetic", "preset": "tiny", "seed": 3},
 "events": ["all"], "configs": [{"name": "reference"}, {"name": "crit", "policy": "criticality"}]}
JSON
fresh_db "$base" "$db" >/dev/null

now() { date +%s.%N; }

start_once() { # BIN_DIR -> "seconds_to_planned plan_ms peak_kb units episodes_to_run"
  local dir=$1 port b t0 t1 hwm
  port=$(free_port)
  : >"$log"
  t0=$(now)
  "$dir/resil-broker" --db "$ci" --bind "tcp://127.0.0.1:$port" --quiet "$spec" 2>"$log" &
  b=$!
  t1=""
  while kill -0 "$b" 2>/dev/null; do
    if [ -z "$t1" ] && grep -q "study planned" "$log"; then t1=$(now); fi
    if grep -q "broker listening" "$log"; then break; fi
    sleep 0.005
  done
  [ -n "$t1" ] || t1=$(now)
  hwm=$(proc_kb "$b" VmHWM)
  kill -TERM "$b" 2>/dev/null || true
  wait "$b" 2>/dev/null || true
  grep -q "study planned" "$log" || { cat "$log" >&2; echo "broker did not plan" >&2; exit 1; }
  local line
  line=$(grep "study planned" "$log" | tail -1)
  val() { local v; v=$(sed -n "s/.* $1=\([0-9.]*\).*/\1/p" <<<"$line"); echo "${v:--}"; }
  echo "$(awk "BEGIN {print $t1 - $t0}") $(val plan_ms) ${hwm:-0} $(val units) $(val episodes_to_run)"
}


report() { # name bin_dir
  local secs=() plans=() peaks=() units="" torun=""
  for r in $(seq 1 "$repeat"); do
    read -r s p k u t < <(start_once "$2")
    secs+=("$s"); plans+=("${p:-0}"); peaks+=("$k"); units=$u; torun=$t
  done
  printf '%-13s units=%s episodes_to_run=%s  start-to-planned=%.2f s  plan_ms=%s  broker peak RSS=%.1f MiB\n' \
    "$1" "$units" "$torun" "$(printf '%s\n' "${secs[@]}" | median)" \
    "$(printf '%s\n' "${plans[@]}" | median)" \
    "$(awk "BEGIN {print $(printf '%s\n' "${peaks[@]}" | median) / 1024}")"
}

echo "broker planning: 5 events x 2 configs x $episodes episodes, units of $unit, median of $repeat"
start_once "$bin" >/dev/null # migrations and the study's own rows, not timed
both() { # name
  report "$1" "$bin"
  if [ -n "${RESIL_BIN_BEFORE:-}" ]; then report "$1-before" "$RESIL_BIN_BEFORE"; fi
}
both fresh
study=$(psql "$ci" -tAc "SELECT study_id FROM resil.studies")
n=$((episodes * stored_pct / 100))
t0=$(now)
psql "$ci" -qc "INSERT INTO resil.episodes (study_id, event_idx, config_idx, episode, peak,
  duration, auc, n_failed, trajectory, worker)
  SELECT '$study', e.event_idx, c.config_idx, k, 0, 0, 0, 0, '{}', 'bench'
  FROM resil.events e JOIN resil.configs c USING (study_id), generate_series (0, $n - 1) k
  WHERE e.study_id = '$study' AND (k / $unit) % 100 <> 99"
psql "$ci" -qc "VACUUM ANALYZE resil.episodes"
echo "stored $(psql "$ci" -tAc "SELECT count(*) FROM resil.episodes") episodes by SQL in $(awk "BEGIN {printf \"%.0f\", $(now) - $t0}") s"
both resume
