#!/usr/bin/env bash
# The multi-host deployment on one machine: the simulator and each MAV's container run in their
# own Linux network namespace with their own IP (veth pairs on a bridge), discover each other
# over DDS with no master, and complete a small two-MAV mission (magpie_mission --processes).
#   test/netns/netns_mission.sh BUILD_DIR SOURCE_DIR
# Needs root and iproute2 (CI has both); exits 77 (ctest: skipped) without them.
set -euo pipefail
BUILD="$1"
SRC="$2"
if [[ "$(id -u)" != 0 ]] || ! command -v ip > /dev/null; then
  echo "netns_mission: needs root and iproute2 (ip); skipped"
  exit 77
fi
TAG="mg$$"                      # unique per run: parallel tests and leftovers never clash
BR="br$TAG"
NODES=(sim mav1 mav2)
WORK="$(mktemp -d)"
cleanup() {
  for n in "${NODES[@]}"; do ip netns del "${TAG}_$n" 2> /dev/null || true; done
  ip link del "$BR" 2> /dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT

if ! ip link add "$BR" type bridge 2> /dev/null; then
  echo "netns_mission: cannot create a bridge (no CAP_NET_ADMIN here); skipped"
  exit 77
fi
ip link set "$BR" type bridge mcast_snooping 0   # flood DDS discovery multicast to every port
ip link set "$BR" up
i=1
for n in "${NODES[@]}"; do
  ns="${TAG}_$n"
  ip netns add "$ns"
  ip link add "v${TAG}$i" type veth peer name "p${TAG}$i"
  ip link set "v${TAG}$i" master "$BR" up
  ip link set "p${TAG}$i" netns "$ns"
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "10.77.$(( $$ % 200 )).$((10 + i))/24" dev "p${TAG}$i"
  ip -n "$ns" link set "p${TAG}$i" up
  ip -n "$ns" route add 224.0.0.0/4 dev "p${TAG}$i"   # SPDP multicast leaves via the veth
  echo "netns_mission: $n in namespace $ns at 10.77.$(( $$ % 200 )).$((10 + i))"
  i=$((i + 1))
done

# The simulator (and the report) in its namespace; each MAV's container in its own. At 1.5x real
# time: at 2x one CI run starved the containers (7 failed grasps, one object left).
status=0
ip netns exec "${TAG}_sim" "$BUILD/bin/magpie_mission" \
  --scenario "$SRC/bringup/scenarios/crossing.yaml" --processes --speed 1.5 --quiet \
  --launcher "ip netns exec ${TAG}_{id}" --report "$WORK/report.json" || status=$?
cat "$WORK/report.json" 2> /dev/null || true
if [[ "$status" != 0 ]]; then
  echo "netns_mission: magpie_mission exited $status (0 = all delivered)"
  exit 1
fi
grep -q '"outcome": "all_delivered"' "$WORK/report.json"
grep -q '"collisions": 0' "$WORK/report.json"
echo "netns_mission: all delivered across three network namespaces"
