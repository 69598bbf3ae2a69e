#!/usr/bin/env bash
# MCAP cross-check (test only): installs Foxglove's official TypeScript MCAP reader and the zstd
# and lz4 decompressors it is given (WebAssembly builds of the C libraries) from the npm registry
# by name (once, into the build tree), writes sample files with magpie_mcap_write_sample and
# reads them with mcap_check.mjs.
#   test/recording/mcap_check.sh BUILD_DIR SOURCE_DIR
# Exits 77 (ctest: skipped) when node/npm are missing or the registry cannot be reached.
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/npm_packages.sh"
magpie_npm_install mcap_check "$BUILD/recording_node" \
  @mcap/core@2 @mcap/nodejs@1 @foxglove/wasm-zstd@1 @foxglove/wasm-lz4@1
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
"$BUILD/bin/magpie_mcap_write_sample" "$OUT"
MAGPIE_NODE_MODULES="$NODE_MODULES" node "$SRC/test/recording/mcap_check.mjs" "$OUT"
