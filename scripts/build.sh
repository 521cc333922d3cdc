#!/usr/bin/env bash
# Configures and builds the project into build/ (or $SWARM_BUILD_DIR). Extra arguments go to
# CMake's configure step.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SWARM_BUILD_DIR:-$root/build}"
jobs="${SWARM_JOBS:-$(nproc)}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
cmake --build "$build" -j "$jobs"
