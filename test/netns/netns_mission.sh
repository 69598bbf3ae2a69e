#!/usr/bin/env bash
# The multi-host deployment on one machine: the simulator and each MAV's container run in their
# own Linux network namespace with their own IP (veth pairs on a bridge), discover each other
# over DDS with no master, and complete a small two-MAV mission (magpie_mission --processes).
#   test/netns/netns_mission.sh BUILD_DIR SOURCE_DIR [simple|peers|server]
# The third argument is magpie_mission's --discovery (default simple: multicast across the
# bridge); peers lists every namespace's address, server runs the Discovery Server in the
# simulator's namespace and every container is its client (docs/qos.md "Discovery").
# Needs root and iproute2 (CI has both); exits 77 (ctest: skipped) without them.
set -euo pipefail
BUILD="$1"
SRC="$2"
MODE="${3:-simple}"
if [[ "$(id -u)" != 0 ]] || ! command -v ip > /dev/null; then
  echo "netns_mission: needs root and iproute2 (ip); skipped"
  exit 77
fi
if [[ "$MODE" != simple ]] && ! command -v nft > /dev/null; then
  echo "netns_mission: --discovery $MODE needs nftables (nft) to block multicast; skipped"
  exit 77
fi
# The simulator's camera crosses UDP here (on a MAV it stays on board): the QoS XML asks for 4 MB
# socket buffers, which the kernel caps at net.core.rmem_max / wmem_max (212 KB on a stock host,
# where a container then gets a few images per second and fails its pre-flight checks). Raised
# for the run if lower, and restored afterwards.
RMEM_WAS="$(sysctl -n net.core.rmem_max 2> /dev/null || echo 0)"
WMEM_WAS="$(sysctl -n net.core.wmem_max 2> /dev/null || echo 0)"
restore_buffers() {
  if ((RMEM_WAS < 4194304)); then sysctl -qw net.core.rmem_max="$RMEM_WAS" || true; fi
  if ((WMEM_WAS < 4194304)); then sysctl -qw net.core.wmem_max="$WMEM_WAS" || true; fi
}
if ((RMEM_WAS < 4194304)); then sysctl -qw net.core.rmem_max=4194304 || true; fi
if ((WMEM_WAS < 4194304)); then sysctl -qw net.core.wmem_max=4194304 || true; fi
TAG="mg$$"                      # unique per run: parallel tests and leftovers never clash
BR="br$TAG"
NODES=(sim mav1 mav2)
WORK="$(mktemp -d)"
cleanup() {
  for n in "${NODES[@]}"; do ip netns del "${TAG}_$n" 2> /dev/null || true; done
  ip link del "$BR" 2> /dev/null || true
  rm -rf "$WORK"
  restore_buffers
}
trap cleanup EXIT

# shellcheck source=../../bringup/lib/netns.sh
source "$SRC/bringup/lib/netns.sh"
if ! netns_bridge "$BR" 2> /dev/null; then
  echo "netns_mission: cannot create a bridge (no CAP_NET_ADMIN here); skipped"
  exit 77
fi
NETNS_FIRST=1 netns_nodes "$TAG" "$BR" "10.77.$(( $$ % 200 ))" "${NODES[@]}"
ADDRS=("${NETNS_ADDRS[@]}")
for k in "${!NODES[@]}"; do
  n="${NODES[$k]}"
  ns="${TAG}_$n"
  # With peers or a server, every namespace drops outgoing IP multicast: the run can only succeed
  # over unicast discovery (BLOCK_MULTICAST=1 does it in simple mode too: the negative control).
  if [[ "$MODE" != simple || "${BLOCK_MULTICAST:-0}" == 1 ]]; then
    ip netns exec "$ns" nft add table ip magpie
    ip netns exec "$ns" nft add chain ip magpie out '{ type filter hook output priority 0; }'
    ip netns exec "$ns" nft add rule ip magpie out ip daddr 224.0.0.0/4 counter drop
  fi
  echo "netns_mission: $n in namespace $ns at ${ADDRS[$k]}"
done

# The simulator (and the report) in its namespace; each MAV's container in its own. At 1.5x real
# time: at 2x one CI run starved the containers (7 failed grasps, one object left).
DISCOVERY=(--discovery "$MODE")
case "$MODE" in
  simple) ;;
  peers) DISCOVERY+=(--discovery-peers "$(IFS=,; echo "${ADDRS[*]}")") ;;
  server) DISCOVERY+=(--discovery-server "${ADDRS[0]}:11811") ;;  # in the simulator's namespace
  *) echo "netns_mission: unknown discovery mode '$MODE'"; exit 2 ;;
esac
echo "netns_mission: discovery ${DISCOVERY[*]}"
status=0
ip netns exec "${TAG}_sim" "$BUILD/bin/magpie_mission" \
  --scenario "$SRC/bringup/scenarios/crossing.yaml" --processes --speed 1.5 --quiet \
  --launcher "ip netns exec ${TAG}_{id}" "${DISCOVERY[@]}" \
  --report "$WORK/report.json" || status=$?
cat "$WORK/report.json" 2> /dev/null || true
if [[ "$status" != 0 ]]; then
  echo "netns_mission: magpie_mission exited $status (0 = all delivered)"
  exit 1
fi
if [[ "$MODE" != simple || "${BLOCK_MULTICAST:-0}" == 1 ]]; then
  for n in "${NODES[@]}"; do  # the multicast the block dropped (none would mean no test)
    echo "netns_mission: $n dropped $(ip netns exec "${TAG}_$n" nft list chain ip magpie out | grep -o 'packets [0-9]*')"
  done
fi
grep -q '"outcome": "all_delivered"' "$WORK/report.json"
grep -q '"collisions": 0' "$WORK/report.json"
echo "netns_mission: all delivered across three network namespaces ($MODE discovery)"
