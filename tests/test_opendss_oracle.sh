#!/usr/bin/env bash
# test_opendss_oracle.sh - the importer against an independent reading of
# the same files (issue 9): tests/opendss_oracle.py follows OpenDSS's
# connectivity rules with the Python standard library only and shares no
# code with import/opendss/. For every shared model the two must agree on
# the loads and customers defined, the loads and customers a source reaches,
# and the buses it reaches (the importer's nodes less the extra root nodes
# of the feeders it split off at substation buses).
#
#   tests/test_opendss_oracle.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
data=$src/tests/data/opendss
fail=0
field() { sed -n "s/^$2: //p" <<<"$1"; }
jfield() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }
for m in ieee/13Bus/IEEE13Nodeckt.dss ieee/34Bus/Run_IEEE34Mod1.dss ieee/34Bus/Run_IEEE34Mod2.dss \
         ieee/37Bus/ieee37.dss ieee/123Bus/Run_IEEE123Bus.DSS epri-j1/Master_noPV.dss \
         epri-ckt5/Master_ckt5.dss epri-ckt7/Master_ckt7.dss smart-ds-gso-udt14717/Master.dss; do
  imp=$("$build/bin/resil" import opendss --check "$data/$m" 2>/dev/null) \
    || { echo "FAIL $m: the importer refused it"; fail=1; continue; }
  ora=$(python3 "$src/tests/opendss_oracle.py" "$data/$m") \
    || { echo "FAIL $m: the oracle refused it"; fail=1; continue; }
  nodes=$(field "$imp" nodes) feeders=$(field "$imp" feeders) sources=$(field "$imp" sources)
  pairs="buses:buses loads_defined:loads customers_defined:customers loads_imported:reachable_loads
         customers_imported:reachable_customers"
  line="$m:"
  for p in $pairs; do
    a=$(field "$imp" "${p%%:*}") b=$(jfield "$ora" "${p##*:}")
    line+=" ${p%%:*}=$a/$b"
    [ "$a" = "$b" ] || { echo "FAIL $m: importer ${p%%:*} $a, oracle ${p##*:} $b"; fail=1; }
  done
  reached=$((nodes - feeders + sources)) want=$(jfield "$ora" reachable_buses)
  [ "$reached" = "$want" ] || { echo "FAIL $m: importer reaches $reached buses, oracle $want"; fail=1; }
  dropped=$(field "$imp" loads_dropped)
  [ "$dropped" = 0 ] || { echo "FAIL $m: $dropped loads dropped"; fail=1; }
  echo "ok $line buses=$reached/$want"
done
exit $fail
