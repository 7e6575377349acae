#!/usr/bin/env bash
# localdb.sh - a project-owned PostgreSQL 15 + PostGIS cluster, run as the
# postgres user, listening only on a unix socket inside the data folder.
#
#   scripts/localdb.sh start DIR   create (first time) and start; prints the conninfo
#   scripts/localdb.sh stop DIR
#   scripts/localdb.sh crash DIR      stop at once, as a crash would (pg_ctl -m immediate:
#                                     the next start recovers from the WAL); for the chaos test
#   scripts/localdb.sh conninfo DIR
#
# The cluster has one database, "resil", with the postgis extension.
#
# RESIL_LOCALDB_LISTEN=ADDR and RESIL_LOCALDB_CLIENTS=CIDR (both, for the
# test that puts the database on a network namespace of its own) make it
# also listen on TCP at ADDR and let logins from CIDR in by SCRAM password.
#
# Who may log in (pg_hba.conf, rewritten on every start): the cluster's
# superuser "postgres" only by peer authentication, for the operating-system
# user that started the cluster (and postgres itself); every other login
# (resil roles: the writer and analyst logins) by its SCRAM password. No
# login is trusted without one of the two.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop|crash|conninfo DIR" >&2; exit 2; }

pgbin=/usr/lib/postgresql/15/bin
[ -x "$pgbin/pg_ctl" ] || { echo "localdb: PostgreSQL 15 is not installed ($pgbin/pg_ctl missing); run scripts/deps.sh" >&2; exit 1; }

mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
data="$dir/data"
sock="$dir/run"
conninfo="host=$sock port=5432 dbname=resil user=postgres"

as_pg() {
  if [ "$(id -un)" = postgres ]; then "$@"
  elif [ "$(id -u)" -eq 0 ]; then runuser -u postgres -- "$@"
  else sudo -u postgres -- "$@"; fi
}

case "$cmd" in
start)
  mkdir -p "$sock"
  chown postgres:postgres "$dir" "$sock" 2>/dev/null || sudo chown postgres:postgres "$dir" "$sock" 2>/dev/null || true
  # postgres must be able to reach the folder: open the path's search bits.
  p="$dir"; while [ "$p" != / ]; do chmod o+x "$p" 2>/dev/null || true; p=$(dirname "$p"); done
  if [ ! -s "$data/PG_VERSION" ]; then
    mkdir -p "$data"; chown postgres:postgres "$data" 2>/dev/null || sudo chown postgres:postgres "$data"
    as_pg "$pgbin/initdb" -D "$data" -U postgres -A peer -E UTF8 --locale=C.UTF-8 >"$dir/initdb.log" 2>&1 \
      || { echo "localdb: initdb failed, see $dir/initdb.log" >&2; exit 1; }
    cat >>"$data/postgresql.conf" <<CONF
listen_addresses = ''
unix_socket_directories = '$sock'
port = 5432
fsync = on
shared_buffers = 256MB
max_connections = 100
CONF
  fi
  me=$(id -un)
  as_pg tee "$data/pg_hba.conf" >/dev/null <<HBA
# written by scripts/localdb.sh on every start
# TYPE  DATABASE  USER      METHOD
local   all       postgres  peer map=owner
local   all       all       scram-sha-256
${RESIL_LOCALDB_CLIENTS:+host    all       all       $RESIL_LOCALDB_CLIENTS  scram-sha-256}
HBA
  as_pg tee "$data/pg_ident.conf" >/dev/null <<IDENT
# MAP   SYSTEM-USER  PG-USER
owner   postgres     postgres
owner   $me          postgres
IDENT
  if ! as_pg "$pgbin/pg_ctl" -D "$data" status >/dev/null 2>&1; then
    as_pg "$pgbin/pg_ctl" -D "$data" -l "$dir/postgres.log" -w -t 60 \
      ${RESIL_LOCALDB_LISTEN:+-o "-c listen_addresses=$RESIL_LOCALDB_LISTEN"} start >/dev/null \
      || { echo "localdb: postgres did not start, see $dir/postgres.log" >&2; exit 1; }
  else
    as_pg "$pgbin/pg_ctl" -D "$data" reload >/dev/null
  fi
  if ! as_pg psql -h "$sock" -U postgres -d postgres -tAc "select 1 from pg_database where datname='resil'" | grep -q 1; then
    as_pg psql -h "$sock" -U postgres -d postgres -qc "create database resil" >/dev/null
  fi
  as_pg psql -h "$sock" -U postgres -d resil -qc "create extension if not exists postgis" >/dev/null
  echo "$conninfo"
  ;;
stop)
  if [ -s "$data/PG_VERSION" ]; then as_pg "$pgbin/pg_ctl" -D "$data" -m fast -w stop >/dev/null 2>&1 || true; fi
  ;;
crash)
  if [ -s "$data/PG_VERSION" ]; then as_pg "$pgbin/pg_ctl" -D "$data" -m immediate -w stop >/dev/null 2>&1 || true; fi
  ;;
conninfo)
  echo "$conninfo"
  ;;
*)
  echo "usage: $0 start|stop|crash|conninfo DIR" >&2; exit 2 ;;
esac
