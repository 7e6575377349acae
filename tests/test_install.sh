#!/usr/bin/env bash
# test_install.sh BUILD_DIR SOURCE_DIR - an installation works on its own.
#
# Installs BUILD_DIR with `cmake --install` into a temporary prefix, then,
# from an unrelated folder, with no RESIL_* variable pointing anywhere and
# (where this machine allows a private mount namespace) the source and
# build trees hidden under empty tmpfs mounts, runs the installed
#
#     PREFIX/bin/resil run --data FRESH PREFIX/share/resil/studies/tiny.json
#
# which must find PREFIX/share/resil/localdb.sh by itself, start a cluster
# there, and print exactly what the build tree's resil prints for the same
# study on a fresh database of the test cluster ($RESIL_TEST_DB). A study
# path that does not exist, relative to that folder, must fail with exit 1
# and name the path.
set -euo pipefail

build=$(cd "${1:?usage: test_install.sh BUILD_DIR SOURCE_DIR}" && pwd)
src=$(cd "${2:?usage: test_install.sh BUILD_DIR SOURCE_DIR}" && pwd)
: "${RESIL_TEST_DB:?RESIL_TEST_DB is not set: run the suite through scripts/test.sh}"

fail() { echo "test_install: FAIL: $*" >&2; exit 1; }

tmp=$(mktemp -d /tmp/resil-install.XXXXXX)
chmod 755 "$tmp"
prefix=$tmp/prefix
refdb=resil_install_ref_$$
cleanup() {
  if [ -x "$prefix/share/resil/localdb.sh" ]; then bash "$prefix/share/resil/localdb.sh" stop "$tmp/pg" || true; fi
  psql "$RESIL_TEST_DB" -qXc "DROP DATABASE IF EXISTS $refdb WITH (FORCE)" >/dev/null 2>&1 || true
  rm -rf "$tmp"
}
trap cleanup EXIT

# ---- the installation has what it needs ----------------------------------
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" || { cat "$tmp/install.log" >&2; fail "cmake --install"; }
for f in bin/resil bin/resil-broker bin/resil-worker bin/resil-collector; do
  [ -x "$prefix/$f" ] || fail "$f is not installed"
done
for f in share/resil/localdb.sh share/resil/studies/default.json share/resil/studies/tiny.json; do
  [ -s "$prefix/$f" ] || fail "$f is not installed"
done

# ---- what the build tree prints, on a fresh database ---------------------
psql "$RESIL_TEST_DB" -qXc "DROP DATABASE IF EXISTS $refdb" >/dev/null
psql "$RESIL_TEST_DB" -qXc "CREATE DATABASE $refdb" >/dev/null
psql "$RESIL_TEST_DB dbname=$refdb" -qXc "CREATE EXTENSION postgis" >/dev/null
timeout 300 "$build/bin/resil" run --db "$RESIL_TEST_DB dbname=$refdb" --workers 2 --quiet \
  "$src/studies/tiny.json" >"$tmp/ref.txt" 2>"$tmp/ref.log" \
  || { cat "$tmp/ref.log" >&2; fail "the build tree's resil run failed"; }
head -1 "$tmp/ref.txt" | grep -q '^study tiny-' || fail "the build tree's summary does not start with the study line"

# ---- the installation, away from the trees --------------------------------
mkdir -p "$tmp/elsewhere"
# Every folder that could stand in for the installation: the source tree,
# the build tree when it is outside it.
hide=("$src")
case "$build/" in "$src/"*) ;; *) hide+=("$build") ;; esac
run_installed() {
  # $1: 1 to hide the trees; the rest: resil's arguments.
  local h=$1; shift
  # timeout: a resil that cannot reach its database waits for its workers'
  # retries; the test should fail well before ctest's limit instead.
  local envs=(timeout 300 env -u RESIL_SOURCE_DIR -u RESIL_LOCALDB -u RESIL_DATA -u RESIL_BIN_DIR -u RESIL_TEST_DB
              PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin)
  if [ "$h" = 1 ]; then
    # The tmpfs mounts live in a namespace of their own: nothing outside it
    # (the test cluster, other tests) stops seeing the trees.
    unshare --mount --propagation private -- bash -c '
      set -e; tmp=$1; shift; n=$1; shift
      for ((i = 0; i < n; i++)); do mount -t tmpfs -o ro,size=64k resil-hidden "$1"; shift; done
      cd "$tmp/elsewhere"; exec "$@"' _ "$tmp" "${#hide[@]}" "${hide[@]}" "${envs[@]}" "$prefix/bin/resil" "$@"
  else
    (cd "$tmp/elsewhere" && exec "${envs[@]}" "$prefix/bin/resil" "$@")
  fi
}
hidden=0
if unshare --mount --propagation private -- bash -c 'mount -t tmpfs -o size=64k resil-probe "$1"' _ "$tmp/elsewhere" 2>/dev/null; then
  hidden=1
else
  echo "test_install: note: no private mount namespace here (needs root or CAP_SYS_ADMIN):" \
       "the trees are only off every path, not hidden" >&2
fi

# A missing study, relative to the folder it runs from, fails clearly.
set +e
run_installed "$hidden" run --data "$tmp/pg" --quiet studies/tiny.json >"$tmp/missing.out" 2>"$tmp/missing.err"
rc=$?
set -e
[ $rc -eq 1 ] || { cat "$tmp/missing.err" >&2; fail "a missing study exits $rc, not 1"; }
grep -q "studies/tiny.json" "$tmp/missing.err" || { cat "$tmp/missing.err" >&2; fail "the message does not name the study path"; }
[ ! -s "$tmp/missing.out" ] || fail "a missing study printed on stdout"
[ ! -e "$tmp/pg" ] || fail "a missing study started a database"

run_installed "$hidden" run --data "$tmp/pg" --workers 2 --quiet "$prefix/share/resil/studies/tiny.json" \
  >"$tmp/out.txt" 2>"$tmp/out.log" || { cat "$tmp/out.log" >&2; fail "the installed resil run failed"; }
[ -s "$tmp/pg/data/PG_VERSION" ] || fail "the installed resil did not make its cluster under --data"
cmp "$tmp/ref.txt" "$tmp/out.txt" || { diff "$tmp/ref.txt" "$tmp/out.txt" | head -20 >&2; fail "the installed resil prints another summary"; }
echo "test_install: ok ($(wc -l <"$tmp/out.txt") summary lines, trees hidden: $([ $hidden = 1 ] && echo yes || echo no))"
