#!/usr/bin/env bash
# build.sh - configures and builds the project into build/ (Release-like,
# with debug info). Extra arguments go to cmake's configure step (test.sh
# adds -DRESIL_WERROR=ON; cmake keeps options in build/ until changed).
# Build progress goes to stderr, so that the main job's stdout is only its
# summary. build/ is laid out as an installation: build/bin, build/share/resil.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
cmake --build build -j"$(nproc)" >&2
