#!/usr/bin/env bash
# region_study.sh - a study on a region-sized OpenDSS import (issue 9): the
# default region of bench/opendss_region.py (8 substations, 32 copies of the
# SMART-DS feeder udt14717: about 130,000 lines and 58,400 loads) stored with
# `resil import opendss`, a gust front over its patches with `resil import
# weather --csv`, and a study on it with `resil run` (reference
# configuration, EPISODES episodes, local workers). Prints the import's wall
# time and peak memory, the weather import's, and the study's wall time and
# what it summarised.
#
#   bench/region_study.sh [EPISODES]        (default 200)
#
#   RESIL_BENCH_DIR  where the region is (generated when missing); default var/bench-region
#   RESIL_BIN        folder of the programs (bench/lib.sh); default build/bin
set -euo pipefail
source "$(dirname "$0")/lib.sh"
episodes=${1:-200}
dir=${RESIL_BENCH_DIR:-$here/var/bench-region}
[ -f "$dir/Master.dss" ] || python3 "$here/bench/opendss_region.py" "$dir" >&2
base=$(bench_cluster)
ci=$(fresh_db "$base" bench_region)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; drop_db "$base" bench_region' EXIT

/usr/bin/time -f '%e %M' -o "$tmp/imp.time" "$bin/resil" import opendss --db "$ci" \
  --name region --srid 32617 "$dir/Master.dss" >"$tmp/imp.out"
read -r wall rss <"$tmp/imp.time"
echo "opendss_import_s: $wall"
echo "opendss_import_max_rss_mb: $((rss / 1024))"
grep -E '^(nodes|components|feeders|customers|loads_dropped|substations):' "$tmp/imp.out"

# A gust front crossing the region west to east in 12 hours: 38 m/s at its
# line, falling off over 4 km on either side, 8 m/s background.
psql "$ci" -qAt -F, -c "WITH a AS (SELECT area_id FROM resil.areas WHERE name = 'region'),
  p AS (SELECT patch_id, ST_X (ST_Centroid (geom)) AS x FROM resil.patches WHERE area_id = (SELECT area_id FROM a)),
  e AS (SELECT min (x) AS x0, max (x) AS x1 FROM p)
  SELECT patch_id, h, round ((8 + 30 * exp (-power ((x - (x0 + (x1 - x0) * h / 11.0)) / 4000.0, 2)))::numeric, 2)
  FROM p, e, generate_series (0, 11) AS h ORDER BY h, patch_id" >"$tmp/body.csv"
{ echo "patch,hour,gust"; cat "$tmp/body.csv"; } >"$tmp/front.csv"
/usr/bin/time -f '%e' -o "$tmp/wx.time" "$bin/resil" import weather --db "$ci" --area region \
  --event front --start 2024-06-01T12Z --hours 12 --csv "$tmp/front.csv" >/dev/null
echo "weather_import_s: $(cat "$tmp/wx.time")"

cat >"$tmp/study.json" <<JSON
{"name": "region-front", "seed": 3, "episodes": $episodes,
 "area": {"generator": "database", "name": "region"},
 "events": ["front"], "configs": [{"name": "reference"}]}
JSON
/usr/bin/time -f '%e %M' -o "$tmp/run.time" "$bin/resil" run --db "$ci" "$tmp/study.json" \
  >"$tmp/run.out" 2>"$tmp/run.err"
read -r wall rss <"$tmp/run.time"
echo "study_wall_s: $wall"
echo "study_max_rss_mb: $((rss / 1024))"
echo "episodes_stored: $(psql "$ci" -tAc 'SELECT count(*) FROM resil.episodes')"
psql "$ci" -tAc "SELECT 'summary: ' || metric || ' mean ' || round (mean::numeric, 1) FROM resil.summaries ORDER BY metric" 2>/dev/null || true
