#!/usr/bin/env bash
# Starts a leader and its followers as separate swarm_agent processes on this machine,
# publishes the mission (swarm_ctl mission), and stops every process it started, by PID, on
# exit, Ctrl-C or SIGTERM. docs/agents.md "Local launcher".
#
#   scripts/launch_local.sh [options] [-- extra swarm_agent flags]
#     -m FILE     mission JSON (default missions/paper_mission1.json)
#     -n N        followers to start (default: every slot of the mission, in slot order)
#     -d DOMAIN   DDS domain id (default 0)
#     -r HZ       state publish rate (default 100)
#     -p FILE     Fast DDS XML profile for every process (e.g. dds/profiles/udp_only.xml)
#     -s HOST:PORT  use a Fast DDS Discovery Server (start one with: fastdds discovery -i 0 -l HOST -p PORT)
#     -S PKI_DIR  DDS Security with this PKI (scripts/make_pki.sh; agents as agent<id>, swarm_ctl as ctl)
#     -b DIR      build directory with agent/swarm_agent and agent/swarm_ctl (default: build)
#     -l DIR      log directory (default: a new /tmp/swarm-launch.XXXXXX)
#     -t SECONDS  stop after this long (default: the mission duration + 3 s; 0 = until Ctrl-C)
#     -P PRIO     agents run under SCHED_FIFO at PRIO (default 10, with a CPU watchdog; 0 = off)
#     -N NICE     agents' niceness (default 0)
#     -k          lockstep: run the swarm on swarm_ctl clock instead of real time
#     -w          print the agents' health (swarm_ctl watch) while running
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mission="$here/missions/paper_mission1.json"
followers=""
domain=0
rate=100
profile=""
dserver=""
pki=""
build="$here/build"
logdir=""
duration=""
lockstep=0
watch=0
rt_prio=10
nice_value=0
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 2; }
while getopts ":m:n:d:r:p:s:S:b:l:t:P:N:kwh" opt; do
  case "$opt" in
    m) mission="$OPTARG" ;;
    n) followers="$OPTARG" ;;
    d) domain="$OPTARG" ;;
    r) rate="$OPTARG" ;;
    p) profile="$OPTARG" ;;
    s) dserver="$OPTARG" ;;
    S) pki="$OPTARG" ;;
    b) build="$OPTARG" ;;
    l) logdir="$OPTARG" ;;
    t) duration="$OPTARG" ;;
    P) rt_prio="$OPTARG" ;;
    N) nice_value="$OPTARG" ;;
    k) lockstep=1 ;;
    w) watch=1 ;;
    h) usage ;;
    *) echo "launch_local.sh: bad option -$OPTARG" >&2; usage ;;
  esac
done
shift $((OPTIND - 1))
[[ "${1:-}" == "--" ]] && shift
extra=("$@")

agent_bin="$build/agent/swarm_agent"
ctl_bin="$build/agent/swarm_ctl"
for b in "$agent_bin" "$ctl_bin"; do
  [[ -x "$b" ]] || { echo "launch_local.sh: $b not found (build it, or pass -b BUILD_DIR)" >&2; exit 2; }
done

# Leader id, then slot ids in slot order; also validates the mission file.
read -r -a ids <<< "$("$ctl_bin" ids "$mission")"
mission_duration="$("$ctl_bin" ids "$mission" --duration)"
if [[ -n "$followers" ]]; then
  if (( followers + 1 > ${#ids[@]} )); then
    echo "launch_local.sh: the mission has only $(( ${#ids[@]} - 1 )) slots" >&2; exit 2
  fi
  ids=("${ids[@]:0:$((followers + 1))}")
fi
[[ -n "$logdir" ]] || logdir="$(mktemp -d /tmp/swarm-launch.XXXXXX)"
mkdir -p "$logdir"

common=(--domain "$domain")
[[ -n "$profile" ]] && common+=(--profile "$profile")
[[ -n "$dserver" ]] && common+=(--discovery-server "$dserver")
[[ -n "$pki" ]] && common+=(--security-dir "$pki")

# shellcheck source=scripts/lib/processes.sh
source "$here/scripts/lib/processes.sh"
pids=()
cleanup() {
  trap - EXIT INT TERM
  if ((${#pids[@]})); then
    stop_pids 30 "${pids[@]}"
  fi
  echo "stopped; logs, records (agentN.csv) and stats (agentN.json) in $logdir"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

mode=realtime
((lockstep)) && mode=lockstep
for id in "${ids[@]}"; do
  "$agent_bin" --id "$id" "${common[@]}" --rate-hz "$rate" --mode "$mode" --rt-priority "$rt_prio" --nice "$nice_value" \
    --record "$logdir/agent$id.csv" --stats "$logdir/agent$id.json" "${extra[@]}" \
    > "$logdir/agent$id.log" 2>&1 &
  pids+=($!)
  echo "agent $id: pid $! (log $logdir/agent$id.log)"
done
start_in=2
"$ctl_bin" mission "$mission" "${common[@]}" --start-in "$start_in" > "$logdir/ctl_mission.log" 2>&1 &
pids+=($!)
echo "mission $(basename "$mission") on domain $domain, $mode, ${#ids[@]} agents; logs in $logdir"
if ((watch)); then
  "$ctl_bin" watch "${common[@]}" &
  pids+=($!)
fi

if ((lockstep)); then
  "$ctl_bin" clock "${common[@]}" --period-steps "$(( 1000 / rate ))" 2>&1 | tee "$logdir/ctl_clock.log"
  exit "${PIPESTATUS[0]}"
fi
[[ -n "$duration" ]] || duration="$(awk -v d="$mission_duration" -v s="$start_in" 'BEGIN { print d + s + 1 }')"
if [[ "$duration" == "0" ]]; then
  echo "running until Ctrl-C"
  wait "${pids[0]}" || true
else
  sleep "$duration" &
  wait $! || true
fi
