#!/bin/sh
# entrypoint.sh - the image's entrypoint (compose/Containerfile). A compose
# secret is mounted readable by everyone, and libpq ignores a password file
# others may read; so the file named by RESIL_PGPASS_SECRET is copied to a
# private ~/.pgpass (mode 0600) for PGPASSFILE, then the command runs.
set -e
if [ -n "${RESIL_PGPASS_SECRET:-}" ] && [ -r "$RESIL_PGPASS_SECRET" ]; then
  umask 077
  cp "$RESIL_PGPASS_SECRET" "$HOME/.pgpass"
  PGPASSFILE=$HOME/.pgpass
  export PGPASSFILE
fi
exec "$@"
