#!/usr/bin/env bash
# test.sh - the whole test suite on a fresh Debian 12 machine: installs what is
# needed, builds, starts a throw-away PostgreSQL/PostGIS cluster under
# var/testdb, runs every test with ctest and stops the cluster again.
# Exits non-zero when any test fails.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh

dbdir=var/testdb
rm -rf "$dbdir"
trap 'bash scripts/localdb.sh stop "$dbdir"' EXIT
RESIL_TEST_DB=$(bash scripts/localdb.sh start "$dbdir")
export RESIL_TEST_DB
echo "test: database $RESIL_TEST_DB" >&2

ctest --test-dir build --output-on-failure -j2 "$@"
