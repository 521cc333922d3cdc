# shellcheck shell=bash
# Test hosts in Linux network namespaces (sourced by the multi-host tests).
# One "switch" namespace holds a bridge; every host namespace has one veth to it, loopback up,
# an address 10.231.<net>.<i>/24 and a multicast route, so Fast DDS discovery works as on a LAN.
# Nothing is created in the caller's namespace. netns_cleanup removes everything (and kills
# what still runs inside); callers run it from their EXIT trap.
#   netns_setup PREFIX NET N     -> namespaces PREFIX-sw, PREFIX-h1 .. PREFIX-hN
#   netns_ip PREFIX NET I        -> 10.231.NET.I
#   netns_exec PREFIX I cmd...   -> run in host I
#   netns_link PREFIX I up|down  -> cut or restore host I's link
#   netns_spawn NS LOG cmd...    -> run cmd in namespace NS in the background, its PID appended
#                                   to NETNS_PIDS (`ip netns exec` execs the command, so $! is
#                                   the command itself and a signal reaches it)
#   netns_stop_all               -> SIGTERM everything spawned, up to 5 s, then SIGKILL
# NETNS_SWITCH=none: no bridge; the switch namespace only holds the veth ends sw-h1 .. sw-hN,
# for a user-space switch (tests/netimpair) to forward between them. The host ends then have
# checksum and segmentation offload off (ethtool), since frames forwarded by a program are
# not completed by the kernel, and permanent ARP entries for each other (see netns_setup).

NETNS_PREFIXES=()
NETNS_PIDS=()

netns_ip() { echo "10.231.$2.$3"; }

netns_exec() {
  local prefix=$1 i=$2
  shift 2
  ip netns exec "$prefix-h$i" "$@"
}

netns_spawn() {
  local ns=$1 log=$2
  shift 2
  ip netns exec "$ns" "$@" >"$log" 2>&1 &
  NETNS_PIDS+=($!)
}

netns_stop_all() {
  local p i alive
  for p in "${NETNS_PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for ((i = 0; i < 50; i++)); do
    alive=0
    for p in "${NETNS_PIDS[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.1
  done
  for p in "${NETNS_PIDS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  for p in "${NETNS_PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  NETNS_PIDS=()
}

netns_link() {
  ip netns exec "$1-sw" ip link set "sw-h$2" "$3"
}

netns_setup() {
  local prefix=$1 net=$2 n=$3 i
  NETNS_PREFIXES+=("$prefix")
  ip netns add "$prefix-sw"
  ip netns exec "$prefix-sw" ip link set lo up
  if [[ ${NETNS_SWITCH:-bridge} == bridge ]]; then
    ip netns exec "$prefix-sw" ip link add br0 type bridge
    ip netns exec "$prefix-sw" ip link set br0 type bridge mcast_snooping 0
    ip netns exec "$prefix-sw" ip link set br0 up
  fi
  for ((i = 1; i <= n; i++)); do
    ip netns add "$prefix-h$i"
    ip netns exec "$prefix-h$i" ip link set lo up
    # veth pair created inside the host namespace, one end moved to the switch namespace
    ip netns exec "$prefix-h$i" ip link add eth0 type veth peer name "sw-h$i"
    ip netns exec "$prefix-h$i" ip link set "sw-h$i" netns "$prefix-sw"
    if [[ ${NETNS_SWITCH:-bridge} == bridge ]]; then
      ip netns exec "$prefix-sw" ip link set "sw-h$i" master br0
    else
      ip netns exec "$prefix-h$i" ethtool -K eth0 tx off tso off gso off gro off >/dev/null
      ip netns exec "$prefix-sw" ethtool -K "sw-h$i" tx off tso off gso off gro off >/dev/null
    fi
    ip netns exec "$prefix-sw" ip link set "sw-h$i" up
    ip netns exec "$prefix-h$i" ip addr add "$(netns_ip "$prefix" "$net" "$i")/24" dev eth0
    ip netns exec "$prefix-h$i" ip link set eth0 up
    ip netns exec "$prefix-h$i" ip route add 224.0.0.0/4 dev eth0
  done
  # Behind the impairing switch (NETNS_SWITCH=none: tests/netimpair), the hosts know each
  # other's MAC addresses for good. Otherwise ARP goes through the impairment too: an entry
  # turns stale 15-45 s after it was learnt, and under 30 % loss per direction its three
  # unicast probes (1 s apart) all fail about one time in eight; the entry then fails and
  # the host's unicast UDP stops for a second or more while it resolves again. Seen as a
  # follower that received nothing from its leader for 0.5 s, 33 s into netimpair_loss30,
  # while the other follower kept receiving. The tests measure DDS under loss, not ARP.
  if [[ ${NETNS_SWITCH:-bridge} != bridge ]]; then
    local j mac
    for ((j = 1; j <= n; j++)); do
      mac=$(ip -n "$prefix-h$j" -o link show eth0 | sed -n 's/.*link\/ether \([0-9a-f:]*\).*/\1/p')
      for ((i = 1; i <= n; i++)); do
        ((i == j)) && continue
        ip -n "$prefix-h$i" neigh replace "$(netns_ip "$prefix" "$net" "$j")" lladdr "$mac" dev eth0 nud permanent
      done
    done
  fi
}

netns_cleanup() {
  local prefix ns pid
  for prefix in "${NETNS_PREFIXES[@]}"; do
    for ns in $(ip netns list | awk '{print $1}' | grep -E "^$prefix-(sw|h[0-9]+)$"); do
      # stop anything still running inside the namespace
      for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$pid" 2>/dev/null || true; done
      ip netns del "$ns" 2>/dev/null || true
    done
  done
  NETNS_PREFIXES=()
}
