#!/usr/bin/env bash
# findings.sh - regenerates docs/findings.md: installs what is needed,
# builds, runs studies/paper.json (the paper's experiment set on the bundled
# city) on the project's local PostgreSQL/PostGIS under var/pg (a study
# already stored and finalized there is not run again), and writes the
# findings `resil findings` draws from it. Arguments go to `resil run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh
build/bin/resil run "$@" studies/paper.json >/dev/null
build/bin/resil findings studies/paper.json >docs/findings.md.tmp
mv docs/findings.md.tmp docs/findings.md
echo "findings.sh: wrote docs/findings.md" >&2
