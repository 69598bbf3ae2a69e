#!/usr/bin/env bash
# The bridge on a live simulated mission (test only): installs Foxglove's WebSocket client
# (@foxglove/ws-protocol + ws), Foxglove's ROS 2 IDL parser and CDR reader, and playwright-core
# from the npm registry by name (once, into the build tree); bridge_check.mjs runs
# `magpie_mission --view 0` on two_agents_small, reads it as Foxglove would, then drives the
# operator page in Debian's Chromium and clicks "return and land all".
#   test/bridge/bridge_check.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) when node / npm / chromium are missing or the registry cannot be
# reached.
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/npm_packages.sh"
magpie_npm_install bridge_check "$BUILD/bridge_node" \
  @foxglove/ws-protocol@0.8 ws@8 @foxglove/ros2idl-parser@0 \
  @foxglove/rosmsg2-serialization@3 playwright-core@1
CHROMIUM="${MAGPIE_CHROMIUM:-/usr/bin/chromium}"
if [[ ! -x "$CHROMIUM" ]]; then
  echo "bridge_check: $CHROMIUM missing (Debian chromium, installed by bringup/setup.sh); skipped"
  exit 77
fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
MAGPIE_NODE_MODULES="$NODE_MODULES" MAGPIE_CHROMIUM="$CHROMIUM" \
  node "$SRC/test/bridge/bridge_check.mjs" "$BUILD/bin/magpie_mission" \
  "$SRC/bringup/scenarios/two_agents_small.yaml" "$OUT"
