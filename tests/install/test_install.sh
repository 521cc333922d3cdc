#!/usr/bin/env bash
# `cmake --install` into a temporary prefix: the binaries, profiles, missions, schema and UI
# land where docs/deployment.md says, and the installed swarm_server finds the installed UI
# by default (no --web-dir) and serves it.
#   tests/install/test_install.sh BUILD_DIR
set -euo pipefail
build="${1:?usage: test_install.sh BUILD_DIR}"
prefix="$(mktemp -d)"
pid=""
cleanup() {
  if [[ -n $pid ]]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$prefix"
}
trap cleanup EXIT
fail() { echo "install: FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" >"$prefix/install.log"
for f in bin/swarm_sim bin/swarm_agent bin/swarm_ctl bin/swarm_server share/quadswarm/mission.schema.json share/quadswarm/openapi.json \
  share/quadswarm/profiles/udp_only.xml share/quadswarm/missions/paper_mission1.json; do
  [[ -e "$prefix/$f" ]] || fail "$f not installed"
done
echo "install: binaries, profiles, missions and schema in place"
[[ -f "$prefix/share/quadswarm/web/index.html" ]] || { echo "install: the UI was not built (no npm); skipped"; exit 77; }

"$prefix/bin/swarm_server" --port 0 --port-file "$prefix/port" --data-dir "$prefix/data" --no-dds \
  >"$prefix/server.log" 2>&1 &
pid=$!
for _ in $(seq 1 100); do [[ -s "$prefix/port" ]] && break; sleep 0.1; done
[[ -s "$prefix/port" ]] || fail "the installed server did not start: $(cat "$prefix/server.log")"
grep -q "web $prefix/share/quadswarm/web" "$prefix/server.log" || fail "the server did not pick the installed UI: $(head -3 "$prefix/server.log")"
page=$(curl -fsS "http://127.0.0.1:$(cat "$prefix/port")/")
diff <(echo "$page") "$prefix/share/quadswarm/web/index.html" >/dev/null || fail "GET / is not the installed index.html"
ref=$(curl -fsS "http://127.0.0.1:$(cat "$prefix/port")/reference/")
diff <(echo "$ref") "$prefix/share/quadswarm/web/reference/index.html" >/dev/null ||
  fail "GET /reference/ is not the installed reference/index.html"
curl -fsS "http://127.0.0.1:$(cat "$prefix/port")/reference/swagger-ui-bundle.js" -o /dev/null ||
  fail "GET /reference/swagger-ui-bundle.js failed"
echo "install: the installed server serves the installed UI at / and the API reference at /reference/"
