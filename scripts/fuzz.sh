#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang + ASan + UBSan and runs each for a bounded time
# on a copy of its committed seed corpus (fuzz/corpus/<name>; fuzz_mcap: fuzz/corpus/flightlog).
# Fails on any finding.
#   scripts/fuzz.sh [SECONDS_PER_HARNESS]   (default 60)
#   scripts/fuzz.sh --build-only            configure and build the harnesses, run nothing
#   scripts/fuzz.sh --runs N                each harness for N inputs instead (at most 600 s):
#                                           the same amount of fuzzing at any CPU share
#                                           (scripts/test.sh runs them beside its tests)
# Harnesses: fuzz_mission (mission parser and validator), fuzz_flightlog (flight-log reader),
# fuzz_mcap (the MCAP export of fuzzed flight logs),
# fuzz_convert (IDL <-> core conversions and the DDS type support; SWARM_FUZZ_DDS=OFF skips
# it and the Fast DDS generated code). SWARM_FUZZ_BUILD_DIR: build dir (default build-fuzz).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_only=0
runs=""
case "${1:-}" in
  --build-only) build_only=1; shift ;;
  --runs)
    runs="${2:-}"
    [[ $runs =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: --runs needs a positive integer, not '$runs'" >&2; exit 2; }
    shift 2 ;;
esac
seconds="${1:-60}"
[[ $seconds =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: SECONDS_PER_HARNESS must be a positive integer, not '$seconds'" >&2; exit 2; }
bound=(-max_total_time="$seconds")
what="${seconds}s"
if [[ -n $runs ]]; then
  bound=(-runs="$runs" -max_total_time=600)
  what="$runs inputs"
fi
build="${SWARM_FUZZ_BUILD_DIR:-$root/build-fuzz}"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSWARM_FUZZ=ON -DSWARM_SANITIZE=address,undefined,fuzzer-no-link \
  -DSWARM_BUILD_TESTS=OFF -DSWARM_BUILD_BENCHMARKS=OFF -DSWARM_BUILD_WEB=OFF \
  -DSWARM_BUILD_DDS="${SWARM_FUZZ_DDS:-ON}" >/dev/null
harnesses=(fuzz_mission fuzz_flightlog fuzz_mcap)
[[ -n "$(grep -l fuzz_convert "$build/build.ninja" 2>/dev/null)" ]] && harnesses+=(fuzz_convert)
cmake --build "$build" -j "${SWARM_JOBS:-$(nproc)}" --target "${harnesses[@]}"
if ((build_only)); then
  echo "fuzz: built ${harnesses[*]}"
  exit 0
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
status=0
for h in "${harnesses[@]}"; do
  name="${h#fuzz_}"
  seeds="$name"
  [[ $h == fuzz_mcap ]] && seeds=flightlog  # flight logs in, MCAP out
  mkdir -p "$work/$name"
  cp -r "$root/fuzz/corpus/$seeds/." "$work/$name/" 2>/dev/null || true
  echo "fuzz: $h for $what (seed corpus: fuzz/corpus/$seeds)"
  if ! UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
      "$build/fuzz/$h" "${bound[@]}" -rss_limit_mb=2048 -timeout=10 \
      -artifact_prefix="$work/$name-" -print_final_stats=1 "$work/$name" >"$work/$h.log" 2>&1; then
    echo "fuzz: $h FOUND A PROBLEM:"; tail -50 "$work/$h.log"; status=1
    mkdir -p "$root/fuzz-artifacts" && cp "$work/$name-"* "$root/fuzz-artifacts/" 2>/dev/null || true
  else
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$work/$h.log" | sed "s/^/  $h /"
  fi
done
[[ $status -eq 0 ]] && echo "fuzz: ${#harnesses[@]} passed, 0 failed"
exit $status
