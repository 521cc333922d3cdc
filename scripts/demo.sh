#!/usr/bin/env bash
# The main demo: installs what is missing, builds, and flies the paper's mission 1.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
out="${1:-$root/out/paper_mission1}"
"${SWARM_BUILD_DIR:-$root/build}/sim/swarm_sim" run "$root/missions/paper_mission1.json" --out "$out"
