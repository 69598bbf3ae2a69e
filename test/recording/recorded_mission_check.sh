#!/usr/bin/env bash
# End to end: magpie_record joins the domain of a simulated mission (crossing, small camera
# images), records it, and Foxglove's own readers check the file: @mcap/core reads the summary
# and the messages, and @foxglove/ros2idl-parser + @foxglove/rosmsg2-serialization decode every
# channel's first message from the ros2idl schema stored in the file (what Foxglove does to
# show a ROS 2 MCAP). npm packages are installed by name into the build tree (test only).
#   test/recording/recorded_mission_check.sh BUILD_DIR SOURCE_DIR
# Exits 77 (skipped) when node/npm are missing or the registry cannot be reached.
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/npm_packages.sh"
magpie_npm_install recorded_mission_check "$BUILD/recording_node" \
  @mcap/core@2 @mcap/nodejs@1 @foxglove/wasm-zstd@1 @foxglove/wasm-lz4@1 \
  @foxglove/ros2idl-parser@0 @foxglove/rosmsg2-serialization@2
# A DDS domain no other test holds.
source "$SRC/test/lib/reserve_domain.sh"
OUT="$(mktemp -d)"
REC=""
cleanup() {
  [[ -n "$REC" ]] && kill -9 "$REC" 2> /dev/null || true
  rm -rf "$OUT"
}
trap cleanup EXIT
"$BUILD/bin/magpie_record" -o "$OUT/mission.mcap" --domain "$DOMAIN" \
  --qos "$SRC/bringup/qos_profiles.xml" > "$OUT/record.log" 2>&1 &
REC=$!
"$BUILD/bin/magpie_mission" --scenario "$SRC/bringup/scenarios/crossing.yaml" --domain "$DOMAIN" \
  --speed 4 --time-limit 20 --camera 160x120 --quiet --log-level warn > "$OUT/mission.log" 2>&1 || true
kill -INT "$REC"
status=0
wait "$REC" || status=$?
REC=""
tail -n 3 "$OUT/record.log"
if [[ "$status" != 0 ]]; then
  echo "recorded_mission_check: magpie_record exited $status"
  cat "$OUT/record.log"
  exit 1
fi
MAGPIE_NODE_MODULES="$NODE_MODULES" node "$SRC/test/recording/recorded_mission_check.mjs" \
  "$OUT/mission.mcap"
