#!/usr/bin/env bash
# The main job: the full simulated MBZIRC 2017 Challenge 3 mission with three MAVs (simulator and
# every agent's flight stack in one process, lockstep simulated clock), finishing on its own.
# Writes build/mission_report.json and build/mission_plot.png. Extra arguments go to
# magpie_mission (e.g. --seed 3, --speed 1, --scenario FILE).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MAGPIE_BUILD_DIR:-$ROOT/build}"
bash "$ROOT/bringup/setup.sh"
status=0
"$BUILD/bin/magpie_mission" --scenario "$ROOT/bringup/scenarios/mbzirc2017.yaml" \
  --report "$BUILD/mission_report.json" --plot "$BUILD/mission_plot.png" "$@" || status=$?
echo "report: $BUILD/mission_report.json  plot: $BUILD/mission_plot.png"
exit "$status"
