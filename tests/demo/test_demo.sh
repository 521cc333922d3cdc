#!/usr/bin/env bash
# scripts/demo.sh as a user runs it (docs/server.md "The demo"), on DDS domain 131 and a free
# loopback port, with what is built in BUILD_DIR ($1):
#   1. bad flags are refused with a message naming the flag, before anything starts;
#   2. the cycle: two missions (paper mission 1 cut to 6 s, and missions/formation_change.json
#      cut to 22 s, its ring event at 15 s included) flown one after the other and again from
#      the start (-c 3): three completed missions, in that order, each with its flight log, and
#      every process the demo started is gone after it exits;
#   3. agent hosts: -n 12 -k 6 starts two hosts (--ids 0-5, 6-11) and flies the generated
#      12-agent grid mission; all 12 agents alive, the mission running (stopped by -t).
set -euo pipefail
build="$(cd "${1:?usage: test_demo.sh BUILD_DIR}" && pwd)"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# The demo under a time limit (SIGTERM: it stops what it started).
demo() { SWARM_BUILD_DIR="$build" timeout 180 bash "$root/scripts/demo.sh" -B -p 0 -d 131 "$@"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

# 1. Bad flags.
for bad in "-n 0" "-n x" "-k 0" "-c -1" "-m $tmp/missing.json"; do
  set +e
  # shellcheck disable=SC2086 # the flag and its value are two words
  msg="$(demo -o "$tmp/bad" $bad 2>&1)"
  rc=$?
  set -e
  ((rc == 2)) || fail "demo.sh $bad exited $rc, not 2: $msg"
  grep -q "demo.sh:" <<<"$msg" || fail "demo.sh $bad gave no message: $msg"
  echo "refused $bad: $(grep 'demo.sh:' <<<"$msg" | head -n 1)"
done
[[ ! -e "$tmp/bad/server.log" ]] || fail "a refused run started the server"

# 2. The cycle.
sed 's/"duration_s": 30/"duration_s": 6/; s/"steady_from_s": 15/"steady_from_s": 3/; s/"name": "paper-mission-1"/"name": "demo-short-1"/' \
  "$root/missions/paper_mission1.json" >"$tmp/short1.json"
sed 's/"duration_s": 40/"duration_s": 22/; s/"steady_from_s": 25/"steady_from_s": 21/' \
  "$root/missions/formation_change.json" >"$tmp/change.json"
grep -q '"duration_s": 6' "$tmp/short1.json" && grep -q '"duration_s": 22' "$tmp/change.json" ||
  fail "could not shorten the missions (their text changed?)"
demo -o "$tmp/cycle" -m "$tmp/short1.json" -m "$tmp/change.json" -c 3 >"$tmp/cycle.out" 2>&1 || { cat "$tmp/cycle.out"; fail "the cycle did not end with exit 0"; }
cat "$tmp/cycle.out"
mapfile -t submitted < <(sed -n 's/^demo: submitted \([^ ]*\) as mission \([^ ]*\) .*/\1 \2/p' "$tmp/cycle.out")
[[ "${submitted[*]}" == "short1.json m-000001 change.json m-000002 short1.json m-000003" ]] ||
  fail "the cycle submitted '${submitted[*]}'"
for m in m-000001 m-000002 m-000003; do
  grep -q "^demo: mission $m is completed" "$tmp/cycle.out" || fail "mission $m did not complete"
  [[ -s "$tmp/cycle/data/logs/$m.swarmlog" ]] || fail "no flight log of $m"
done
pids="$(sed -n 's/^demo: stopping [0-9]* processes (\(.*\))/\1/p' "$tmp/cycle.out")"
[[ -n "$pids" ]] || fail "the demo did not say which processes it stopped"
for p in $pids; do
  ! kill -0 "$p" 2>/dev/null || fail "process $p outlived the demo"
done

# 3. Hosts.
demo -o "$tmp/hosts" -n 12 -k 6 -t 20 >"$tmp/hosts.out" 2>&1 || { cat "$tmp/hosts.out"; fail "the hosts run did not end with exit 0"; }
cat "$tmp/hosts.out"
grep -q "^demo: 12 agents, ids 0..11, in 2 processes of up to 6" "$tmp/hosts.out" || fail "not two hosts"
grep -q "^demo: agents alive: 12 of 12" "$tmp/hosts.out" || fail "the server did not see all 12 agents"
grep -q "^demo: submitted grid_12.json as mission m-000001" "$tmp/hosts.out" || fail "the grid mission was not submitted"
grep -q "^demo: mission m-000001 is running" "$tmp/hosts.out" || fail "the grid mission did not run"
[[ -s "$tmp/hosts/agent0-5.log" && -s "$tmp/hosts/agent6-11.log" ]] || fail "no host logs agent0-5.log, agent6-11.log"
pids="$(sed -n 's/^demo: stopping [0-9]* processes (\(.*\))/\1/p' "$tmp/hosts.out")"
for p in $pids; do
  ! kill -0 "$p" 2>/dev/null || fail "process $p outlived the demo"
done
echo "PASS"
