#!/usr/bin/env bash
# Reads the console logs of ctest runs (what scripts/test.sh writes to <build>/test-logs/) and
# reports on them:
#   scripts/test_report.sh first-attempts LOG...   every test that failed an attempt, and how it
#                                                  ended (ctest's --repeat until-pass reruns
#                                                  hide a flake; this does not)
#   scripts/test_report.sh slowest N LOG...        the N slowest tests as a Markdown table: time,
#                                                  pass (log), CPU cost, and what the test waits
#                                                  for (tests/test_waits.tsv)
#   scripts/test_report.sh docs LOG...             the slowest 15 into docs/testing.md, between
#                                                  its "slowest:begin" and "slowest:end" markers
# A test's time is that of its last attempt. The CPU cost is its ctest RESOURCE_GROUPS slots
# (tests/resources.json: a slot is a fifth of a core), read with `ctest --show-only=json-v1`
# from the build directory ($SWARM_BUILD_DIR, default build/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SWARM_BUILD_DIR:-$root/build}"
die() { echo "test_report: $*" >&2; exit 2; }

# One line per result line of ctest: "<log>\t<test>\t<status>\t<seconds>", in log order.
# ctest prints "N/M Test #K: NAME ....   Passed   1.23 sec" (a rerun has no "N/M"), with
# "***Failed", "***Timeout", "***Exception: ...", "***Not Run" or "***Skipped" instead of
# "Passed".
results() {
  local f
  for f in "$@"; do
    [[ -r $f ]] || die "cannot read log '$f'"
    awk -v lg="$(basename "$f" .log)" '
      match($0, /Test +#[0-9]+: [^ ]+ /) {
        name = substr($0, RSTART, RLENGTH); sub(/^Test +#[0-9]+: /, "", name); sub(/ $/, "", name)
        rest = substr($0, RSTART + RLENGTH)
        status = rest ~ /\*\*\*/ ? rest : "Passed"
        if (rest ~ /Passed/) status = "Passed"
        sub(/^[. ]*\*\*\*/, "", status); sub(/ +[0-9.]+ sec.*$/, "", status)
        secs = ""
        if (match(rest, /[0-9.]+ sec/)) secs = substr(rest, RSTART, RLENGTH - 4)
        printf "%s\t%s\t%s\t%s\n", lg, name, status, secs
      }' "$f"
  done
}

first_attempts() {
  ((${#@})) || die "first-attempts: no log given"
  local out
  out=$(results "$@" | awk -F'\t' '
    { key = $1 "\t" $2; n[key]++; last[key] = $3; if ($3 != "Passed" && $3 != "Skipped" && $3 != "Not Run") { bad[key]++; why[key] = why[key] (why[key] ? ", " : "") $3 " " $4 "s" } }
    END {
      for (k in bad) { split(k, p, "\t"); printf "  %-70s %s: failed %d of %d attempts (%s)\n", p[2], (last[k] == "Passed" ? "passed on a rerun" : "FAILED"), bad[k], n[k], why[k] }
    }' | sort)
  if [[ -z $out ]]; then
    echo "test_report: no test failed a first attempt"
  else
    echo "test_report: tests that failed a first attempt:"
    echo "$out"
  fi
}

# "<test>\t<slots>" for every test of the build tree (its RESOURCE_GROUPS, cpu slots summed;
# a parameterized gtest case's name without the "  # GetParam() = ..." ctest keeps).
costs() {
  [[ -f $build/CTestTestfile.cmake ]] || return 0
  (cd "$build" && ctest --show-only=json-v1 2>/dev/null) | jq -r '
    .tests[] | [(.name | sub("  #.*$"; "")), ([.properties[]? | select(.name == "RESOURCE_GROUPS") | .value[]
                 | (.requirements // [])[] | select(.[".type"] == "cpu") | .slots] | add // 0)] | @tsv' 2>/dev/null || true
}

slowest() {
  local n=${1:?slowest: N}
  shift
  ((${#@})) || die "slowest: no log given"
  local waits="$root/tests/test_waits.tsv"
  [[ -r $waits ]] || die "cannot read $waits"
  echo "| test | time (s) | pass | CPU (fifths of a core) | what it waits for |"
  echo "|---|---:|---|---:|---|"
  results "$@" | awk -F'\t' '{ t[$2] = $4; l[$2] = $1 } END { for (k in t) printf "%s\t%s\t%s\n", k, t[k], l[k] }' |
    sort -t$'\t' -k2,2 -rn | awk -v n="$n" 'NR <= n' |
    awk -F'\t' -v waits="$waits" -v costs=<(costs) '
      BEGIN {
        while ((getline line < waits) > 0) { if (line ~ /^#/ || line == "") continue; split(line, p, "\t"); w[p[1]] = p[2] }
        while ((getline line < costs) > 0) { split(line, p, "\t"); c[p[1]] = p[2] }
      }
      {
        what = ($1 in w) ? w[$1] : ""
        if (what == "") for (k in w) if (k ~ /\*$/ && index($1, substr(k, 1, length(k) - 1)) == 1) what = w[k]
        if (what == "") what = "(not described in tests/test_waits.tsv)"
        printf "| `%s` | %.1f | %s | %s | %s |\n", $1, $2, $3, (($1 in c) && c[$1] > 0) ? c[$1] : "-", what
      }'
}

docs() {
  local page="$root/docs/testing.md" table
  [[ -w $page ]] || die "cannot write $page"
  table=$(slowest 15 "$@")
  grep -q '<!-- slowest:begin -->' "$page" && grep -q '<!-- slowest:end -->' "$page" ||
    die "$page has no slowest:begin / slowest:end markers"
  local tmp
  tmp=$(mktemp "$page.XXXXXX")
  awk -v table="$table" '
    /<!-- slowest:begin -->/ { print; print table; skip = 1; next }
    /<!-- slowest:end -->/ { skip = 0 }
    !skip { print }' "$page" >"$tmp"
  mv "$tmp" "$page"
  echo "test_report: docs/testing.md: the 15 slowest of $(results "$@" | cut -f2 | sort -u | wc -l) tests"
}

cmd="${1:-}"
shift || true
case "$cmd" in
  first-attempts) first_attempts "$@" ;;
  slowest) slowest "$@" ;;
  docs) docs "$@" ;;
  -h | --help | help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' ;;
  *) die "unknown command '$cmd' (first-attempts, slowest, docs; --help)" ;;
esac
