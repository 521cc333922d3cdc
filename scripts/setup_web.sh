#!/usr/bin/env bash
# The browser UI's npm packages (docs/ui.md): `npm ci` in web/, from package-lock.json, when
# web/node_modules is missing or older than the lock file. Checks first that Node.js is new
# enough for the UI's toolchain (web/package.json "engines": Debian 12's 18.20 is). Called by
# scripts/setup.sh, which installs Node.js, npm and, for the tests, Debian's Chromium.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
web="$root/web"
min_major=18
min_minor=19

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "setup_web: node and npm not found; scripts/setup.sh installs Debian's (apt-get install nodejs npm)" >&2
  exit 1
fi
version="$(node --version)"            # v18.20.4
IFS=. read -r major minor _ <<<"${version#v}"
if ((major < min_major || (major == min_major && minor < min_minor))); then
  echo "setup_web: Node.js $version is too old for the UI's toolchain (needs $min_major.$min_minor or newer)" >&2
  exit 1
fi

stamp="$web/node_modules/.package-lock.json"
if [[ -f "$stamp" && ! "$web/package-lock.json" -nt "$stamp" ]]; then
  echo "setup_web: web/node_modules up to date (Node.js $version)"
else
  echo "setup_web: npm ci in web/ (Node.js $version, npm $(npm --version))"
  # No update check: it runs on in the background and writes into ~/.npm after npm exits.
  (cd "$web" && npm ci --no-audit --no-fund --no-update-notifier)
fi
