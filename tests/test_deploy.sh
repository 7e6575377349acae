#!/usr/bin/env bash
# test_deploy.sh - the deployment files parse and name what exists (issue
# 11): compose/compose.yaml through `docker-compose config` (Debian's
# docker-compose parses and validates the file with no container engine),
# the systemd units the build configured for its own programs through
# `systemd-analyze verify`, and every package compose/Containerfile
# installs is a package Debian 12 has.
#
#   tests/test_deploy.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d /tmp/resil-deploy-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "test_deploy: $*" >&2; exit 1; }

# ---- compose ----------------------------------------------------------------
command -v docker-compose >/dev/null || fail "docker-compose is not installed (scripts/deps.sh)"
cp -r "$src/compose" "$tmp/compose"
mkdir -p "$tmp/compose/secrets"
echo pw >"$tmp/compose/secrets/db_password"
echo '*:*:*:resil:pw' >"$tmp/compose/secrets/pgpass"
(cd "$tmp" && docker-compose -f compose/compose.yaml config) >"$tmp/config.yaml" 2>"$tmp/config.err" \
  || { cat "$tmp/config.err" >&2; fail "docker-compose config refused compose/compose.yaml"; }
services=$(cd "$tmp" && docker-compose -f compose/compose.yaml config --services | sort | tr '\n' ' ')
[ "$services" = "broker cli collector db keys worker " ] || fail "services are '$services'"
grep -q 'replicas: 2' "$tmp/config.yaml" || fail "the worker service has no deploy.replicas"
# Every program a service runs is one the build installs.
for prog in $(grep -oE '^ *- (resil|resil-broker|resil-collector|resil-worker)$' "$tmp/config.yaml" | awk '{print $2}' | sort -u); do
  [ -x "$build/bin/$prog" ] || fail "compose runs $prog, which the build does not make"
done
echo "test_deploy: compose.yaml: $services" >&2

# ---- systemd units -------------------------------------------------------------
command -v systemd-analyze >/dev/null || fail "systemd-analyze is not installed (scripts/deps.sh)"
units=$build/share/resil/systemd
for u in resil-broker.service resil-collector.service resil-worker@.service; do
  [ -f "$units/$u" ] || fail "the build did not configure $u"
done
cp "$units"/*.service "$tmp/"
ln -s "resil-worker@.service" "$tmp/resil-worker@1.service"
(cd "$tmp" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no \
   ./resil-broker.service ./resil-collector.service ./resil-worker@1.service) >"$tmp/verify.out" 2>&1 \
  || { cat "$tmp/verify.out" >&2; fail "systemd-analyze verify refused a unit"; }
# verify exits 0 on some complaints; any line naming our units is one.
if grep -E 'resil-(broker|collector|worker)' "$tmp/verify.out" >&2; then
  fail "systemd-analyze verify complained (above)"
fi
grep -q '^Restart=on-failure' "$tmp/resil-worker@.service" || fail "units must restart on failure"
echo "test_deploy: units verified" >&2

# ---- Containerfile ---------------------------------------------------------------
pkgs=$(awk '/apt-get install/,/rm -rf/' "$src/compose/Containerfile" \
  | tr ' \\' '\n\n' | grep -E '^[a-z0-9][a-z0-9.+-]+$' \
  | grep -vE '^(apt-get|install|rm|rf|y|no|recommends|var|lib|apt|lists|useradd|system|home|dir|create|resil)$' | sort -u)
[ -n "$pkgs" ] || fail "no packages found in compose/Containerfile"
# One apt-cache call for all (one per package took 20 s); it names each it
# knows in a Package: line.
known=$( (apt-cache show --no-all-versions $pkgs 2>/dev/null || true) | sed -n "s/^Package: //p" | sort -u)
for p in $pkgs; do
  grep -qx "$p" <<<"$known" || fail "compose/Containerfile installs '$p', which Debian does not have"
done
echo "test_deploy: Containerfile packages: $(echo $pkgs | wc -w), all in Debian" >&2
