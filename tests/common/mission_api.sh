# Mission-server REST helpers for the shell tests (sourced). The caller defines
#   api_get PATH   prints the body of GET <api base>/PATH (e.g. api_get agents)
# and `fail MESSAGE`, which reports and exits.

# api_agents_alive -> how many agents the server does not list as lost
api_agents_alive() {
  api_get agents 2>/dev/null | jq '[.agents[] | select(.status != "lost")] | length' 2>/dev/null || echo 0
}

# api_wait_agents N TIMEOUT_S WHAT: until the server sees N agents alive, or fail naming WHAT
api_wait_agents() {
  local deadline=$((SECONDS + $2)) n=0
  while ((SECONDS < deadline)); do
    n=$(api_agents_alive)
    [[ "$n" == "$1" ]] && return 0
    sleep 0.5
  done
  fail "$3: the server sees $n of $1 agents after $2 s"
}

# api_wait_final ID TIMEOUT_S -> prints the mission's final status (or its last one at the timeout)
api_wait_final() {
  local deadline=$((SECONDS + $2)) st=""
  while ((SECONDS < deadline)); do
    st=$(api_get "missions/$1" | jq -r .status || true)
    case "$st" in completed | aborted | failed | interrupted) break ;; esac
    sleep 1
  done
  echo "$st"
}

# api_wait_mission_time ID T TIMEOUT_S: until the server's mission time of ID is at least T s,
# or fail with the last time read
api_wait_mission_time() {
  local deadline=$((SECONDS + $3)) t=-99
  while ((SECONDS < deadline)); do
    t=$(api_get "missions/$1" 2>/dev/null | jq -r '.mission_time_s // -99' 2>/dev/null || echo -99)
    jq -e -n "$t >= $2" >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  fail "mission $1: mission time $2 s not reached in $3 s (last read: $t s)"
}
