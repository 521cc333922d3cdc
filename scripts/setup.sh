#!/usr/bin/env bash
# Installs every Debian 12 package the project needs. Idempotent: packages already present
# are left alone, and apt-get runs only when something is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libspdlog-dev libfmt-dev
  libprotobuf-dev protobuf-compiler
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libcpp-httplib-dev libssl-dev libsqlite3-dev sqlite3
  iproute2 iputils-ping procps curl jq docker-compose openssl
  ethtool  # offloads off on the fault tests' namespace links (tests/faults)
)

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
  echo "setup: all Debian packages present"
fi

# The browser UI: npm packages (web/) and Debian's Chromium for the browser tests.
bash "$(dirname "${BASH_SOURCE[0]}")/setup_web.sh"
