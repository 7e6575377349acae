#!/usr/bin/env bash
# deps.sh - installs the Debian 12 packages the project builds, runs and tests
# with. Skips apt entirely when everything is already installed.
set -euo pipefail

pkgs=(
  build-essential cmake pkg-config
  libzmq3-dev libczmq-dev
  protobuf-c-compiler libprotobuf-c-dev
  libgeos-dev libpq-dev libjansson-dev libssl-dev libcmocka-dev
  libeccodes-dev libeccodes-tools libproj-dev proj-data
  postgresql-15 postgresql-15-postgis-3 postgresql-client-15
  clang libclang-rt-14-dev
  docker-compose systemd libmicrohttpd-dev iproute2
)

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
