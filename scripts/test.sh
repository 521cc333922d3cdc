#!/usr/bin/env bash
# Runs every test: installs what is missing, builds with warnings as errors, runs ctest.
# Pass ctest arguments to narrow it down, e.g. `scripts/test.sh -L unit`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export SWARM_BUILD_DIR="${SWARM_BUILD_DIR:-$root/build}"
bash "$root/scripts/setup.sh"
# The C++ style first: it takes seconds, and a mis-formatted file fails before the long build.
bash "$root/scripts/format.sh" --check
bash "$root/scripts/build.sh" -DSWARM_WERROR=ON
cd "$SWARM_BUILD_DIR"
# Multi-process DDS tests fly in real time on a shared 2-core machine: a long stall of the
# whole machine can still spoil a flight's error bounds (followers hold when their leader's
# samples stop for 30 ms). A failing test is rerun up to twice and counts as failed only if it
# fails all three times (ctest prints every failed attempt).
# Two passes: everything else in parallel, then the multi-process tests (integration, browser,
# containers) one at a time so that two swarms never compete for the two cores. The fault tests
# (label `faults`: kill -9 matrix, network impairment in namespaces) carry `integration` too and
# run in the second pass; `scripts/test.sh -L faults` runs only them, `-L containers` only the
# image build and the compose demos (docs/deployment.md).
ctest --output-on-failure -j "${SWARM_TEST_JOBS:-2}" --timeout 900 --repeat until-pass:3 -LE "integration|browser|containers" "$@"
ctest --output-on-failure -j 1 --timeout 900 --repeat until-pass:3 -L "integration|browser|containers" "$@"

# libFuzzer harnesses (clang, ASan, UBSan), bounded: SWARM_FUZZ_SECONDS per harness, the
# IDL <-> core conversions (fuzz_convert, needs the DDS types) included. The black-box HTTP
# fuzz of a live server is a ctest (label faults) and ran in the first pass above.
if command -v clang++ >/dev/null 2>&1; then
  bash "$root/scripts/fuzz.sh" "${SWARM_FUZZ_SECONDS:-20}"
else
  echo "test: clang++ not found, fuzzers skipped"
fi
