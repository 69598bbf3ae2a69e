#!/usr/bin/env bash
# ROS 2 decoder cross-check (test only): installs Foxglove's ROS 2 IDL parser and CDR reader
# from the npm registry by name (once, into the build tree), dumps sample messages with our
# generated types, and decodes them from idl/ alone.
#   test/interop/ros2_decode.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) when node/npm are missing or the registry cannot be reached.
set -euo pipefail
BUILD="$1"
SRC="$2"
source "$SRC/test/lib/npm_packages.sh"
magpie_npm_install ros2_decode "$BUILD/interop_node" @foxglove/ros2idl-parser@0 \
  @foxglove/rosmsg2-serialization@2
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
"$BUILD/bin/magpie_dump_cdr" "$OUT"
MAGPIE_NODE_MODULES="$NODE_MODULES" node "$SRC/test/interop/ros2_decode.mjs" "$SRC/idl" "$OUT"
