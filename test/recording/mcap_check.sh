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
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  echo "mcap_check: node and npm needed (Debian nodejs, npm); skipped"
  exit 77
fi
NODE_DIR="$BUILD/recording_node"
mkdir -p "$NODE_DIR"
PACKAGES=(@mcap/core@2 @mcap/nodejs@1 @foxglove/wasm-zstd@1 @foxglove/wasm-lz4@1)
installed=1
for p in "${PACKAGES[@]}"; do
  [[ -d "$NODE_DIR/node_modules/${p%@*}" ]] || installed=0
done
if [[ $installed == 0 ]]; then
  if ! (cd "$NODE_DIR" && npm install --no-audit --no-fund --silent "${PACKAGES[@]}" \
          > npm.log 2>&1); then
    echo "mcap_check: npm install failed (registry unreachable?), see $NODE_DIR/npm.log; skipped"
    exit 77
  fi
fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
"$BUILD/bin/magpie_mcap_write_sample" "$OUT"
MAGPIE_NODE_MODULES="$NODE_DIR/node_modules" node "$SRC/test/recording/mcap_check.mjs" "$OUT"
