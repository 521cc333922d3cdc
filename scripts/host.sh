#!/usr/bin/env bash
# Runs one part of a multi-host swarm on this host, without containers (docs/deployment.md).
#   scripts/host.sh discovery [PORT]           Fast DDS Discovery Server (default port 11811)
#   scripts/host.sh server                     swarm_server on 0.0.0.0:${SWARM_PORT:-8080}
#   scripts/host.sh agent ID                   one swarm_agent
# Environment: SWARM_DISCOVERY=HOST:PORT (the discovery server; unset: multicast discovery),
# SWARM_DOMAIN (default 0), SWARM_SERVER_TOKEN (required by `server`: it binds to all
# interfaces), SWARM_BUILD_DIR (default build/). Every participant uses the UDP-only profile,
# since shared memory does not cross hosts. Clocks must be synchronised (chrony).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SWARM_BUILD_DIR:-$root/build}"
domain="${SWARM_DOMAIN:-0}"
profile="$root/dds/profiles/udp_only.xml"
ds=()
if [[ -n "${SWARM_DISCOVERY:-}" ]]; then ds=(--discovery-server "$SWARM_DISCOVERY"); fi

case "${1:-}" in
  discovery)
    exec fast-discovery-server -i 0 -l 0.0.0.0 -p "${2:-11811}" -x "swarm_ds@$root/dds/profiles/discovery_server.xml" ;;
  server)
    : "${SWARM_SERVER_TOKEN:?set SWARM_SERVER_TOKEN: the server listens on every interface}"
    exec "$build/mission_server/swarm_server" --bind 0.0.0.0 --port "${SWARM_PORT:-8080}" \
      --domain "$domain" --profile "$profile" "${ds[@]}" --data-dir "${SWARM_DATA_DIR:-$root/data}" ;;
  agent)
    id="${2:?usage: scripts/host.sh agent ID}"
    exec "$build/agent/swarm_agent" --id "$id" --domain "$domain" --profile "$profile" "${ds[@]}" ;;
  *)
    sed -n '2,10p' "$0" >&2
    exit 2 ;;
esac
