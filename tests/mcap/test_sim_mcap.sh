#!/usr/bin/env bash
# The MCAP files swarm_sim writes, read by readers we did not write (check_mcap.mjs:
# @mcap/core, protobufjs, @foxglove/schemas): `swarm_sim run`'s flight.mcap and
# `swarm_sim convert`'s MCAP of the same flight.swarmlog (equal to the CSV, and to each
# other byte for byte); damaged MCAP copies are rejected; the converter reports cut or
# corrupt logs clearly and never leaves a partial file.
#   test_sim_mcap.sh SWARM_SIM NODE WEB_DIR MISSION
set -euo pipefail
sim="$1" node="$2" web="$3" mission="$4"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [[ ! -d "$web/node_modules/@mcap/core" ]]; then
  echo "test_sim_mcap: $web/node_modules has no @mcap/core: run scripts/setup_web.sh" >&2
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
check() { "$node" "$here/check_mcap.mjs" --web "$web" "$@"; }
fail() {
  echo "test_sim_mcap: FAIL: $*" >&2
  exit 1
}

"$sim" run "$mission" --out "$tmp/run" --quiet --no-plots
check --mcap "$tmp/run/flight.mcap" --csv "$tmp/run/telemetry.csv" --mission "$tmp/run/mission.json"
check --reject-damaged "$tmp/run/flight.mcap"

# The converter: -o, and the default name (the log's path with .mcap).
"$sim" convert "$tmp/run/flight.swarmlog" --to mcap -o "$tmp/converted.mcap"
check --mcap "$tmp/converted.mcap" --csv "$tmp/run/telemetry.csv" --mission "$tmp/run/mission.json"
cmp "$tmp/run/flight.mcap" "$tmp/converted.mcap" || fail "run's flight.mcap != convert's MCAP of flight.swarmlog"
cp "$tmp/run/flight.swarmlog" "$tmp/copy.swarmlog"
"$sim" convert "$tmp/copy.swarmlog"
cmp "$tmp/run/flight.mcap" "$tmp/copy.mcap" || fail "default output name: no $tmp/copy.mcap equal to flight.mcap"

# A log cut short (a crash mid-write): converted up to the cut, with a warning.
size=$(stat -c %s "$tmp/run/flight.swarmlog")
head -c $((size / 2)) "$tmp/run/flight.swarmlog" >"$tmp/cut.swarmlog"
"$sim" convert "$tmp/cut.swarmlog" -o "$tmp/cut.mcap" 2>"$tmp/cut.err" || fail "cut log: exit $?"
grep -q "cut short" "$tmp/cut.err" || fail "cut log: no warning: $(cat "$tmp/cut.err")"
check --mcap "$tmp/cut.mcap"

# Not a flight log, an empty file, a header cut short: exit 1, a clear error, no file.
printf 'this is not a flight log\n' >"$tmp/text.swarmlog"
: >"$tmp/empty.swarmlog"
head -c 7 "$tmp/run/flight.swarmlog" >"$tmp/stub.swarmlog"
for bad in text empty stub; do
  rc=0
  "$sim" convert "$tmp/$bad.swarmlog" -o "$tmp/$bad.mcap" 2>"$tmp/$bad.err" || rc=$?
  [[ $rc == 1 ]] || fail "$bad.swarmlog: exit $rc, expected 1"
  grep -q "not a readable flight log" "$tmp/$bad.err" || fail "$bad.swarmlog: unclear error: $(cat "$tmp/$bad.err")"
  [[ ! -e "$tmp/$bad.mcap" && ! -e "$tmp/$bad.mcap.tmp" ]] || fail "$bad.swarmlog: a file was left behind"
  echo "test_sim_mcap: $bad.swarmlog rejected: $(cat "$tmp/$bad.err")"
done

# Usage errors: an unknown format, a missing log.
if "$sim" convert "$tmp/copy.swarmlog" --to csv 2>/dev/null; then fail "--to csv accepted"; fi
if "$sim" convert "$tmp/missing.swarmlog" 2>/dev/null; then fail "a missing log accepted"; fi
echo "test_sim_mcap: OK"
