#!/usr/bin/env bash
# ROS 2 decoder cross-check (test only): installs Foxglove's ROS 2 IDL parser and CDR reader
# from the npm registry by name (once, into the build tree), dumps sample messages with our
# generated types, and decodes them from idl/ alone.
#   test/interop/ros2_decode.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) when node/npm are missing or the registry cannot be reached.
set -euo pipefail
BUILD="$1"
SRC="$2"
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  echo "ros2_decode: node and npm needed (Debian nodejs, npm); skipped"
  exit 77
fi
NODE_DIR="$BUILD/interop_node"
mkdir -p "$NODE_DIR"
if [[ ! -d "$NODE_DIR/node_modules/@foxglove/rosmsg2-serialization" ]]; then
  if ! (cd "$NODE_DIR" && npm install --no-audit --no-fund --silent \
          @foxglove/ros2idl-parser@0 @foxglove/rosmsg2-serialization@2 > npm.log 2>&1); then
    echo "ros2_decode: npm install failed (registry unreachable?), see $NODE_DIR/npm.log; skipped"
    exit 77
  fi
fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
"$BUILD/bin/magpie_dump_cdr" "$OUT"
MAGPIE_NODE_MODULES="$NODE_DIR/node_modules" node "$SRC/test/interop/ros2_decode.mjs" "$SRC/idl" "$OUT"
