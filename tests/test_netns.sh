#!/usr/bin/env bash
# test_netns.sh - across machines, for real (issue 11): the database, the
# broker, the collector and two workers each in a network namespace of its
# own (ip netns), joined by veth pairs on one bridge, each with its own
# address. PostgreSQL listens on TCP in its namespace and the programs log in
# as a writer login with its password (resil roles); every link uses CURVE
# keys (resil keygen), as across machines it must. Mid-study one worker's
# link goes down for longer than three heartbeats and comes back. The stored
# episodes and summaries must be the same bytes as those of the same study
# run on loopback (resil run). Every namespace, link and process is removed
# at the end, whether the test passed or not.
#
#   tests/test_netns.sh BUILD_DIR SOURCE_DIR        (as root)
set -euo pipefail
build=$1 src=$2
bin=$build/bin
fail() { echo "test_netns: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || fail "needs root (ip netns); CI runs as root"
command -v ip >/dev/null || fail "iproute2 (ip) is not installed"

tag=rs$(( $$ % 100000 ))                # names of namespaces, links, bridge
net=10.77.$(( $$ % 250 ))               # this run's /24
tmp=$(mktemp -d /tmp/resil-netns-XXXXXX)
chmod 755 "$tmp"
names=(db br co w1 w2)
declare -A addr
pids=()

cleanup() {
  set +e
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done
  bash "$src/scripts/localdb.sh" stop "$tmp/db" >/dev/null 2>&1
  for n in "${names[@]}"; do
    for p in $(ip netns pids "$tag-$n" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
    ip netns del "$tag-$n" 2>/dev/null
    ip link del "$tag$n" 2>/dev/null
  done
  ip link del "${tag}sw" 2>/dev/null
  if [ "${keep_logs:-0}" = 1 ]; then echo "test_netns: logs kept in $tmp" >&2; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
keep_logs=1 # until the end is reached

# ---- the network: one bridge, a namespace per program -------------------------
ip link add "${tag}sw" type bridge
ip link set "${tag}sw" up
i=1
for n in "${names[@]}"; do
  ip netns add "$tag-$n"
  ip netns exec "$tag-$n" ip link set lo up
  ip link add "$tag$n" type veth peer name eth0 netns "$tag-$n"
  ip link set "$tag$n" master "${tag}sw" up
  addr[$n]=$net.$i
  ip netns exec "$tag-$n" ip addr add "${addr[$n]}/24" dev eth0
  ip netns exec "$tag-$n" ip link set eth0 up
  i=$((i + 1))
done
in_ns() { local n=$1; shift; ip netns exec "$tag-$n" "$@"; }

# ---- the database, on TCP in its namespace -----------------------------------
owner=$(RESIL_LOCALDB_LISTEN=${addr[db]} RESIL_LOCALDB_CLIENTS=$net.0/24 \
        in_ns db bash "$src/scripts/localdb.sh" start "$tmp/db")
"$bin/resil" migrate --db "$owner" >/dev/null
"$bin/resil" roles --db "$owner" --dir "$tmp" --writer "${tag}w" >/dev/null
writer="host=${addr[db]} port=5432 dbname=resil user=${tag}w passfile=$tmp/${tag}w.pgpass"
# The login works from another namespace, over TCP, with its password only.
in_ns br "$bin/resil" migrate --db "$writer" >/dev/null || fail "the writer cannot reach the database over TCP"

# ---- keys -------------------------------------------------------------------
keys=$tmp/keys
mkdir -p "$keys/allow"
"$bin/resil" keygen --dir "$keys" broker broker >/dev/null
"$bin/resil" keygen --dir "$keys" collector c1 >/dev/null
"$bin/resil" keygen --dir "$keys" worker w1 w2 >/dev/null
cp "$keys"/c1.key "$keys"/w1.key "$keys"/w2.key "$keys/allow/"

# ---- the study ----------------------------------------------------------------
spec=$tmp/netns.json
cat >"$spec" <<JSON
{"name": "netns", "seed": 31, "episodes": 9000, "unit_episodes": 4,
 "area": {"generator": "synthetic", "preset": "tiny", "seed": 3},
 "events": ["all"], "configs": [{"name": "reference"},
 {"name": "crit", "policy": "criticality"}]}
JSON
hb=${RESIL_TEST_HEARTBEAT_MS:-200}
broker_ep=tcp://${addr[br]}:5555
coll_ep=tcp://${addr[co]}:5556
in_ns br "$bin/resil-broker" --db "$writer" --bind "$broker_ep" --heartbeat "$hb" --quiet \
  --min-workers 2 --cert "$keys/broker.key_secret" --allow "$keys/allow" "$spec" \
  >"$tmp/broker.log" 2>&1 &
broker=$!; pids+=("$broker")
in_ns co "$bin/resil-collector" --broker "$broker_ep" --bind "$coll_ep" --advertise "$coll_ep" \
  --db "$writer" --heartbeat "$hb" --cert "$keys/c1.key_secret" --allow "$keys/allow" \
  --broker-key "$keys/broker.key" >"$tmp/collector.log" 2>&1 &
collector=$!; pids+=("$collector")
workers=()
for w in w1 w2; do
  in_ns "$w" "$bin/resil-worker" --broker "$broker_ep" --name "$w" --heartbeat "$hb" \
    --cert "$keys/$w.key_secret" --broker-key "$keys/broker.key" >"$tmp/$w.log" 2>&1 &
  workers+=($!); pids+=($!)
done

q() { psql "$owner" -XtAqc "$1" 2>/dev/null || true; }
total=$((5 * 2 * 9000))
stored=0
for _ in $(seq 1 1200); do
  stored=$(q "SELECT count(*) FROM resil.episodes")
  [ -n "$stored" ] && [ "$stored" -ge $((total / 10)) ] && break
  sleep 0.05
done
[ -n "$stored" ] && [ "$stored" -gt 0 ] && [ "$stored" -lt "$total" ] \
  || fail "the study did not get going (stored '$stored' of $total); logs in $tmp"

# ---- one worker's link down, then up ----------------------------------------------
in_ns w1 ip link set eth0 down
down_at=$(q "SELECT count(*) FROM resil.episodes")
# Up again as soon as the broker has given up on w1 (3 heartbeats of
# silence): the rest of the study sees it come back.
for _ in $(seq 1 600); do
  grep -q 'peer removed" peer=w1' "$tmp/broker.log" && break
  sleep 0.05
done
in_ns w1 ip link set eth0 up
up_at=$(q "SELECT count(*) FROM resil.episodes")
w1_at_up=$(q "SELECT count(*) FROM resil.episodes WHERE worker = 'w1'")
echo "test_netns: w1's link was down from $down_at to $up_at of $total episodes" >&2
[ "$up_at" -lt "$total" ] || fail "the study ended while w1 was away: make it longer"

rc=0; wait "$broker" || rc=$?
[ "$rc" -eq 0 ] || { cat "$tmp/broker.log" >&2; fail "the broker exited $rc"; }
for p in "$collector" "${workers[@]}"; do
  rc=0; wait "$p" || rc=$?
  [ "$rc" -eq 0 ] || fail "a peer exited $rc; logs in $tmp"
done
grep -q 'peer removed" peer=w1' "$tmp/broker.log" \
  || fail "the broker never lost w1: the link was not down long enough"
# Back on its link, w1 said Hello again and ran more of the study.
[ "$(grep -c 'msg="welcomed"' "$tmp/w1.log")" -ge 2 ] || fail "w1 never came back"
[ "$(q "SELECT count(*) FROM resil.episodes WHERE worker = 'w1'")" -gt "$w1_at_up" ] \
  || fail "w1 stored nothing after its link came back"
[ "$(q "SELECT count(*) FROM resil.episodes")" = "$total" ] || fail "episodes missing"

# ---- the same study on loopback ---------------------------------------------------
psql "$owner" -Xqc "CREATE DATABASE ref" >/dev/null
ref="${owner/dbname=resil/dbname=ref}"
psql "$ref" -Xqc "CREATE EXTENSION postgis" >/dev/null
"$bin/resil" run --db "$ref" --workers 2 --quiet "$spec" >/dev/null 2>"$tmp/ref.log" \
  || { cat "$tmp/ref.log" >&2; fail "the loopback run failed"; }
for sql in \
  "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory FROM resil.episodes ORDER BY 1, 2, 3" \
  "SELECT event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, observed, ratio, strict_hit, pragmatic_hit FROM resil.summaries ORDER BY 1, 2, 3"; do
  a=$(psql "$owner" -XtAqc "$sql" | sha256sum) b=$(psql "$ref" -XtAqc "$sql" | sha256sum)
  [ "$a" = "$b" ] || fail "differs from the loopback run: $sql"
done
echo "test_netns: $total episodes across 5 namespaces, the same bytes as on loopback" >&2
keep_logs=0
