#!/usr/bin/env bash
# The main demo, one command: installs what is missing, builds, starts the mission server and
# five local agent processes, submits the paper's mission 1 over HTTP, prints the UI and API
# addresses, and runs until Ctrl-C; then it stops every process it started (by PID).
# docs/server.md "The demo".
#
#   scripts/demo.sh [options]
#     -p PORT     HTTP port (default 8080; taken: a free one, printed)
#     -d DOMAIN   DDS domain id (default $SWARM_DEMO_DOMAIN or 0)
#     -m FILE     mission to submit (default missions/paper_mission1.json)
#     -n N        agents to start, ids 0 .. N-1 (default 5)
#     -o DIR      data dir, logs (default out/demo)
#     -B          do not run set-up and build (use what is in the build dir)
#     -t SECONDS  stop after this long instead of waiting for Ctrl-C (for scripted runs)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SWARM_BUILD_DIR:-$root/build}"
port=8080
domain="${SWARM_DEMO_DOMAIN:-0}"
mission="$root/missions/paper_mission1.json"
agents=5
out="$root/out/demo"
do_build=1
stop_after=""
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
while getopts ":p:d:m:n:o:t:Bh" opt; do
  case "$opt" in
    p) port="$OPTARG" ;;
    d) domain="$OPTARG" ;;
    m) mission="$OPTARG" ;;
    n) agents="$OPTARG" ;;
    o) out="$OPTARG" ;;
    t) stop_after="$OPTARG" ;;
    B) do_build=0 ;;
    h) usage ;;
    *) echo "demo.sh: bad option -$OPTARG" >&2; usage ;;
  esac
done

mkdir -p "$out"
out="$(cd "$out" && pwd)"
echo "demo: source $root"
echo "demo: build   $build"
echo "demo: data, flight logs and process logs in $out"

if ((do_build)); then
  bash "$root/scripts/setup.sh" build
  SWARM_BUILD_DIR="$build" bash "$root/scripts/build.sh"
fi
server_bin="$build/mission_server/swarm_server"
agent_bin="$build/agent/swarm_agent"
for b in "$server_bin" "$agent_bin"; do
  [[ -x "$b" ]] || { echo "demo.sh: $b not found (build first, or set SWARM_BUILD_DIR)" >&2; exit 2; }
done
command -v curl >/dev/null || { echo "demo.sh: needs curl" >&2; exit 2; }

pids=()
cleanup() {
  trap - EXIT INT TERM
  if ((${#pids[@]})); then
    echo
    echo "demo: stopping ${#pids[@]} processes (${pids[*]})"
    kill -TERM "${pids[@]}" 2>/dev/null || true
    for _ in $(seq 50); do
      alive=0
      for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
      ((alive)) || break
      sleep 0.1
    done
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && kill -KILL "$p" 2>/dev/null; done
    wait 2>/dev/null || true
  fi
  echo "demo: stopped; data and logs in $out"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The port: the one asked for if it is free, else any free one (the server reports it).
if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
  echo "demo: port $port is taken; using a free one"
  port=0
fi
rm -f "$out/server.port"
"$server_bin" --bind 127.0.0.1 --port "$port" --port-file "$out/server.port" --data-dir "$out/data" \
  --domain "$domain" >"$out/server.log" 2>&1 &
pids+=($!)
for _ in $(seq 200); do
  [[ -s "$out/server.port" ]] && break
  kill -0 "${pids[0]}" 2>/dev/null || { echo "demo.sh: swarm_server exited:" >&2; tail -n 20 "$out/server.log" >&2; exit 1; }
  sleep 0.05
done
[[ -s "$out/server.port" ]] || { echo "demo.sh: swarm_server did not start; see $out/server.log" >&2; exit 1; }
port="$(cat "$out/server.port")"
base="http://127.0.0.1:$port"
echo "demo: swarm_server pid ${pids[0]} on $base (DDS domain $domain; log $out/server.log)"

for ((id = 0; id < agents; id++)); do
  "$agent_bin" --id "$id" --domain "$domain" >"$out/agent$id.log" 2>&1 &
  pids+=($!)
done
echo "demo: $agents agents, ids 0..$((agents - 1)), pids ${pids[*]:1} (logs $out/agentN.log)"

# Wait until the server sees every agent alive.
for _ in $(seq 150); do
  alive="$(curl -sS "$base/api/v1/health" 2>/dev/null | sed -n 's/.*"alive":\([0-9]*\).*/\1/p')"
  [[ -n "$alive" && "$alive" -ge "$agents" ]] && break
  sleep 0.2
done
echo "demo: agents alive: ${alive:-0} of $agents"

reply="$(curl -sS -X POST "$base/api/v1/missions" -H 'Content-Type: application/json' --data-binary @"$mission")"
id="$(printf '%s' "$reply" | sed -n 's/.*"id":"\([^"]*\)".*/\1/p')"
if [[ -z "$id" ]]; then
  echo "demo.sh: the server refused $(basename "$mission"): $reply" >&2
  exit 1
fi
cat <<EOF
demo: submitted $(basename "$mission") as mission $id: $reply

  UI         $base/
  API        $base/api/v1            (docs/api.md)
  mission    $base/api/v1/missions/$id
  telemetry  curl -N $base/api/v1/missions/$id/telemetry
  flight log $base/api/v1/missions/$id/log   (?format=csv or ?format=mcap)
  agents     $base/api/v1/agents
  metrics    $base/metrics

  another:   curl -X POST -H 'Content-Type: application/json' --data-binary @missions/paper_mission2.json $base/api/v1/missions

demo: running; Ctrl-C stops the server and the agents
EOF

start=$SECONDS
last_status=""
while :; do
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || { echo "demo: process $p exited; see the logs in $out" >&2; exit 1; }
  done
  status="$(curl -sS "$base/api/v1/missions/$id" 2>/dev/null | sed -n 's/^{.*"status":"\([a-z]*\)".*/\1/p' | head -n 1)"
  if [[ -n "$status" && "$status" != "$last_status" ]]; then
    echo "demo: mission $id is $status"
    last_status="$status"
  fi
  if [[ -n "$stop_after" ]] && ((SECONDS - start >= stop_after)); then exit 0; fi
  sleep 1
done
