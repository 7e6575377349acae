#!/usr/bin/env bash
# build.sh - configures and builds the project into build/ (Release-like,
# with debug info). Extra arguments go to cmake's configure step. Build
# progress goes to stderr, so that the main job's stdout is only its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
cmake --build build -j"$(nproc)" >&2
