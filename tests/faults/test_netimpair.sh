#!/usr/bin/env bash
# Network impairment faults (issue "Fault tolerance and security", ctest label `faults`):
# the mission server (host 1) and agents 0, 1, 2 (hosts 2-4) in network namespaces, paper
# mission 1 (20 s, steady from 10 s) over UDP (udp_only profile), through swarm_netimpair,
# a user-space switch that applies loss, delay and jitter to every frame on every switch port
# (this kernel has no sch_netem; tests/netimpair/netimpair.cpp). Scenarios:
#   loss10, loss30  10 % / 30 % loss on every port (each direction of every hop) from the start
#   delay20         20 ms +- 5 ms (uniform) on every port, in order
#   partition       clean network; the server's host cut off for 2.5 s (t = 6 s), agent 2's
#                   host for 0.3 s (t = 11 s, shorter than the 0.5 s lease) and for 3 s
#                   (t = 14..17 s); all heal
# Checked: the mission completes; no follower declares a reachable leader lost (partition:
# agent 2 may, its leader really was unreachable); each follower's formation error over
# t = 10..19.5 s, from the agents' own records (swarm_formation_error), within the bound;
# partition: the server marks the cut-off agents lost and sees them again after the heal;
# agent 2 only holds through the short cut and commits the loss in the long one; with
# FAULTS_LOOP_PERIODS=K, every agent's worst loop iteration (its --stats loop_work_max_ms)
# is within K publish periods (every scenario reports it).
# Results go to BUILD_DIR/test-faults-runs/netimpair-SCENARIO.json (docs/reliability.md).
# Everything (processes by PID, namespaces, the work dir) is removed in the EXIT trap.
#   tests/faults/test_netimpair.sh BUILD_DIR SCENARIO [NET]
# Agent flags for every agent: SWARM_FAULTS_AGENT_ARGS (default none: the agents' defaults).
# FAULTS_BOUND_MM: the formation bound checked (default 60 mm).
# FAULTS_LOOP_PERIODS: the bound on every agent's worst loop iteration, in publish periods
# (default none: reported, not checked).
# FAULTS_START_DELAY_S: the server's --start-delay-s (default 5): time for the mission and the
# followers' state readers to be matched before the start.
# FAULTS_KEEP=1 keeps the work dir.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:?usage: test_netimpair.sh BUILD_DIR SCENARIO [NET]}"
scenario="${2:?usage: test_netimpair.sh BUILD_DIR SCENARIO [NET]}"
net="${3:-$((40 + $$ % 150))}"
if [[ $(id -u) -ne 0 ]] || ! ip netns list >/dev/null 2>&1 || ! command -v ethtool >/dev/null; then
  echo "netimpair: skipped (needs root, ip netns and ethtool)"
  exit 77
fi
# shellcheck source=../multihost/netns.sh
source "$root/tests/multihost/netns.sh"

loss=0 delay=0 jitter=0
bound_mm="${FAULTS_BOUND_MM:-60}"
loop_periods="${FAULTS_LOOP_PERIODS:-}"
agent_args=()
case "$scenario" in
  loss10) loss=10 ;;
  loss30) loss=30 ;;
  delay20) delay=20 jitter=5 ;;
  partition) ;;
  *) echo "netimpair: unknown scenario $scenario" >&2; exit 2 ;;
esac
read -r -a agent_args <<<"${SWARM_FAULTS_AGENT_ARGS:-}"

P="sfi$$"
TOKEN="netimpair-test-token"
PROFILE="$root/dds/profiles/udp_only.xml"
DOMAIN=40
work="$(mktemp -d /tmp/swarm-netimpair.XXXXXX)"
out_dir="$build/test-faults-runs"
mkdir -p "$out_dir"
result="$out_dir/netimpair-$scenario.json"
finish() {
  local rc=$?
  netns_stop_all
  if [[ -n $sw_pid ]]; then
    kill -TERM "$sw_pid" 2>/dev/null || true
    wait "$sw_pid" 2>/dev/null || true
  fi
  netns_cleanup
  if ((rc != 0)); then
    echo "--- logs (last lines) ---"
    for f in "$work"/*.log; do echo "== $f"; tail -"${FAULTS_LOG_LINES:-12}" "$f"; done
    grep -h "lost (" "$work"/agent*.log 2>/dev/null | head -20 || true
  fi
  if [[ -n ${FAULTS_KEEP:-} ]]; then echo "netimpair: kept $work"; else rm -rf "$work"; fi
  exit $rc
}
trap finish EXIT
fail() { echo "netimpair: $scenario: FAIL: $*" >&2; exit 1; }

srv_ip=$(netns_ip "$P" "$net" 1)
api="http://$srv_ip:8080/api/v1"
curl_srv() { ip netns exec "$P-h1" curl -fsS --max-time 10 --retry 3 --retry-all-errors "$@"; }

load0=$(cut -d' ' -f1-3 /proc/loadavg)
NETNS_SWITCH=none netns_setup "$P" "$net" 4
printf 'loss_pct %s\ndelay_ms %s\njitter_ms %s\nisolate\n' "$loss" "$delay" "$jitter" >"$work/control"
ip netns exec "$P-sw" "$build/tests/swarm_netimpair" --port sw-h1 --port sw-h2 --port sw-h3 --port sw-h4 \
  --control "$work/control" --stats "$work/switch.json" --seed "$$" --rt-priority 11 >"$work/switch.log" 2>&1 &
sw_pid=$!
control() {  # control "isolate 0" ...: new switch settings (loss/delay stay)
  printf 'loss_pct %s\ndelay_ms %s\njitter_ms %s\n%s\n' "$loss" "$delay" "$jitter" "$1" >"$work/control"
  kill -HUP "$sw_pid"
}

netns_spawn "$P-h1" "$work/server.log" "$build/mission_server/swarm_server" --bind "$srv_ip" --port 8080 --token "$TOKEN" \
  --domain "$DOMAIN" --profile "$PROFILE" --data-dir "$work/data" --agent-timeout-s 1.5 --start-delay-s "${FAULTS_START_DELAY_S:-5}"
srv_pid=${NETNS_PIDS[-1]}
for i in 0 1 2; do
  netns_spawn "$P-h$((i + 2))" "$work/agent$i.log" "$build/agent/swarm_agent" --id "$i" --domain "$DOMAIN" \
    --profile "$PROFILE" --rt-priority 10 --record "$work/agent$i.csv" --stats "$work/agent$i.json" "${agent_args[@]}"
done
alive_ids() { curl_srv "$api/agents" 2>/dev/null | jq -c '[.agents[] | select(.status != "lost") | .id] | sort' 2>/dev/null || echo '[]'; }
deadline=$((SECONDS + 60))
while [[ $(alive_ids) != "[0,1,2]" ]]; do
  kill -0 "$srv_pid" 2>/dev/null || fail "swarm_server exited: $(tail -3 "$work/server.log")"
  ((SECONDS < deadline)) || fail "the server sees $(alive_ids) of [0,1,2]"
  sleep 0.5
done
echo "netimpair: $scenario: switch: $(tail -1 "$work/switch.log"); the server sees agents 0, 1, 2"

jq '.duration_s = 20 | .steady_from_s = 10 | .name = "netimpair" | del(."$schema")' \
  "$root/missions/paper_mission1.json" >"$work/mission.json"
id=$(curl_srv -X POST -H "Authorization: Bearer $TOKEN" -H "Content-Type: application/json" \
  --data @"$work/mission.json" "$api/missions" | jq -r .id)
[[ -n $id && $id != null ]] || fail "submission refused"
mission_time() { curl_srv "$api/missions/$id" | jq -r '.mission_time_s // -99'; }
wait_time() {  # wait_time T: until the server's mission time is >= T
  local until=$((SECONDS + 60))
  while jq -e -n "$(mission_time) < $1" >/dev/null; do
    ((SECONDS < until)) || fail "mission time $1 s never reached: $(curl_srv "$api/missions/$id" | jq -c '.history[-1]')"
    sleep 0.05
  done
}
status_of() { curl_srv "$api/agents" | jq -r ".agents[] | select(.id == $1) | .status"; }
# wait_status ID WANT TIMEOUT_S -> prints seconds it took (fails on timeout)
wait_status() {
  local t0=$EPOCHREALTIME s
  while :; do
    s=$(status_of "$1" || true)
    if [[ $2 == lost && $s == lost ]] || [[ $2 == alive && -n $s && $s != lost ]]; then break; fi
    jq -e -n "$EPOCHREALTIME - $t0 < $3" >/dev/null || fail "agent $1 not $2 within $3 s (status $s)"
    sleep 0.1
  done
  jq -n "$EPOCHREALTIME - $t0"
}

partition_json='null'
if [[ $scenario == partition ]]; then
  wait_time 6
  control "isolate 0"
  echo "netimpair: partition: the server's host cut off at t = 6 s (server --agent-timeout-s 1.5)"
  t_lost=$(wait_status 0 lost 8)
  all_lost=$(curl_srv "$api/agents" | jq -c '[.agents[] | select(.status == "lost") | .id] | sort')
  sleep "$(jq -n "[2.5 - $t_lost, 0] | max")"
  control "isolate"
  srv_back=$(for a in 0 1 2; do wait_status "$a" alive 15; done | jq -s max)
  echo "netimpair: partition: the server marked $all_lost lost after $t_lost s; healed: all alive again after $srv_back s"
  # A cut shorter than the lease (0.5 s): agent 2 holds, and resumes, but loses nothing.
  wait_time 11
  control "isolate 3"
  sleep 0.3
  control "isolate"
  echo "netimpair: partition: agent 2's host cut off for 0.3 s at t = 11 s"
  wait_time 14
  control "isolate 3"
  echo "netimpair: partition: agent 2's host cut off at t = 14 s"
  a2_lost=$(wait_status 2 lost 8)
  a1=$(status_of 1)
  sleep "$(jq -n "[3 - $a2_lost, 0] | max")"
  control "isolate"
  a2_back=$(wait_status 2 alive 15)
  echo "netimpair: partition: agent 2 marked lost after $a2_lost s (agent 1: $a1); healed: alive again after $a2_back s"
  [[ $a1 != lost ]] || fail "agent 1 marked lost while only agent 2 was cut off"
  partition_json=$(jq -n -c --argjson sl "$t_lost" --arg al "$all_lost" --argjson sb "$srv_back" \
    --argjson a2l "$a2_lost" --argjson a2b "$a2_back" \
    '{server_cut_s: 2.5, server_marked_lost_after_s: $sl, server_marked_lost: ($al | fromjson),
      server_view_back_after_s: $sb, agent2_cut_s: 3, agent2_marked_lost_after_s: $a2l, agent2_back_after_s: $a2b}')
fi

deadline=$((SECONDS + 90))
st=""
while ((SECONDS < deadline)); do
  st=$(curl_srv "$api/missions/$id" | jq -r .status || true)
  case "$st" in completed | aborted | failed | interrupted) break ;; esac
  sleep 0.5
done
mission=$(curl_srv "$api/missions/$id")
netns_stop_all  # SIGTERM: the agents write their stats
kill -TERM "$sw_pid" && wait "$sw_pid" || true
sw_pid=""

# Measurements.
ferr() { "$build/tests/swarm_formation_error" "$work/mission.json" "$work/agent0.csv" "$work/agent$1.csv" "$1" 10 19.5; }
e1=$(ferr 1) e2=$(ferr 2)
# Leader losses in flight (at t >= 19.95 s the mission is over and the leader stops first).
losses() { jq -c "{losses: ([.leader_loss_events[] | select(.t_s < 19.95)] | length), all_losses: .leader_losses, deadline_misses, loop_overruns, dds_deadline_missed, received: .leader_samples_received,
                   accepted: .leader_accepted, other_mission: .leader_samples_other_mission, non_finite: .leader_non_finite,
                   out_of_order: .leader_out_of_order, implausible: .leader_implausible, wrong_sender: .leader_wrong_sender, latency_p99_ms: (.latency_us.p99 / 1000), holds: .deadline_misses, events: [.leader_loss_events[] | {t_s, cause, last_leader_sample_t_s}]}" "$work/agent$1.json"; }
l1=$(losses 1) l2=$(losses 2)
sw=$(jq -c '{settings, ports: [.ports[] | {name, rx, tx, lost, cut, loss_pct: (if (.tx + .lost) > 0 then (100 * .lost / (.tx + .lost) * 10 | round / 10) else 0 end)}]}' "$work/switch.json")
srv_metrics=$(echo "$mission" | jq -c '[.metrics.agents[]? | {id, formation_rms_m, tracking_rms_m}]')
leader_overruns=$(jq -c '{loop_overruns, loop_work_max_ms}' "$work/agent0.json")
# Every agent's loop: its worst iteration (wake to sleep) and its publisher thread's writes.
loops=$(for i in 0 1 2; do
  jq -c --argjson id "$i" '{id: $id, publish_period_ms, loop_work_max_ms, state_write_max_ms, state_write_slow,
                            state_samples_superseded, announce_write_max_ms}' "$work/agent$i.json"
done | jq -s -c .)
jq -n --arg sc "$scenario" --arg st "$st" --argjson e1 "$e1" --argjson e2 "$e2" --argjson l1 "$l1" --argjson l2 "$l2" \
  --argjson sw "$sw" --argjson srv "$srv_metrics" --argjson part "$partition_json" --arg args "${agent_args[*]}" \
  --argjson lo "$leader_overruns" --argjson loops "$loops" --arg load0 "$load0" --arg load1 "$(cut -d' ' -f1-3 /proc/loadavg)" \
  '{scenario: $sc, agent_args: $args, status: $st, loadavg_before: $load0, loadavg_after: $load1, leader: $lo,
    loops: $loops, follower1: ($e1 + $l1), follower2: ($e2 + $l2), switch: $sw, server_metrics: $srv, partition: $part}' | tee "$result"

[[ $st == completed ]] || fail "mission $id ended $st: $(echo "$mission" | jq -c '.history[-1]')"
[[ $(echo "$l1" | jq .losses) == 0 ]] || fail "agent 1 declared its live, reachable leader lost: $l1"
if [[ $scenario != partition ]]; then
  [[ $(echo "$l2" | jq .losses) == 0 ]] || fail "agent 2 declared its live, reachable leader lost: $l2"
else
  # Agent 2: no loss before its long cut (t = 14 s; the 0.3 s cut at 11 s is a hold), one in it.
  echo "$l2" | jq -e '[.events[] | select(.t_s < 14)] | length == 0' >/dev/null ||
    fail "agent 2 declared its leader lost before it was cut off for long (the 0.3 s cut is shorter than the lease): $l2"
  echo "$l2" | jq -e '[.events[] | select(.t_s >= 14 and .t_s < 17.5)] | length == 1' >/dev/null ||
    fail "agent 2 did not declare its unreachable leader lost during the 3 s cut: $l2"
fi
# The control loop never waits on DDS (docs/agents.md "The real-time loop"): every agent's
# worst iteration stays within FAULTS_LOOP_PERIODS publish periods, however long a write takes.
if [[ -n $loop_periods ]]; then
  echo "$loops" | jq -e --argjson k "$loop_periods" \
    'all(.[]; .publish_period_ms > 0 and .loop_work_max_ms <= $k * .publish_period_ms)' >/dev/null ||
    fail "an agent's worst loop iteration exceeds $loop_periods publish periods: $loops"
fi
if [[ -n $bound_mm ]]; then
  for f in 1 2; do
    [[ $scenario == partition && $f == 2 ]] && continue  # hovering since the cut (loss is final)
    e=$([[ $f == 1 ]] && echo "$e1" || echo "$e2")
    jq -e -n --argjson e "$e" "\$e.max_m * 1000 <= $bound_mm" >/dev/null ||
      fail "follower $f: max formation error $(echo "$e" | jq .max_m) m over t = 10..19.5 s > $bound_mm mm"
  done
fi
echo "netimpair: $scenario: passed"
