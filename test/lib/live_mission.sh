# Sourced by the shell tests that watch a live simulated mission (the spy checks): after
# reserve_domain.sh, with BUILD and SRC set. Makes OUT (a temporary directory, removed on exit,
# with the mission killed) and provides
#   start_live_mission [MAGPIE_MISSION_ARGS...]
# which starts the crossing scenario at real time with small camera images in the background on
# DOMAIN (MISSION holds its pid; its output goes to $OUT/mission.log). Its agents take off after
# live_mission_start_delay_s (default 45 s), so the team is on the domain for more than a minute
# whatever the stack's speed: the checks need it alive, not flying a particular route.
OUT="$(mktemp -d)"
MISSION=""
live_mission_start_delay_s="${live_mission_start_delay_s:-45}"
_live_mission_cleanup() {
  [[ -n "$MISSION" ]] && kill -9 "$MISSION" 2> /dev/null || true
  rm -rf "$OUT"
}
trap _live_mission_cleanup EXIT
start_live_mission() {
  cat > "$OUT/agents.yaml" << YAML
include: $SRC/bringup/common.yaml
components:
  mission:
    parameters:
      start_delay_s: $live_mission_start_delay_s
YAML
  "$BUILD/bin/magpie_mission" --scenario "$SRC/bringup/scenarios/crossing.yaml" --domain "$DOMAIN" \
    --speed 1 --camera 160x120 --quiet --log-level warn --agent-config "$OUT/agents.yaml" "$@" \
    > "$OUT/mission.log" 2>&1 &
  MISSION=$!
}
