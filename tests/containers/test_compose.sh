#!/usr/bin/env bash
# A compose demo flown for real (docs/deployment.md "Compose demos"): brings the project up
# with the engine scripts/containers.sh prepares (Docker, or podman where no engine runs),
# then
#   1. waits until every service is healthy (podman without systemd runs no health timers:
#      the test runs each container's own health check until it passes);
#   2. submits the compose file's mission to the published port with the token, waits for
#      `completed`, checks that every agent of the mission is in the flight log and that
#      every follower's steady formation RMS is within the paper missions' DDS bound (20 mm);
#   3. flies it again with on_leader_loss "promote", kills the leader container's process
#      with SIGKILL mid-flight and checks the policy (the first follower leads, the others
#      follow it), that the container is restarted (restart: unless-stopped) and that the
#      restarted agent rejoins and hovers, and that the mission completes;
#   4. brings everything down with its volumes. Nothing is left (containers, networks,
#      volumes), pass or fail.
# Needs the image quadswarm:latest (ctest fixture containers_image: scripts/containers.sh build).
#   tests/containers/test_compose.sh docker/compose.mission1.yml
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
file="${1:?usage: test_compose.sh COMPOSE_FILE}"
[[ "$file" = /* ]] || file="$root/$file"
name="$(basename "$file" .yml)"
log() { echo "$name: $*"; }
fail() { echo "$name: FAIL: $*" >&2; exit 1; }
# shellcheck source=../common/mission_api.sh
source "$root/tests/common/mission_api.sh"

bash "$root/scripts/containers.sh" possible || exit $?
eval "$(bash "$root/scripts/containers.sh" env)"
read -r -a COMPOSE <<<"$SWARM_COMPOSE"
E="$SWARM_ENGINE"
"$E" image inspect quadswarm:latest >/dev/null 2>&1 \
  || fail "no image quadswarm:latest (scripts/containers.sh build)"

proj="qs${name#compose.}$$"
export SWARM_TOKEN="compose-test-$$"
export SWARM_HTTP_PORT
SWARM_HTTP_PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
api="http://127.0.0.1:$SWARM_HTTP_PORT/api/v1"
mission_file="$(grep -o 'missions/[a-z0-9_]*\.json' "$file" | head -1)"
[[ -n "$mission_file" ]] || fail "$file names no mission file (missions/*.json)"
work="$(mktemp -d)"
compose() { "${COMPOSE[@]}" -p "$proj" -f "$file" "$@"; }
project_ids() { "$E" ps -a -q --filter "label=com.docker.compose.project=$proj" 2>/dev/null || true; }
ctr_of() { "$E" ps -a -q --filter "label=com.docker.compose.project=$proj" --filter "label=com.docker.compose.service=$1"; }

finish() {
  local rc=$? c
  if ((rc != 0)); then
    echo "--- container logs (last lines) ---"
    for c in $(project_ids); do
      echo "== $("$E" inspect --format '{{.Name}}' "$c")"
      "$E" logs --tail "${COMPOSE_LOG_LINES:-15}" "$c" 2>&1 || true
    done
  fi
  # The project's volumes, named or anonymous (compose down -v of podman-compose 1.0 leaves
  # anonymous ones).
  local vols v
  vols=$(for c in $(project_ids); do "$E" inspect --format '{{range .Mounts}}{{if .Name}}{{.Name}} {{end}}{{end}}' "$c" 2>/dev/null; done)
  compose down -v >"$work/down.log" 2>&1 || { echo "compose down failed:"; tail -5 "$work/down.log"; }
  # Whatever compose down left (a failed up can leave containers it no longer tracks).
  for c in $(project_ids); do "$E" rm -f -v "$c" >/dev/null 2>&1 || true; done
  "$E" network rm "${proj}_default" >/dev/null 2>&1 || true
  for v in $vols "${proj}_server-data"; do "$E" volume rm -f "$v" >/dev/null 2>&1 || true; done
  local left
  left="$(project_ids)$("$E" network ls --format '{{.Name}}' | grep "^${proj}_" || true)"
  for v in $vols; do "$E" volume inspect "$v" >/dev/null 2>&1 && left+=" volume $v"; done
  if [[ -n "$left" ]]; then echo "$name: left behind: $left" >&2; ((rc)) || rc=1; fi
  rm -rf "$work"
  exit $rc
}
trap finish EXIT

# Every service but the one-shot `submit`: the test submits itself, to know the mission id.
mapfile -t services < <(python3 - "$file" <<'EOF'
import sys, yaml
print("\n".join(s for s in yaml.safe_load(open(sys.argv[1]))["services"] if s != "submit"))
EOF
)
agents=()
for s in "${services[@]}"; do [[ $s == agent* ]] && agents+=("${s#agent}"); done
log "project $proj, engine $E ($SWARM_COMPOSE), API $api, agents ${agents[*]}"

t0=$SECONDS
compose up -d --no-build "${services[@]}" >"$work/up.log" 2>&1 || { tail -30 "$work/up.log"; fail "compose up failed"; }

# 1. healthy
healthy() {  # healthy CONTAINER: its health check passes
  if [[ $E == podman ]]; then
    podman healthcheck run "$1" >/dev/null 2>&1
  else
    [[ "$(docker inspect --format '{{.State.Health.Status}}' "$1" 2>/dev/null)" == healthy ]]
  fi
}
deadline=$((SECONDS + 120))
pending=("${services[@]}")
while ((${#pending[@]})) && ((SECONDS < deadline)); do
  still=()
  for s in "${pending[@]}"; do
    c=$(ctr_of "$s")
    [[ -n "$c" ]] && healthy "$c" || still+=("$s")
  done
  pending=("${still[@]}")
  ((${#pending[@]})) && sleep 1
done
((${#pending[@]} == 0)) || fail "not healthy after 120 s: ${pending[*]}"
t_healthy=$((SECONDS - t0))
log "every service healthy ${t_healthy} s after up"

auth=(-H "Authorization: Bearer $SWARM_TOKEN")
get() { curl -fsS --max-time 10 "$api/$1"; }
api_get() { get "$1"; }
api_wait_agents "${#agents[@]}" 60 "$name"
log "the server sees all ${#agents[@]} agents $((SECONDS - t0)) s after up"

submit() {  # submit MISSION_JSON -> mission id
  curl -fsS --max-time 10 -X POST "${auth[@]}" -H "Content-Type: application/json" --data "$1" "$api/missions" | jq -r .id
}
check_flight() {  # check_flight ID FOLLOWER_IDS_JSON: every agent in the log, followers within 20 mm
  local m ids
  m=$(get "missions/$1")
  echo "$m" | jq -c '[.metrics.agents[] | {id, role, formation_rms_mm: ((.formation_rms_m // 0) * 10000 | round / 10), tracking_rms_mm: ((.tracking_rms_m // 0) * 10000 | round / 10)}]'
  echo "$m" | jq -e --argjson ids "$2" \
    '[.metrics.agents[] | select(.id as $i | $ids | index($i)) | .formation_rms_m <= 0.020] | (all and length == ($ids | length))' \
    >/dev/null || fail "mission $1: a follower's steady formation RMS is over 20 mm"
  curl -fsS --max-time 30 "$api/missions/$1/log?format=csv" -o "$work/$1.csv"
  ids=$(python3 - "$work/$1.csv" <<'EOF'
import csv, sys
rows = csv.DictReader(open(sys.argv[1]))
print(" ".join(str(i) for i in sorted({int(r["agent_id"]) for r in rows})))
EOF
)
  [[ "$ids" == "${agents[*]}" ]] || fail "mission $1: the flight log has agents '$ids', expected '${agents[*]}'"
  log "mission $1: the flight log has every agent ($ids), $(($(wc -l <"$work/$1.csv") - 1)) samples"
}

# 2. the compose file's mission
mission=$(jq -c 'del(."$schema")' "$root/$mission_file")
t_submit=$SECONDS
id=$(submit "$mission")
# The effective mission (presets expanded) names the followers in slot order.
effective=$(get "missions/$id" | jq -c .mission)
followers=$(jq -c '[.formation.slots[].id]' <<<"$effective")
st=$(api_wait_final "$id" 150)
[[ $st == completed ]] || fail "mission $id ($mission_file) ended '$st'"
t_first=$((SECONDS - t0))
log "mission $id ($mission_file) completed $((SECONDS - t_submit)) s after submission, $t_first s after up"
check_flight "$id" "$followers"

# 3. again, with the leader's container killed mid-flight
leader=$(jq -r '.leader.id' <<<"$mission")
first=$(jq -r '.formation.slots[0].id' <<<"$effective")
mission2=$(jq -c '.name += "-leader-killed" | .on_leader_loss = "promote"' <<<"$mission")
c=$(ctr_of "agent$leader")
restarts0=$("$E" inspect --format '{{.RestartCount}}' "$c")
id2=$(submit "$mission2")
deadline=$((SECONDS + 60))
until [[ "$(get "missions/$id2" | jq -r '.mission_time_s // -1 | . >= 8')" == true ]]; do
  ((SECONDS < deadline)) || fail "mission $id2 did not reach t = 8 s"
  sleep 0.5
done
pid=$("$E" inspect --format '{{.State.Pid}}' "$c")
((pid > 0)) || fail "the leader container has no process"
kill -KILL "$pid"
log "mission $id2: killed the leader's process (agent $leader, host pid $pid) at t >= 8 s"
# The policy: the first follower is promoted and leads; the rest follow it.
deadline=$((SECONDS + 15))
until [[ "$(get agents | jq -r --argjson f "$first" '.agents[] | select(.id == $f) | .state.role // .role')" == leader ]]; do
  ((SECONDS < deadline)) || fail "agent $first was not promoted after the leader's death"
  sleep 0.5
done
log "mission $id2: agent $first promoted to leader"
# The container restarts, and the restarted agent (a new process) rejoins and hovers.
deadline=$((SECONDS + 40))
seen=""
while :; do
  restarts=$("$E" inspect --format '{{.RestartCount}}' "$c")
  now=$(get agents | jq -r --argjson l "$leader" '.agents[] | select(.id == $l) | "\(.health.agent_status) \(.role)"')
  [[ "$now" != "${seen##*, }" ]] && seen+=", $now"
  ((restarts > restarts0)) && [[ "$now" == "hovering "* ]] && break
  ((SECONDS < deadline)) || fail "the leader's container did not restart and rejoin hovering within 40 s (restart count $restarts; agent $leader seen as: ${seen#, })"
  sleep 0.5
done
log "mission $id2: the leader's container restarted (restart count $("$E" inspect --format '{{.RestartCount}}' "$c")), agent $leader rejoined hovering"
others=$(jq -c --argjson f "$first" '[.formation.slots[].id | select(. != $f)]' <<<"$effective")
get agents | jq -e --argjson o "$others" --argjson f "$first" \
  '[.agents[] | select(.id as $i | $o | index($i)) | .health.agent_status == "flying" and .health.leader_id == $f] | all' \
  >/dev/null || fail "mission $id2: followers $others do not fly behind agent $first ($(get agents | jq -c '[.agents[] | {id, role, health: .health.agent_status, leader: .health.leader_id}]'))"
log "mission $id2: followers $others fly behind agent $first"
st=$(api_wait_final "$id2" 120)
[[ $st == completed ]] || fail "mission $id2 ended '$st'"
log "mission $id2 completed"
log "from up: every service healthy in ${t_healthy} s, the first mission completed in ${t_first} s"
echo "$name: 3 passed, 0 failed"
