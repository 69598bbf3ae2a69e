#!/usr/bin/env bash
# The bytes each agent puts on the shared link (issue 19 "traffic budget"): the simulator and each
# MAV's container in its own network namespace (veth pairs on a bridge, as test/netns), the
# scenario flown with magpie_mission --processes, and per MAV namespace an nftables counter of
# the IPv4 bytes it sends to anything but the simulator's address: the other MAVs (unicast user
# data, acknowledgements, discovery) and multicast (discovery). The simulator's sensor and
# command traffic (which on a real MAV stays on board) is counted apart. Prints one table row
# per scenario: agents, simulated and wall seconds, team bytes per second per agent (mean and
# max, per wall second: discovery and heartbeats run on wall time), and the simulator's link.
#   bash eval/traffic/team_traffic.sh BUILD_DIR SOURCE_DIR SECONDS SCENARIO [SCENARIO...]
#     SECONDS: simulated time to fly each scenario (--time-limit)
#   MAGPIE_MISSION_ARGS: extra magpie_mission arguments (e.g. "--discovery server ...")
# Needs root, iproute2 and nftables.
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
SECONDS_SIM="$3"
shift 3
if [[ "$(id -u)" != 0 ]] || ! command -v ip > /dev/null || ! command -v nft > /dev/null; then
  echo "team_traffic: needs root, iproute2 and nftables" >&2
  exit 77
fi
if (($(sysctl -n net.core.rmem_max) < 4194304)); then
  echo "team_traffic: net.core.rmem_max is below 4 MB: the simulator's camera images may not reach" \
    "the containers (docs/qos.md); raise it (sysctl -w net.core.rmem_max=4194304)" >&2
fi
# shellcheck source=../../bringup/lib/netns.sh
source "$SRC/bringup/lib/netns.sh"
echo "| scenario | agents | sim s | wall s | team B/s per agent, mean | max | simulator link B/s per agent (not team traffic) |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for SCENARIO in "$@"; do
  TAG="tt$$"
  BR="br$TAG"
  mapfile -t IDS < <(sed -n 's/^ *- *{ *id: *\([A-Za-z0-9_]*\).*/\1/p' "$SCENARIO")
  NODES=(sim "${IDS[@]}")
  WORK="$(mktemp -d)"
  cleanup() {
    for n in "${NODES[@]}"; do ip netns del "${TAG}_$n" 2> /dev/null || true; done
    ip link del "$BR" 2> /dev/null || true
    rm -rf "$WORK"
  }
  trap cleanup EXIT
  NET="10.78.$(( $$ % 200 ))"
  SIM_IP="$NET.10"
  netns_bridge "$BR"
  netns_nodes "$TAG" "$BR" "$NET" "${NODES[@]}"
  for n in "${IDS[@]}"; do
    ns="${TAG}_$n"
    ip netns exec "$ns" nft add table ip magpie
    ip netns exec "$ns" nft add chain ip magpie out '{ type filter hook output priority 0; }'
    ip netns exec "$ns" nft add rule ip magpie out oifname lo accept
    ip netns exec "$ns" nft add rule ip magpie out ip daddr "$SIM_IP" counter accept
    ip netns exec "$ns" nft add rule ip magpie out counter
  done
  start=$(date +%s.%N)
  # shellcheck disable=SC2086
  ip netns exec "${TAG}_sim" "$BUILD/bin/magpie_mission" --scenario "$SCENARIO" --processes \
    --speed 1 --quiet --time-limit "$SECONDS_SIM" --launcher "ip netns exec ${TAG}_{id}" \
    --report "$WORK/report.json" ${MAGPIE_MISSION_ARGS:-} > "$WORK/mission.log" 2>&1 || true
  end=$(date +%s.%N)
  sim_s=$(sed -n 's/^ *"sim_time_s": *\([0-9.]*\).*/\1/p' "$WORK/report.json" | head -n 1)
  wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  team=()
  simlink=()
  for n in "${IDS[@]}"; do
    counters=$(ip netns exec "${TAG}_$n" nft list chain ip magpie out | grep -o 'bytes [0-9]*' | awk '{print $2}')
    simlink+=("$(sed -n 1p <<< "$counters")")
    team+=("$(sed -n 2p <<< "$counters")")
  done
  printf '%s\n' "${team[@]}" | awk -v w="$wall" -v s="$(printf '%s\n' "${simlink[@]}" | awk '{t += $1} END {print t}')" \
    -v name="$(basename "$SCENARIO" .yaml)" -v n="${#IDS[@]}" -v sim="${sim_s:-?}" '
    { t += $1; if ($1 > m) m = $1 }
    END { printf "| %s | %d | %s | %s | %.0f | %.0f | %.0f |\n", name, n, sim, w, t / n / w, m / w, s / n / w }'
  cleanup
  trap - EXIT
done
