#!/usr/bin/env bash
# Creates the DDS Security PKI of a swarm (docs/security.md): a CA, one ECDSA (prime256v1)
# identity per agent (agent<N>), one per agent host (--host NAME=IDS), one for the mission
# server (server) and one for the operator tool (ctl), the domain governance and one
# permissions document per identity, both signed by the CA (S/MIME, `openssl smime -sign
# -text`), as Fast DDS 2.9's builtin PKI-DH and Access-Permissions plugins read them.
#
#   scripts/make_pki.sh OUT_DIR [--agents 0-4] [--host NAME=IDS]... [--extra-ca] [--days 3650]
#
# --agents takes ids and ranges: 0-4, 0,1,2, 0-2,7. --host NAME=IDS (repeatable) issues the
# identity NAME for a swarm_agent --ids host of the agents IDS (same syntax, e.g. host0=0-49):
# its permissions grant exactly what agent<N>'s grant, for every N in IDS (each
# swarm/agent/<N>/state). NAME: letters, digits, '_', '-', at most 64, starting with a letter;
# not agent<N>, server, ctl or extra_ca. --extra-ca also creates OUT_DIR/extra_ca: the same
# layout under a second, unrelated CA (for the test that a foreign certificate is refused).
# Idempotent: an existing CA and certificates are kept (a certificate is re-issued only if it
# is missing, unreadable or not signed by the CA); a document is signed again only if its XML
# changed (so running again with other IDS for a host re-grants it). Layout (what
# --security-dir expects):
#
#   OUT_DIR/ca_cert.pem  ca_key.pem            identity CA = permissions CA
#   OUT_DIR/governance.xml  governance.p7s     governance, and the signed copy
#   OUT_DIR/<name>/cert.pem key.pem            identity (name: agent<N>, a host NAME, server, ctl)
#   OUT_DIR/<name>/permissions.xml permissions.p7s
set -euo pipefail

die() {
  echo "make_pki: $*" >&2
  exit 2
}

usage() {
  sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}

OUT=""
AGENTS="0-4"
HOSTS=()
EXTRA=0
DAYS=3650
CA_NAME="quadswarm CA"
ORG="quadswarm"
while (($#)); do
  case "$1" in
    --agents) [[ $# -ge 2 ]] || die "--agents needs a value (e.g. 0-4)"; AGENTS="$2"; shift 2 ;;
    --host) [[ $# -ge 2 ]] || die "--host needs a value NAME=IDS (e.g. host0=0-49)"; HOSTS+=("$2"); shift 2 ;;
    --extra-ca) EXTRA=1; shift ;;
    --days) [[ $# -ge 2 ]] || die "--days needs a value"; DAYS="$2"; shift 2 ;;
    # internal: the second CA of --extra-ca
    --ca-name) CA_NAME="$2"; shift 2 ;;
    --org) ORG="$2"; shift 2 ;;
    -h|--help) usage ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) [[ -z "$OUT" ]] || die "one OUT_DIR only (got '$OUT' and '$1')"; OUT="$1"; shift ;;
  esac
done
[[ -n "$OUT" ]] || die "usage: make_pki.sh OUT_DIR [--agents 0-4] [--host NAME=IDS]... [--extra-ca] (see --help)"
[[ "$DAYS" =~ ^[0-9]+$ && "$DAYS" -ge 1 ]] || die "--days must be a positive integer, got '$DAYS'"
command -v openssl >/dev/null || die "openssl not found (scripts/setup.sh installs it)"

# Agent ids: "0-4", "0,3,5-7"; ids 0..65535 like swarm_agent --id, at most 1024 (a mission's
# limit). parse_ids WHAT TEXT fills PARSED (ascending, without duplicates).
parse_ids() {
  local what="$1" text="$2" p a b i
  local -a parts=() raw=()
  [[ -n "$text" ]] || die "$what is empty: expected ids and ranges like 0-4 or 0,2,5-7"
  IFS=',' read -r -a parts <<<"$text"
  for p in "${parts[@]}"; do
    if [[ "$p" =~ ^([0-9]{1,5})-([0-9]{1,5})$ ]]; then
      a=$((10#${BASH_REMATCH[1]})); b=$((10#${BASH_REMATCH[2]}))
      ((a <= b)) || die "bad range '$p' in $what (low > high)"
      ((b <= 65535)) || die "agent id $b out of range 0..65535 in $what"
      ((b - a < 1024)) || die "$what names more than 1024 agents"
      for ((i = a; i <= b; i++)); do raw+=("$i"); done
    elif [[ "$p" =~ ^[0-9]{1,5}$ ]]; then
      raw+=("$((10#$p))")
    else
      die "bad $what '$text': expected ids and ranges like 0-4 or 0,2,5-7"
    fi
  done
  mapfile -t PARSED < <(printf '%s\n' "${raw[@]}" | sort -n -u)
  for i in "${PARSED[@]}"; do ((i <= 65535)) || die "agent id $i out of range 0..65535 in $what"; done
  ((${#PARSED[@]} <= 1024)) || die "$what names ${#PARSED[@]} agents; at most 1024"
}
parse_ids "--agents" "$AGENTS"
IDS=("${PARSED[@]}")

# Host identities: NAME=IDS, each NAME once, none of the fixed names.
HOST_NAMES=()
declare -A HOST_IDS=()
for h in "${HOSTS[@]}"; do
  [[ "$h" == *=* ]] || die "bad --host '$h': expected NAME=IDS (e.g. host0=0-49)"
  name="${h%%=*}"
  [[ "$name" =~ ^[A-Za-z][A-Za-z0-9_-]{0,63}$ ]] ||
    die "bad --host name '$name': letters, digits, '_' and '-', at most 64, starting with a letter"
  [[ ! "$name" =~ ^agent[0-9]+$ ]] || die "--host name '$name' clashes with the agent identities agent<N>"
  case "$name" in server | ctl | extra_ca) die "--host name '$name' clashes with the fixed name '$name'" ;; esac
  [[ -z "${HOST_IDS[$name]+x}" ]] || die "--host '$name' given twice"
  parse_ids "--host $name" "${h#*=}"
  HOST_NAMES+=("$name")
  HOST_IDS[$name]="${PARSED[*]}"
done

mkdir -p "$OUT" || die "cannot create '$OUT'"
OUT="$(cd "$OUT" && pwd)"
umask 077  # private keys; the certificates and documents are made readable below

# Subject of an identity, in the RFC 2253 form the permissions documents use.
subject_rfc() { echo "CN=$1,O=$ORG"; }
subject_openssl() { echo "/O=$ORG/CN=$1"; }

# ---- the CA ----
CA_CERT="$OUT/ca_cert.pem"
CA_KEY="$OUT/ca_key.pem"
if [[ -f "$CA_CERT" || -f "$CA_KEY" ]]; then
  [[ -f "$CA_CERT" && -f "$CA_KEY" ]] || die "$OUT has only one of ca_cert.pem / ca_key.pem; remove it or restore the other"
  openssl x509 -in "$CA_CERT" -noout 2>/dev/null || die "$CA_CERT is not a PEM certificate"
  openssl pkey -in "$CA_KEY" -noout 2>/dev/null || die "$CA_KEY is not a PEM private key"
  [[ "$(openssl x509 -in "$CA_CERT" -noout -pubkey)" == "$(openssl pkey -in "$CA_KEY" -pubout)" ]] ||
    die "$CA_KEY does not belong to $CA_CERT"
  echo "make_pki: keeping the CA in $OUT"
else
  openssl ecparam -name prime256v1 -genkey -noout -out "$CA_KEY"
  openssl req -new -x509 -sha256 -key "$CA_KEY" -out "$CA_CERT" -days "$DAYS" -subj "$(subject_openssl "$CA_NAME")" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
    -addext "subjectKeyIdentifier=hash" 2>/dev/null || die "openssl could not create the CA"
  echo "make_pki: created the CA $CA_CERT"
fi
chmod 644 "$CA_CERT"

# Permissions are valid exactly as long as the CA (so that the documents do not change
# between runs).
iso_date() { date -u -d "$(openssl x509 -in "$CA_CERT" -noout "$1" | cut -d= -f2-)" +%Y-%m-%dT%H:%M:%S; }
NOT_BEFORE="$(iso_date -startdate)"
NOT_AFTER="$(iso_date -enddate)"

# ---- identities ----
EXT="$(mktemp)"
trap 'rm -f "$EXT"' EXIT
printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' >"$EXT"

identity() {
  local name="$1" dir="$OUT/$1"
  mkdir -p "$dir"
  local cert="$dir/cert.pem" key="$dir/key.pem"
  if [[ -f "$cert" && -f "$key" ]] && openssl verify -CAfile "$CA_CERT" "$cert" >/dev/null 2>&1 &&
    [[ "$(openssl x509 -in "$cert" -noout -pubkey 2>/dev/null)" == "$(openssl pkey -in "$key" -pubout 2>/dev/null)" ]]; then
    return 0
  fi
  openssl ecparam -name prime256v1 -genkey -noout -out "$key"
  openssl req -new -sha256 -key "$key" -subj "$(subject_openssl "$name")" -out "$dir/cert.csr" ||
    die "openssl could not create the request for $name"
  openssl x509 -req -sha256 -in "$dir/cert.csr" -CA "$CA_CERT" -CAkey "$CA_KEY" -CAcreateserial \
    -CAserial "$OUT/ca_cert.srl" -days "$DAYS" -extfile "$EXT" -out "$cert" 2>/dev/null ||
    die "openssl could not sign the certificate of $name"
  rm -f "$dir/cert.csr"
  chmod 644 "$cert"
  echo "make_pki: issued $cert"
}

# Signs XML file $1 into $2 (S/MIME, text) unless $2 already holds exactly $1, signed by the CA.
sign() {
  local xml="$1" out="$2" tmp
  if [[ -f "$out" ]]; then
    tmp="$(mktemp)"
    if openssl smime -verify -text -in "$out" -CAfile "$CA_CERT" -out "$tmp" >/dev/null 2>&1 &&
      [[ "$(tr -d '\r' <"$tmp")" == "$(cat "$xml")" ]]; then
      rm -f "$tmp"
      return 0
    fi
    rm -f "$tmp"
  fi
  openssl smime -sign -text -in "$xml" -out "$out" -signer "$CA_CERT" -inkey "$CA_KEY" ||
    die "openssl could not sign $xml"
  chmod 644 "$out" "$xml"
  echo "make_pki: signed $out"
}

# Writes $2 only if its content differs (keeps the file and its signature otherwise).
write_if_changed() {
  local path="$1" content="$2"
  if [[ ! -f "$path" || "$(cat "$path")" != "$content" ]]; then printf '%s\n' "$content" >"$path"; fi
  chmod 644 "$path"
}

DOMAINS='<domains><id_range><min>0</min><max>232</max></id_range></domains>'

# ---- governance: every topic protected, nobody unauthenticated ----
GOV="$(cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<!-- quadswarm domain governance (scripts/make_pki.sh; docs/security.md). Every domain 0-232:
     unauthenticated participants are not matched, remote permissions are checked on join,
     discovery and liveliness traffic is encrypted, and every topic has read and write access
     control with encrypted metadata (submessages) and payload (AES-GCM). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $DOMAINS
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
)"
write_if_changed "$OUT/governance.xml" "$GOV"
sign "$OUT/governance.xml" "$OUT/governance.p7s"

topics() {
  local t
  printf '<topics>'
  for t in "$@"; do printf '<topic>%s</topic>' "$t"; done
  printf '</topics>'
}

# Permissions of one identity: $1 name, $2 publish topics (space separated), $3 subscribe topics.
permissions() {
  local name="$1" doc
  local -a pub sub  # word split without globbing ('swarm/agent/*/state' is no file pattern)
  read -r -a pub <<<"$2"
  read -r -a sub <<<"$3"
  doc="$(cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<!-- Permissions of $name (scripts/make_pki.sh; docs/security.md). Topic names are fnmatch()
     patterns: '/' is an ordinary character, '*' matches any run of characters. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>$(subject_rfc "$name")</subject_name>
      <validity>
        <not_before>$NOT_BEFORE</not_before>
        <not_after>$NOT_AFTER</not_after>
      </validity>
      <allow_rule>
        $DOMAINS
        <publish>
          $(topics "${pub[@]}")
        </publish>
        <subscribe>
          $(topics "${sub[@]}")
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
)"
  write_if_changed "$OUT/$name/permissions.xml" "$doc"
  sign "$OUT/$name/permissions.xml" "$OUT/$name/permissions.p7s"
}

# What each role really writes and reads (agent/src/agent_runner.cpp, agent/tools/ctl.cpp,
# mission_server/src/dds_bridge.cpp): an agent writes only its own state, its announce and
# its lockstep acks and its clock offset requests; the server and swarm_ctl write missions,
# commands, the clock and the answers to those requests (docs/agents.md "Clocks").
# A host's identity: the same for a set of agents (each one's state topic; the shared topics
# once). The ROS 2 topics an agent writes with --ros2 are granted too.
AGENT_SUB="swarm/agent/*/state swarm/announce swarm/mission swarm/command swarm/clock swarm/timesync/response swarm/host_states"
agent_pub() {
  local id out=""
  # With --ros2 also its ROS 2 topics (docs/ros2.md): each agent's pose and odom, and tf.
  for id in "$@"; do out+="swarm/agent/$id/state rt/swarm/agent_$id/pose rt/swarm/agent_$id/odom "; done
  echo "${out}swarm/announce swarm/clock_ack swarm/timesync/request swarm/host_states rt/tf"
}
for id in "${IDS[@]}"; do
  identity "agent$id"
  permissions "agent$id" "$(agent_pub "$id")" "$AGENT_SUB"
done
for name in "${HOST_NAMES[@]}"; do
  identity "$name"
  # shellcheck disable=SC2086
  permissions "$name" "$(agent_pub ${HOST_IDS[$name]})" "$AGENT_SUB"
done
CONTROL_PUB="swarm/mission swarm/command swarm/clock swarm/timesync/response"
CONTROL_SUB="swarm/agent/*/state swarm/announce swarm/mission swarm/clock_ack swarm/timesync/request"
for name in server ctl; do
  identity "$name"
  permissions "$name" "$CONTROL_PUB" "$CONTROL_SUB"
done
rm -f "$OUT/ca_cert.srl"

if ((EXTRA)); then
  host_args=()
  for h in "${HOSTS[@]}"; do host_args+=(--host "$h"); done
  "$0" "$OUT/extra_ca" --agents "$AGENTS" "${host_args[@]}" --days "$DAYS" --ca-name "foreign CA" --org "$ORG" >/dev/null
  echo "make_pki: a second, unrelated PKI (same names, another CA) in $OUT/extra_ca"
fi
hosts=""
for name in "${HOST_NAMES[@]}"; do hosts+=", $name (agents ${HOST_IDS[$name]})"; done
echo "make_pki: $OUT ready (agents ${IDS[*]}$hosts, server, ctl)"
