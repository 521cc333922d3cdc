# shellcheck shell=bash
# Sourced by the launchers (scripts/demo.sh, scripts/launch_local.sh): the processes a
# launcher started are stopped by their PIDs, never by name.

# stop_pids TENTHS PID...: SIGTERM to each, up to TENTHS x 0.1 s for them to exit (the agents
# write their stats and records on SIGTERM), then SIGKILL to any still alive; reaps them.
stop_pids() {
  local tenths=$1 p alive
  shift
  (($#)) || return 0
  kill -TERM "$@" 2>/dev/null || true
  for _ in $(seq "$tenths"); do
    alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.1
  done
  for p in "$@"; do kill -0 "$p" 2>/dev/null && kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null || true
}
