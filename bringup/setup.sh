#!/usr/bin/env bash
# Installs what magpie needs from Debian (only what is missing), configures and builds
# incrementally. Used by run_mission.sh, run_tests.sh and .ci/run.
#   MAGPIE_BUILD_DIR  build directory (default: <repo>/build)
#   MAGPIE_JOBS       parallel build jobs (default: number of cores)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MAGPIE_BUILD_DIR:-$ROOT/build}"
JOBS="${MAGPIE_JOBS:-$(nproc)}"

PACKAGES=(
  cmake ninja-build g++ pkg-config ccache
  libfastrtps-dev fastddsgen fastdds-tools
  libeigen3-dev libopencv-dev libceres-dev liboctomap-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libzstd-dev liblz4-dev zlib1g-dev
  libwebsocketpp-dev libasio-dev nlohmann-json3-dev
  libssl-dev openssl
  iproute2 procps nftables
  chromium
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "magpie setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$BUILD" -j "$JOBS"
