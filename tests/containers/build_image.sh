#!/usr/bin/env bash
# ctest containers_image (`build`: quadswarm:latest, once per test run, then the image sizes)
# and containers_fresh_debian_unit (`fresh-test`: the Dockerfile's test stage, set-up and unit
# tests on a clean Debian 12), through scripts/containers.sh.
# Exit 77 (skipped) when no Docker engine answers and podman cannot be set up (not root).
#   tests/containers/build_image.sh build|fresh-test
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
what="${1:?usage: build_image.sh build|fresh-test}"
bash "$root/scripts/containers.sh" possible || exit $?
t0=$SECONDS
bash "$root/scripts/containers.sh" "$what"
echo "containers: $what took $((SECONDS - t0)) s"
bash "$root/scripts/containers.sh" sizes
