#!/usr/bin/env bash
# run-default.sh - the main job on a fresh Debian 12 machine: installs what is
# needed, builds, starts the project's local PostgreSQL/PostGIS under var/pg
# and runs the bundled default study. The summary table goes to stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh
exec build/bin/resil run "${@:-studies/default.json}"
