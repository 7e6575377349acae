#!/usr/bin/env bash
# import_region.sh - how long `resil import opendss --check` takes, and how
# much memory it needs, on a region-sized circuit: bench/opendss_region.py's
# default region (8 substations x 4 copies of the SMART-DS feeder udt14717:
# about 130,000 lines and 58,400 loads). The target is at most 30 s and 2 GB.
#
#   bench/import_region.sh [EXTRA_IMPORT_OPTIONS...]
#
#   RESIL_BENCH_DIR  where the region is (generated there when it has no
#                    Master.dss); default var/bench-region
#   RESIL_BIN        the resil binary (or a folder holding it); default
#                    build/bin/resil
#   RESIL_BENCH_NO_GNU_TIME  set: use the fallback even if /usr/bin/time exists
#
# Prints the wall time and maximum resident set size (GNU time when
# /usr/bin/time exists, else bash's time and the peak RSS the kernel keeps
# for waited-for children), then the importer's report lines on loads,
# customers, feeders and nodes. Exits with the importer's status.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
dir=${RESIL_BENCH_DIR:-var/bench-region}
resil=${RESIL_BIN:-build/bin/resil}
[ -d "$resil" ] && resil=$resil/resil
if [ ! -x "$resil" ]; then
  echo "import_region: no resil binary at $resil (set RESIL_BIN)" >&2
  exit 1
fi
if ! "$resil" import opendss --help 2>&1 | grep -q -- '--check'; then
  echo "import_region: $resil has no 'import opendss --check' (an old build?);" \
       "rebuild it or set RESIL_BIN, e.g. RESIL_BIN=build-w/bin/resil" >&2
  exit 1
fi
if [ ! -f "$dir/Master.dss" ]; then
  echo "import_region: generating the region into $dir" >&2
  python3 bench/opendss_region.py "$dir" >&2
fi

scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
out=$scratch/import.out tim=$scratch/import.time
cmd=("$resil" import opendss --check --coord-unit m "$@" "$dir/Master.dss")
rc=0
if [ -x /usr/bin/time ] && [ -z "${RESIL_BENCH_NO_GNU_TIME:-}" ]; then
  /usr/bin/time -f '%e %M' -o "$tim" "${cmd[@]}" >"$out" || rc=$?
  read -r wall rss_kb <"$tim"
else
  # No GNU time: bash's time for the wall clock and, for the peak RSS, the
  # largest maxrss of waited-for children (getrusage RUSAGE_CHILDREN via a
  # python3 child that runs the importer, so only it is measured).
  TIMEFORMAT=%R
  { time python3 - "${cmd[@]}" >"$out" 2>"$tim.rss" <<'PY' ; } 2>"$tim" || rc=$?
import resource, subprocess, sys
rc = subprocess.call(sys.argv[1:])
sys.stderr.write('%d\n' % resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
sys.exit(rc)
PY
  wall=$(tail -n 1 "$tim")
  rss_kb=$(tail -n 1 "$tim.rss")
  head -n -1 "$tim.rss" >&2 || true
fi
awk -v w="$wall" -v k="$rss_kb" 'BEGIN {
  printf "wall_s: %s\nmax_rss_kb: %s\nmax_rss_mb: %.1f\n", w, k, k / 1024 }'
grep -E '^(area|status|lines|switches|transformers|loads_[a-z]*|customers[a-z_]*|substations|feeders|nodes|components|customer_points|warnings):' "$out" || true
if [ "$rc" -ne 0 ]; then
  echo "import_region: the import failed (exit $rc)" >&2
fi
exit "$rc"
