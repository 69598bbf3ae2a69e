#!/usr/bin/env bash
# The whole test suite: set-up (Debian packages, build), then every gtest through ctest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MAGPIE_BUILD_DIR:-$ROOT/build}"
bash "$ROOT/bringup/setup.sh"
ctest --test-dir "$BUILD" --output-on-failure -j "${MAGPIE_JOBS:-$(nproc)}" "$@"
