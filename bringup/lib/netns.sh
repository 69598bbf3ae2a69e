# Sourced helpers: a team on one machine as separate hosts. Need root and iproute2; the caller
# removes the namespaces and the bridge.
#   netns_bridge BRIDGE: creates it, multicast snooping off (DDS discovery multicast floods every
#     port); non-zero when it cannot (no CAP_NET_ADMIN).
#   netns_nodes TAG BRIDGE NET NODE...: for each NODE in order, namespace TAG_NODE with its own
#     veth on the bridge, the address NET.<10 + NETNS_FIRST + k> (NETNS_FIRST default 0) and a
#     224.0.0.0/4 route; the addresses are left in NETNS_ADDRS.
netns_bridge() {
  ip link add "$1" type bridge || return 1
  ip link set "$1" type bridge mcast_snooping 0
  ip link set "$1" up
}

netns_nodes() {
  local tag="$1" br="$2" net="$3"
  shift 3
  NETNS_ADDRS=()
  local i="${NETNS_FIRST:-0}" n ns
  for n in "$@"; do
    ns="${tag}_$n"
    ip netns add "$ns"
    ip link add "v${tag}$i" type veth peer name "p${tag}$i"
    ip link set "v${tag}$i" master "$br" up
    ip link set "p${tag}$i" netns "$ns"
    ip -n "$ns" link set lo up
    ip -n "$ns" addr add "$net.$((10 + i))/24" dev "p${tag}$i"
    ip -n "$ns" link set "p${tag}$i" up
    ip -n "$ns" route add 224.0.0.0/4 dev "p${tag}$i"   # SPDP multicast leaves via the veth
    NETNS_ADDRS+=("$net.$((10 + i))")
    i=$((i + 1))
  done
}
