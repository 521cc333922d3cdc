#!/usr/bin/env bash
# Submits a mission to a running swarm_server and, with -w, waits for it to finish and prints
# its status and metrics (docs/api.md).
#
#   scripts/submit.sh [-u URL] [-t TOKEN] [-w] MISSION.json
#     -u URL    server (default $SWARM_SERVER_URL or http://127.0.0.1:8080)
#     -t TOKEN  bearer token (default $SWARM_SERVER_TOKEN)
#     -w        wait until the mission is final; exit 0 only if it completed
set -euo pipefail

url="${SWARM_SERVER_URL:-http://127.0.0.1:8080}"
token="${SWARM_SERVER_TOKEN:-}"
wait_final=0
usage() { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
while getopts ":u:t:wh" opt; do
  case "$opt" in
    u) url="$OPTARG" ;;
    t) token="$OPTARG" ;;
    w) wait_final=1 ;;
    h) usage ;;
    *) echo "submit.sh: bad option -$OPTARG" >&2; usage ;;
  esac
done
shift $((OPTIND - 1))
[[ $# -eq 1 ]] || usage
file="$1"
[[ -r "$file" ]] || { echo "submit.sh: cannot read $file" >&2; exit 2; }

auth=()
[[ -n "$token" ]] && auth=(-H "Authorization: Bearer $token")
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
code="$(curl -sS -o "$out" -w '%{http_code}' -X POST "$url/api/v1/missions" "${auth[@]}" \
  -H 'Content-Type: application/json' --data-binary @"$file")"
body="$(cat "$out")"
if [[ "$code" != "201" ]]; then
  echo "submit.sh: HTTP $code: $body" >&2
  exit 1
fi
id="$(printf '%s' "$body" | sed -n 's/.*"id":"\([^"]*\)".*/\1/p')"
echo "$id"
((wait_final)) || exit 0

last=""
while :; do
  status="$(curl -sS "$url/api/v1/missions/$id" | sed -n 's/^{.*"status":"\([a-z]*\)".*/\1/p' | head -n 1)"
  [[ "$status" != "$last" ]] && { echo "$id: $status" >&2; last="$status"; }
  case "$status" in
    pending | running | "") sleep 1 ;;
    *) break ;;
  esac
done
curl -sS "$url/api/v1/missions/$id"
echo
[[ "$status" == "completed" ]]
