#!/usr/bin/env bash
# Set-up for the browser UI and its tests (docs/ui.md): Debian's Chromium and ChromeDriver
# (the browser tests drive /usr/bin/chromium with playwright-core; no browser download), and
# the UI's npm packages (`npm ci` in web/, from package-lock.json). Idempotent: apt-get runs
# only when /usr/bin/chromium is missing, `npm ci` only when web/node_modules is older than
# web/package-lock.json. Called by scripts/setup.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [[ -x /usr/bin/chromium ]]; then
  echo "setup_web: chromium present"
else
  echo "setup_web: installing chromium chromium-driver"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  if ! $SUDO apt-get install -y -q --no-install-recommends chromium chromium-driver; then
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends chromium chromium-driver
  fi
fi

if ! command -v npm >/dev/null 2>&1; then
  echo "setup_web: npm not found; install Node.js 20+ and npm to build the UI (docs/ui.md)" >&2
  exit 1
fi
web="$root/web"
stamp="$web/node_modules/.package-lock.json"
if [[ -f "$stamp" && ! "$web/package-lock.json" -nt "$stamp" ]]; then
  echo "setup_web: web/node_modules up to date"
else
  echo "setup_web: npm ci in web/"
  (cd "$web" && npm ci --no-audit --no-fund)
fi
