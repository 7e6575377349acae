# lib.sh - what the benchmark scripts share; sourced, not run. Defines
#   here, bin         the checkout and its programs ($RESIL_BIN overrides)
#   bench_cluster     starts (or reuses) the benchmarks' local PostgreSQL
#                     under var/benchdb and prints its conninfo
#   fresh_db BASE DB  an empty database DB with PostGIS; prints its conninfo
#   drop_db BASE DB   drops DB (connections forced out), silently
#   free_port         a port for loopback tcp in 20000-39999 (the programs
#                     refuse to bind one in use, which a run then reports)
#   median            the median of the numbers on stdin, one a line
#   proc_kb PID FIELD a /proc/PID/status field in kB (VmRSS, VmHWM), or ""
#   steady_rate CONNINFO
#                     episodes/s stored between the first and the last committed
#                     batch, the first batch's own episodes left out (they were
#                     computed before the span begins)
#   city_study FILE NAME EPISODES [CONFIG_JSON]
#                     writes the benchmarks' study: the city area (seed 7),
#                     the strongest bundled event, units of 10 episodes, one
#                     configuration (default the reference)
here=$(cd "$(dirname "${BASH_SOURCE[1]}")/.." && pwd)
bin=${RESIL_BIN:-$here/build/bin}
# Notices ("database ... does not exist, skipping") are not results.
export PGOPTIONS="${PGOPTIONS:-} -c client_min_messages=warning"

bench_cluster() { bash "$here/scripts/localdb.sh" start "$here/var/benchdb"; }

drop_db() { psql "$1" -qc "DROP DATABASE IF EXISTS $2 WITH (FORCE)" >/dev/null 2>&1 || true; }

fresh_db() {
  drop_db "$1" "$2"
  psql "$1" -qc "CREATE DATABASE $2" >/dev/null
  psql "$1 dbname=$2" -qc "CREATE EXTENSION IF NOT EXISTS postgis" >/dev/null
  echo "$1 dbname=$2"
}

free_port() { echo $((20000 + RANDOM % 20000)); }

median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }

proc_kb() { awk -v k="$2:" '$1 == k {print $2}' "/proc/$1/status" 2>/dev/null || true; }

steady_rate() {
  psql "$1" -tAc "WITH t AS (SELECT min (stored_at) AS t0, max (stored_at) AS t1 FROM resil.episodes)
    SELECT round ((count(*) FILTER (WHERE e.stored_at > t.t0)
                   / greatest (extract (epoch FROM t.t1 - t.t0), 1e-3))::numeric, 1)
    FROM resil.episodes e, t GROUP BY t.t0, t.t1"
}

city_study() {
  local config=${4:-'{"name": "reference"}'}
  cat >"$1" <<JSON
{"name": "$2", "seed": 1, "episodes": $3, "unit_episodes": 10,
 "area": {"generator": "synthetic", "preset": "city", "seed": 7},
 "events": ["$("$bin/bench_engine" --strongest)"], "configs": [$config]}
JSON
}
