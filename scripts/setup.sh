#!/usr/bin/env bash
# Installs what the project needs on Debian 12, from Debian's archive and the npm registry.
# Idempotent: apt-get runs only when a package is missing, `npm ci` only when
# web/node_modules is older than web/package-lock.json (scripts/setup_web.sh).
#
#   scripts/setup.sh          everything: building, the demo and every test (scripts/test.sh)
#   scripts/setup.sh build    only what building needs (the image's build stage, scripts/demo.sh)
#
# Node.js: Debian 12's nodejs (18.20) and npm (9.2) are enough for the UI's toolchain
# (web/package.json "engines"). A newer Node.js already on the machine is used as it is.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
what="${1:-test}"
case "$what" in
  build|test) ;;
  *) echo "setup: unknown set '$what' (expected 'build' or 'test')" >&2; exit 2 ;;
esac

# Building: compilers, libraries, code generators, and the UI's Node.js toolchain. The default
# build also builds the tests and benchmarks, so their frameworks are here too.
BUILD_PACKAGES=(
  build-essential cmake ninja-build pkg-config git curl ca-certificates
  libeigen3-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libspdlog-dev libfmt-dev
  libprotobuf-dev protobuf-compiler
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libcpp-httplib-dev libssl-dev libsqlite3-dev
)
# Testing on top of that: the browser tests (Debian's Chromium driven by playwright-core), the
# fuzzers (clang with libFuzzer), the multi-host and fault tests (namespaces, ethtool), the
# security tests (openssl), the container checks (docker-compose parses the compose files).
TEST_PACKAGES=(
  chromium chromium-driver
  clang libclang-rt-14-dev
  clang-format  # scripts/format.sh --check
  sqlite3 iproute2 iputils-ping procps jq docker-compose openssl
  ethtool  # offloads off on the fault tests' namespace links (tests/faults)
  faketime  # libfaketime: agents with clock offsets (tests/faults/test_clock_offsets.cpp)
)

PACKAGES=("${BUILD_PACKAGES[@]}")
[[ "$what" == test ]] && PACKAGES+=("${TEST_PACKAGES[@]}")

# Node.js and npm: Debian's, unless a Node.js is already installed (for example a newer one
# from another archive, which bundles its own npm; Debian's npm would conflict with it).
if ! command -v node >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
elif ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all Debian packages present ($what)"
fi

# The browser UI's npm packages (web/).
bash "$here/setup_web.sh"
