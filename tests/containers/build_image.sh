#!/usr/bin/env bash
# ctest containers_image: prepares the container engine and builds quadswarm:latest once per
# test run (scripts/containers.sh build); prints the build time and the image sizes.
# Exit 77 (skipped) when no Docker engine answers and podman cannot be set up (not root).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if ! { command -v docker >/dev/null && timeout 20 docker info >/dev/null 2>&1; } \
   && [[ $(id -u) -ne 0 ]] && ! command -v podman >/dev/null; then
  echo "containers: skipped (no Docker engine, and podman is not installed and cannot be without root)"
  exit 77
fi
bash "$root/scripts/containers.sh" build
bash "$root/scripts/containers.sh" sizes
