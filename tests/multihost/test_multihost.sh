#!/usr/bin/env bash
# Multi-host swarm on one machine: Linux network namespaces, one per host, veth pairs on one
# bridge. Host 1 runs the mission server (and a Fast DDS Discovery Server), hosts 2-4 one agent
# each (UDP-only profile: no shared memory between hosts).
#   1. paper mission 1 over the Discovery Server completes with the formation bound, although
#      the discovery server is killed mid-mission and restarted; a newcomer then joins;
#   2. paper mission 1 again over multicast discovery;
#   3. mid-mission, agent 2's link is cut: the server marks it lost and the others keep
#      formation; the link is restored and the agent is seen again.
# Everything the test creates is removed on exit, pass or fail (netns_cleanup trap).
#   tests/multihost/test_multihost.sh BUILD_DIR [NET]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:?usage: test_multihost.sh BUILD_DIR [NET]}"
net="${2:-$((40 + $$ % 150))}"
if [[ $(id -u) -ne 0 ]] || ! ip netns list >/dev/null 2>&1; then
  echo "multihost: skipped (needs root and ip netns)"
  exit 77
fi
# shellcheck source=netns.sh
source "$root/tests/multihost/netns.sh"
# shellcheck source=../common/mission_api.sh
source "$root/tests/common/mission_api.sh"

P="smh$$"
TOKEN="multihost-test-token"
PROFILE="$root/dds/profiles/udp_only.xml"
DS_PROFILE="swarm_ds@$root/dds/profiles/discovery_server.xml"
work="$(mktemp -d)"
# spawn HOST LOG cmd...: run cmd in host HOST's namespace in the background (netns.sh).
spawn() {
  local host=$1
  shift
  netns_spawn "$P-h$host" "$@"
}
finish() {
  local rc=$?
  netns_stop_all
  netns_cleanup
  if ((rc != 0)); then
    echo "--- logs (last lines) ---"
    for f in "$work"/*.log; do echo "== $f"; tail -"${MULTIHOST_LOG_LINES:-15}" "$f"; done
  fi
  rm -rf "$work"
  exit $rc
}
trap finish EXIT

fail() { echo "multihost: FAIL: $*" >&2; exit 1; }
srv_ip=$(netns_ip "$P" "$net" 1)
api="http://$srv_ip:8080/api/v1"
curl_srv() { netns_exec "$P" 1 curl -fsS --max-time 5 "$@"; }
api_get() { curl_srv "$api/$1"; }

netns_setup "$P" "$net" 4

start_swarm() {  # $1: ds|multicast, $2: domain
  local mode=$1 domain=$2 ds=() i
  if [[ $mode == ds ]]; then
    spawn 1 "$work/ds-$domain.log" fast-discovery-server -i 0 -l "$srv_ip" -p 11811 -x "$DS_PROFILE"
    ds_pid=${NETNS_PIDS[-1]}
    ds=(--discovery-server "$srv_ip:11811")
  fi
  spawn 1 "$work/server-$domain.log" "$build/mission_server/swarm_server" --bind "$srv_ip" --port 8080 --token "$TOKEN" \
    --domain "$domain" --profile "$PROFILE" "${ds[@]}" --data-dir "$work/data-$domain" \
    --agent-timeout-s 1.5
  # A leader deadline of 10 publish periods (100 ms; default 3) and the default lease (+0.5 s):
  # this test is about crossing hosts, and it checks one instant's formation error 3 s after
  # the cut; on a loaded 2-core machine a 30 ms deadline makes followers hold (and brake from
  # ~3 m/s) every few seconds.
  for i in 0 1 2; do
    spawn $((i + 2)) "$work/agent$i-$domain.log" "$build/agent/swarm_agent" --id "$i" --domain "$domain" \
      --profile "$PROFILE" --deadline-periods 10 "${ds[@]}"
  done
  # wait until the server sees all three agents
  api_wait_agents 3 40 "$mode"
  echo "multihost: $mode: server on host 1 sees agents 0, 1, 2 on hosts 2-4"
}

submit() {
  curl_srv -X POST -H "Authorization: Bearer $TOKEN" -H "Content-Type: application/json" \
    --data @"$root/missions/paper_mission1.json" "$api/missions" | jq -r .id
}


check_formation() {  # $1 mission id, $2 follower ids (JSON array): steady formation RMS <= 20 mm
  local m
  m=$(curl_srv "$api/missions/$1")
  echo "$m" | jq -c '[.metrics.agents[] | {id, role, rms: (.formation_rms_m // .tracking_rms_m)}]'
  echo "$m" | jq -e --argjson ids "$2" \
    '[.metrics.agents[] | select(.id as $i | $ids | index($i)) | .formation_rms_m <= 0.020] | all and length == ($ids | length)' \
    >/dev/null || fail "formation bound not met for followers $2"
}

# 1. Discovery Server, killed (SIGKILL) mid-mission and restarted 5 s later: the swarm flies on
# (data goes between the participants, not through the server), and after the restart a
# newcomer is discovered through it (agent 3, a second process on host 2).
start_swarm ds 61
id=$(submit)
api_wait_mission_time "$id" 7 40  # a few seconds of flight
kill -KILL "$ds_pid"
echo "multihost: ds: discovery server killed (pid $ds_pid) while mission $id flies"
# Restarted once its clients have dropped it (its lease is 2 s, dds/profiles/discovery_server.xml):
# a server back sooner, with the same GUID prefix, meets the clients' state of the dead one,
# which discards what the new process sends, and the newcomer below would never be relayed.
sleep 5
spawn 1 "$work/ds-61-restarted.log" fast-discovery-server -i 0 -l "$srv_ip" -p 11811 -x "$DS_PROFILE"
echo "multihost: ds: discovery server restarted"
st=$(api_wait_final "$id" 90)
[[ $st == completed ]] || fail "ds: mission $id ended $st after the discovery server's restart"
check_formation "$id" '[1,2]'
echo "multihost: ds: mission 1 completed across the discovery server's restart"
spawn 2 "$work/agent3-61.log" "$build/agent/swarm_agent" --id 3 --domain 61 --profile "$PROFILE" \
  --discovery-server "$srv_ip:11811"
api_wait_agents 4 40 "ds: the newcomer (agent 3) after the discovery server's restart"
echo "multihost: ds: newcomer agent 3 discovered through the restarted discovery server"
netns_stop_all

# 2. multicast, then 3. link cut and restore
start_swarm multicast 62
id=$(submit)
api_wait_mission_time "$id" 11 40  # settled: the formation is steady from about 8 s
netns_link "$P" 4 down
echo "multihost: agent 2's link cut"
lost=""
for _ in $(seq 1 20); do
  lost=$(curl_srv "$api/agents" | jq -r '.agents[] | select(.id == 2) | .status' || true)
  [[ $lost == lost ]] && break
  sleep 0.5
done
[[ $lost == lost ]] || fail "the server did not mark agent 2 lost (status: $lost)"
echo "multihost: the server marks agent 2 lost"
sleep 3
err=$(curl_srv "$api/agents" | jq '.agents[] | select(.id == 1) | .state.error_m')
st1=$(curl_srv "$api/agents" | jq -r '.agents[] | select(.id == 1) | .status')
[[ $st1 == flying ]] || fail "agent 1 is $st1, not flying, after agent 2 was cut off"
jq -e -n "$err < 0.05" >/dev/null || fail "agent 1's formation error is $err m"
echo "multihost: agent 1 keeps formation (error $err m)"
netns_link "$P" 4 up
back=""
for _ in $(seq 1 40); do
  back=$(curl_srv "$api/agents" | jq -r '.agents[] | select(.id == 2) | .status' || true)
  [[ $back != lost ]] && break
  sleep 0.5
done
[[ $back != lost ]] || fail "agent 2 did not rejoin after its link was restored"
echo "multihost: agent 2 rejoined ($back)"
st=$(api_wait_final "$id" 60)
[[ $st == completed ]] || fail "multicast: mission $id ended $st"
check_formation "$id" '[1]'  # agent 2 hovered while cut off (leader lost)
echo "multihost: multicast: mission 1 completed"
echo "multihost: 4 passed, 0 failed"
