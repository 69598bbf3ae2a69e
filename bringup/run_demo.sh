#!/usr/bin/env bash
# The runtime demo: three
# MAV containers (bringup/demo/mav{1,2,3}.yaml) as three processes on one DDS domain, discovering each
# other without a master and exchanging heartbeats for DURATION seconds, then stopped with SIGTERM.
#   DURATION  seconds to run (default 10)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MAGPIE_BUILD_DIR:-$ROOT/build}"
DURATION="${DURATION:-10}"
bash "$ROOT/bringup/setup.sh"

LOGS="$BUILD/demo_logs"
mkdir -p "$LOGS"
pids=()
for i in 1 2 3; do
  "$BUILD/bin/magpie_container" "$ROOT/bringup/demo/mav$i.yaml" >"$LOGS/mav$i.out" 2>"$LOGS/mav$i.log" &
  pids+=($!)
done
echo "magpie demo: mav1 mav2 mav3 running for ${DURATION} s (logs in $LOGS)"
sleep "$DURATION"
status=0
for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
echo
printf '%-6s %s\n' "agent" "heartbeats received from each MAV (last count logged)"
for i in 1 2 3; do
  line=""
  for src in mav1 mav2 mav3; do
    n=$(grep -o "heartbeat #[0-9]* from $src/heartbeat" "$LOGS/mav$i.log" | tail -1 | grep -o '#[0-9]*' || true)
    line+="$src:${n:-none} "
  done
  printf 'mav%-3s %s\n' "$i" "$line"
done
for i in 1 2 3; do
  grep -q "mav$i stopped" "$LOGS/mav$i.out" || { echo "mav$i did not stop in order"; status=1; }
  for src in mav1 mav2 mav3; do
    grep -q "from $src/heartbeat" "$LOGS/mav$i.log" || { echo "mav$i never heard $src"; status=1; }
  done
done
[ "$status" -eq 0 ] && echo "magpie demo: every MAV heard every MAV; orderly shutdown"
exit "$status"
