#!/usr/bin/env bash
# Flies one scenario over a range of seeds and prints the docs/results.md table (one row per
# seed, then the totals): the "seeds 1-20" figure of the full mission.
#   bash bringup/run_seeds.sh [FIRST [LAST [SCENARIO [OUT_DIR [MISSION_ARGS...]]]]]
# MISSION_ARGS go to every magpie_mission run (e.g. --link-loss 0.3 --link-latency-ms 100).
# defaults: seeds 1-20, bringup/scenarios/mbzirc2017.yaml, $BUILD/seeds/. Each seed's report
# JSON and log are kept in OUT_DIR. Runs one mission at a time (each uses the whole machine);
# about 20 x 75 s on 2 cores. Exit 0 when every run delivered everything without a collision.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MAGPIE_BUILD_DIR:-$ROOT/build}"
FIRST="${1:-1}"
LAST="${2:-20}"
SCENARIO="${3:-$ROOT/bringup/scenarios/mbzirc2017.yaml}"
OUT="${4:-$BUILD/seeds}"
EXTRA=("${@:5}")
mkdir -p "$OUT"

field() {  # field FILE KEY -> the first scalar value of "KEY" in the report JSON
  sed -n "s/^ *\"$2\": *\"\{0,1\}\([^\",]*\)\"\{0,1\},\{0,1\}$/\1/p" "$1" | head -n 1
}

echo "| seed | outcome | delivered | sim time [s] | wall time [s] | collisions | crashes | min separation [m] | failed grasps |"
echo "|---:|---|---:|---:|---:|---:|---:|---:|---:|"
total=0 delivered=0 collisions=0 runs=0 complete=0
for seed in $(seq "$FIRST" "$LAST"); do
  report="$OUT/seed_$seed.json"
  rm -f "$report"
  "$BUILD/bin/magpie_mission" --scenario "$SCENARIO" --seed "$seed" --report "$report" --quiet \
    "${EXTRA[@]}" > "$OUT/seed_$seed.log" 2>&1 || true
  if [[ ! -s "$report" ]]; then
    echo "| $seed | no report (see $OUT/seed_$seed.log) | | | | | | | |"
    runs=$((runs + 1))
    continue
  fi
  n_total=$(field "$report" objects_total)
  n_delivered=$(field "$report" objects_delivered)
  n_collisions=$(field "$report" collisions)
  failed=$(grep -o '"failed_grasps": [0-9]*' "$report" | awk '{s += $2} END {print s + 0}')
  printf '| %s | %s | %s/%s | %s | %s | %s | %s | %s | %s |\n' "$seed" \
    "$(field "$report" outcome)" "$n_delivered" "$n_total" "$(field "$report" sim_time_s)" \
    "$(field "$report" wall_time_s)" "$n_collisions" "$(field "$report" crashes)" \
    "$(field "$report" min_separation_m)" "$failed"
  total=$((total + n_total))
  delivered=$((delivered + n_delivered))
  collisions=$((collisions + n_collisions))
  runs=$((runs + 1))
  [[ "$n_delivered" == "$n_total" && "$n_collisions" == 0 ]] && complete=$((complete + 1))
done
percent=$(awk -v d="$delivered" -v t="$total" 'BEGIN {printf "%.1f", (t > 0 ? 100 * d / t : 0)}')
echo
echo "$runs runs: $delivered/$total objects delivered ($percent %), $collisions collisions," \
  "$complete runs complete without a collision"
[[ "$complete" == "$runs" ]]
