#!/usr/bin/env bash
# Runs every test: installs what is missing, builds with warnings as errors, runs ctest, then
# the fuzzers (docs/testing.md). Pass ctest arguments to narrow it down, e.g.
# `scripts/test.sh -L unit`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export SWARM_BUILD_DIR="${SWARM_BUILD_DIR:-$root/build}"
t_start=$SECONDS
t_phase=$SECONDS
phases=()
phase() { phases+=("$1 $((SECONDS - t_phase)) s"); t_phase=$SECONDS; }
logs="$SWARM_BUILD_DIR/test-logs"
bg_pid=""
# At the end, pass or fail: every test that failed an attempt (also when ctest's rerun passed:
# a flake is a bug until shown otherwise, scripts/test_report.sh) and the time of each phase.
report() {
  local rc=$?
  [[ -n $bg_pid ]] && kill -- "-$bg_pid" 2>/dev/null || true
  local have=() f
  for f in "$logs"/pass*.log; do [[ -s $f ]] && have+=("$f"); done
  if ((${#have[@]})); then bash "$root/scripts/test_report.sh" first-attempts "${have[@]}" || true; fi
  local IFS=';'
  echo "test: phases: ${phases[*]}; total $((SECONDS - t_start)) s"
  exit $rc
}
trap report EXIT

bash "$root/scripts/setup.sh"
phase setup
# The C++ style first: it takes seconds, and a mis-formatted file fails before the long build.
bash "$root/scripts/format.sh" --check
bash "$root/scripts/build.sh" -DSWARM_WERROR=ON -DSWARM_DEBUG_INFO=lines -DSWARM_TESTS_O1=ON
phase build
rm -rf "$logs"
mkdir -p "$logs"
cd "$SWARM_BUILD_DIR"

# Multi-process DDS tests fly in real time on a shared 2-core machine: a long stall of the
# whole machine can still spoil a flight's error bounds (followers hold when their leader's
# samples stop for 30 ms). A failing test is rerun up to twice and counts as failed only if it
# fails all three times; every failed attempt is listed at the end.
#
# Three passes:
#   pass 2, in the foreground at normal priority: the multi-process tests (labels integration,
#     browser), side by side by their CPU cost: each carries a ctest RESOURCE_GROUPS of "cpu"
#     slots (a fifth of a core each) and tests/resources.json gives this 2-core machine 10, so
#     three light swarms fly at once and the fault tests that measure timing alone
#     (tests/CMakeLists.txt "CPU costs"). The fault tests (label `faults`) carry `integration`
#     too; `scripts/test.sh -L faults` runs only them.
#   pass 1, meanwhile in the background at idle priority (SCHED_IDLE: it runs only on CPU that
#     pass 2 leaves idle, and a test process of pass 2 that wakes up takes the core at once):
#     the unit, closed-loop and regression tests, two at a time; then the libFuzzer harnesses
#     (clang, ASan, UBSan) are built and run, each for SWARM_FUZZ_RUNS inputs (20000; a count,
#     not a time, so that the fuzzing is the same at any CPU share; about 20 s of a whole core
#     each). The IDL <-> core conversions (fuzz_convert) included; the black-box HTTP fuzz of a
#     live server is a ctest (label faults).
#   pass 3, when both are done: the container tests (label containers: the image builds, which
#     take both cores, and the compose demos), alone; `-L containers` runs only them
#     (docs/deployment.md).
have_clang=0
command -v clang++ >/dev/null 2>&1 && have_clang=1
set -m  # the background pass in its own process group: stopped as a whole on an early exit
(
  set +e
  chrt --idle 0 ctest --output-on-failure -j "${SWARM_TEST_JOBS:-2}" --timeout 900 --repeat until-pass:3 \
    -LE "integration|browser|containers" "$@" >"$logs/pass1.log" 2>&1
  echo $? >"$logs/pass1.rc"
  if ((have_clang)); then
    chrt --idle 0 bash "$root/scripts/fuzz.sh" --runs "${SWARM_FUZZ_RUNS:-20000}" >"$logs/fuzz.log" 2>&1
    echo $? >"$logs/fuzz.rc"
  fi
) &
bg_pid=$!
set +m
multiprocess() {  # multiprocess LOG LABELS: the multi-process tests with these labels, by cost
  local log=$1 labels=$2
  shift 2
  ctest --output-on-failure -j "${SWARM_TEST_JOBS_MULTIPROCESS:-4}" --resource-spec-file "$root/tests/resources.json" \
    --timeout 900 --repeat until-pass:3 -L "$labels" "$@" 2>&1 | tee "$log"
  return "${PIPESTATUS[0]}"
}
set +e
multiprocess "$logs/pass2.log" "integration|browser" -LE containers "$@"
rc2=$?
phase "pass 2"
# Pass 1 ends before the image builds take both cores (some unit tests run threads on a real
# clock); the fuzzers may go on beside pass 3.
if [[ ! -e $logs/pass1.rc ]]; then
  echo "test: waiting for pass 1 (unit, closed-loop, regression tests; $logs/pass1.log)"
  while [[ ! -e $logs/pass1.rc ]] && kill -0 "$bg_pid" 2>/dev/null; do sleep 1; done
fi
phase "pass 1 (after pass 2)"
cat "$logs/pass1.log"
multiprocess "$logs/pass3.log" containers "$@"
rc3=$?
phase "pass 3"
echo "test: waiting for the fuzzers ($logs/fuzz.log)"
wait "$bg_pid"
bg_pid=""
phase "fuzz (after pass 3)"
rc1=$(cat "$logs/pass1.rc" 2>/dev/null || echo 1)
rcf=0
if ((have_clang)); then
  cat "$logs/fuzz.log"
  rcf=$(cat "$logs/fuzz.rc" 2>/dev/null || echo 1)
else
  echo "test: clang++ not found, fuzzers skipped"
fi
set -e
if ((rc1 != 0 || rc2 != 0 || rc3 != 0 || rcf != 0)); then
  echo "test: FAILED: pass 1 (unit tests) exit $rc1, pass 2 (multi-process tests) exit $rc2," \
    "pass 3 (containers) exit $rc3, fuzzers exit $rcf" >&2
  exit 1
fi
