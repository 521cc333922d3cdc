#!/usr/bin/env bash
# The main demo, one command: installs what is missing, builds, starts the mission server and
# the agents, then keeps the swarm flying until Ctrl-C: it submits the missions of its cycle
# over HTTP one after the other (the paper's missions 1-3 and a formation change, by default),
# each when the previous one has ended, and prints the UI and API addresses; on Ctrl-C it
# stops every process it started (by PID). docs/server.md "The demo".
#
#   scripts/demo.sh [options]
#     -p PORT     HTTP port (default 8080; taken, or 0: a free one, printed)
#     -d DOMAIN   DDS domain id (default $SWARM_DEMO_DOMAIN or 0)
#     -m FILE     a mission of the cycle (repeat -m for several; default: missions/paper_mission1,
#                 2, 3 and formation_change up to 10 agents, a grid of all the agents above)
#     -n N        agents to start, ids 0 .. N-1 (default 5)
#     -k K        agents per process (default 1 up to 10 agents, 50 above: agent hosts)
#     -c COUNT    stop after COUNT missions have ended (default 0: cycle until Ctrl-C or -t)
#     -o DIR      data dir, logs (default out/demo)
#     -B          do not run set-up and build (use what is in the build dir)
#     -t SECONDS  stop after this long instead of waiting for Ctrl-C (for scripted runs)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SWARM_BUILD_DIR:-$root/build}"
port=8080
domain="${SWARM_DEMO_DOMAIN:-0}"
missions=()
agents=5
per_process=""
max_missions=0
out="$root/out/demo"
do_build=1
stop_after=""
usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
while getopts ":p:d:m:n:k:c:o:t:Bh" opt; do
  case "$opt" in
    p) port="$OPTARG" ;;
    d) domain="$OPTARG" ;;
    m) missions+=("$OPTARG") ;;
    n) agents="$OPTARG" ;;
    k) per_process="$OPTARG" ;;
    c) max_missions="$OPTARG" ;;
    o) out="$OPTARG" ;;
    t) stop_after="$OPTARG" ;;
    B) do_build=0 ;;
    h) usage ;;
    *) echo "demo.sh: bad option -$OPTARG" >&2; usage ;;
  esac
done

for v in agents max_missions port domain; do
  [[ "${!v}" =~ ^[0-9]+$ ]] || { echo "demo.sh: $v must be a whole number, not '${!v}'" >&2; exit 2; }
done
((agents >= 1 && agents <= 1024)) || { echo "demo.sh: -n must be 1 to 1024 agents (the mission limit), not $agents" >&2; exit 2; }
[[ -z "$per_process" ]] && per_process=$((agents <= 10 ? 1 : 50))
[[ "$per_process" =~ ^[1-9][0-9]*$ ]] || { echo "demo.sh: -k must be a positive whole number, not '$per_process'" >&2; exit 2; }
for m in "${missions[@]}"; do
  [[ -r "$m" ]] || { echo "demo.sh: mission file $m not found" >&2; exit 2; }
done

mkdir -p "$out"
out="$(cd "$out" && pwd)"
echo "demo: source $root"
echo "demo: build   $build"
echo "demo: data, flight logs and process logs in $out"

# The cycle.
if ((${#missions[@]} == 0)); then
  if ((agents < 3)); then
    echo "demo.sh: the default missions need at least 3 agents (-n 3), or give a mission with -m" >&2
    exit 2
  elif ((agents <= 10)); then
    missions=("$root/missions/paper_mission1.json" "$root/missions/paper_mission2.json")
    if ((agents >= 5)); then
      missions+=("$root/missions/paper_mission3.json" "$root/missions/formation_change.json")
    fi
  else
    # Every agent in a grid on the paper's spiral: missions/grid_200.json with N - 1 followers.
    missions=("$out/grid_$agents.json")
    cat >"${missions[0]}" <<EOF
{
  "version": 1,
  "name": "grid-$agents",
  "description": "scripts/demo.sh: $agents quadrotors on the spiral of paper mission 1, the leader (id 0) and $((agents - 1)) followers in a grid preset 1.5 m apart, offsets in the frame of the reference trajectory (missions/grid_200.json with $((agents - 1)) followers).",
  "duration_s": 30,
  "steady_from_s": 15,
  "leader": { "id": 0, "start_m": [0, 0, 0] },
  "trajectory": { "type": "spiral", "center_m": [0, 0, 0], "radius_m": 3, "angular_rate_rad_s": 1, "climb_rate_m_s": 0.25 },
  "formation": { "law": "ismc", "frame": "reference", "preset": "grid", "spacing_m": 1.5, "count": $((agents - 1)) },
  "controller": { "type": "ntstsmc", "switching": "sat", "gains": "tuned", "gain_scale": 1 },
  "wind": { "model": "drag", "amplitude_m_s": 0.5, "frequency_rad_s": 0.1, "phase_rad": -3.141592653589793 },
  "on_leader_loss": "hover"
}
EOF
  fi
fi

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

# shellcheck source=scripts/lib/processes.sh
source "$root/scripts/lib/processes.sh"
pids=()
cleanup() {
  trap - EXIT INT TERM
  if ((${#pids[@]})); then
    echo
    echo "demo: stopping ${#pids[@]} processes (${pids[*]})"
    stop_pids 50 "${pids[@]}"
  fi
  echo "demo: stopped; data and logs in $out"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The port: the one asked for if it is free, else any free one (the server reports it).
if ((port != 0)) && (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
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

# One process per agent (--id N), or hosts of up to per_process agents (--ids first-last).
for ((first = 0; first < agents; first += per_process)); do
  last=$((first + per_process - 1 < agents - 1 ? first + per_process - 1 : agents - 1))
  if ((first == last)); then
    "$agent_bin" --id "$first" --domain "$domain" --ros2 >"$out/agent$first.log" 2>&1 &
  else
    "$agent_bin" --ids "$first-$last" --domain "$domain" --ros2 >"$out/agent$first-$last.log" 2>&1 &
  fi
  pids+=($!)
done
echo "demo: $agents agents, ids 0..$((agents - 1)), in $((${#pids[@]} - 1)) processes of up to $per_process (logs $out/agent*.log); ROS 2 topics on (docs/ros2.md): ROS_DOMAIN_ID=$domain ros2 topic list"

# Wait until the server sees every agent alive.
alive=0
for _ in $(seq 150); do
  alive="$(curl -sS "$base/api/v1/health" 2>/dev/null | sed -n 's/.*"alive":\([0-9]*\).*/\1/p')"
  [[ -n "$alive" && "$alive" -ge "$agents" ]] && break
  sleep 0.2
done
echo "demo: agents alive: ${alive:-0} of $agents"

cycle=""
for m in "${missions[@]}"; do cycle+=" $(basename "$m")"; done
cat <<EOF
demo: the cycle:$cycle (each when the previous one has ended)

  UI         $base/
  API        $base/api/v1            (docs/api.md)
  missions   $base/api/v1/missions
  telemetry  curl -N $base/api/v1/telemetry
  agents     $base/api/v1/agents
  metrics    $base/metrics

demo: running; Ctrl-C stops the server and the agents
EOF

# Submits mission file $1; sets id (exits if the server refuses it).
submit() {
  local reply
  reply="$(curl -sS -X POST "$base/api/v1/missions" -H 'Content-Type: application/json' --data-binary @"$1")"
  id="$(printf '%s' "$reply" | sed -n 's/.*"id":"\([^"]*\)".*/\1/p')"
  if [[ -z "$id" ]]; then
    echo "demo.sh: the server refused $(basename "$1"): $reply" >&2
    exit 1
  fi
  echo "demo: submitted $(basename "$1") as mission $id (flight log $base/api/v1/missions/$id/log)"
}

start=$SECONDS
ended=0
next=0
id=""
last_status=""
while :; do
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || { echo "demo: process $p exited; see the logs in $out" >&2; exit 1; }
  done
  if [[ -z "$id" ]]; then
    submit "${missions[next]}"
    next=$(((next + 1) % ${#missions[@]}))
    last_status=""
  fi
  status="$(curl -sS "$base/api/v1/missions/$id" 2>/dev/null | sed -n 's/^{.*"status":"\([a-z]*\)".*/\1/p' | head -n 1)"
  if [[ -n "$status" && "$status" != "$last_status" ]]; then
    echo "demo: mission $id is $status"
    last_status="$status"
  fi
  case "$status" in
    completed | aborted | failed)
      ended=$((ended + 1))
      id=""
      if ((max_missions > 0 && ended >= max_missions)); then
        echo "demo: $ended missions flown"
        exit 0
      fi
      ;;
  esac
  if [[ -n "$stop_after" ]] && ((SECONDS - start >= stop_after)); then exit 0; fi
  sleep 1
done
