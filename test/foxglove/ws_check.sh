#!/usr/bin/env bash
# Foxglove WebSocket cross-check (test only): installs Foxglove's own client library
# (@foxglove/ws-protocol, the FoxgloveClient Foxglove's app uses), the `ws` websocket for Node,
# and Foxglove's ROS 2 message definition parser and CDR reader from the npm registry by name
# (once, into the build tree), then ws_check.mjs starts magpie_test_foxglove_fixture and talks
# to it.
#   test/foxglove/ws_check.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) when node (18 or newer) / npm are missing or the registry cannot be
# reached.
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/npm_packages.sh"
magpie_npm_install ws_check "$BUILD/foxglove_node" \
  @foxglove/ws-protocol@0.8 ws@8 @foxglove/rosmsg@5 @foxglove/rosmsg2-serialization@3
if (( $(node -p 'process.versions.node.split(".")[0]') < 18 )); then
  echo "ws_check: node 18 or newer needed (global fetch); skipped"
  exit 77
fi
FIXTURE="$BUILD/bin/magpie_test_foxglove_fixture"
if [[ ! -x "$FIXTURE" ]]; then
  echo "ws_check: $FIXTURE not built (cmake --build $BUILD --target magpie_test_foxglove_fixture)"
  exit 1
fi
MAGPIE_NODE_MODULES="$NODE_MODULES" node "$SRC/test/foxglove/ws_check.mjs" "$FIXTURE"
