#!/usr/bin/env bash
# magpie_spy against a live simulated mission (crossing, real time) on a domain of its own:
# list (topics, types, endpoint counts), info, echo (decoded from the type's IDL), --field, hz,
# agents. The spy registers none of our types ahead of time.
#   test/spy/spy_check.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
# A DDS domain no other test holds.
source "$SRC/test/lib/reserve_domain.sh"
source "$SRC/test/lib/live_mission.sh"
start_live_mission --time-limit 120
SPY=("$BUILD/bin/magpie_spy")
fail=0
expect() {  # expect NAME FILE REGEX
  if ! grep -Eq "$3" "$2"; then
    echo "spy_check: FAIL $1: no line matching '$3' in:"
    cat "$2"
    fail=1
  fi
}
"${SPY[@]}" list -v --domain "$DOMAIN" --wait 8 > "$OUT/list" 2>&1 || true
expect "list: team topic" "$OUT/list" "^rt/swarm/agent_state +magpie_msgs::msg::dds_::AgentState_ +2 pub"
expect "list: odometry" "$OUT/list" "^rt/mav1/odometry +nav_msgs::msg::dds_::Odometry_"
expect "list -v: who" "$OUT/list" "pub mav1 +best_effort"
"${SPY[@]}" info rt/mav1/mission_status --domain "$DOMAIN" --wait 4 > "$OUT/info" 2>&1 || true
expect "info: latched" "$OUT/info" "durability: transient_local"
expect "info: participant" "$OUT/info" "participant: mav1"
timeout 20 "${SPY[@]}" echo /mav1/odometry --once --domain "$DOMAIN" --wait 15 > "$OUT/echo" 2>&1 || true
expect "echo: decoded" "$OUT/echo" '^  frame_id: "world"'
expect "echo: nested" "$OUT/echo" "^      x: -?[0-9]"
timeout 20 "${SPY[@]}" echo rt/swarm/agent_state --once --field agent_id --domain "$DOMAIN" --wait 15 > "$OUT/field" 2>&1 || true
expect "echo --field" "$OUT/field" '^"mav[12]"$'
timeout 15 "${SPY[@]}" hz rt/mav1/imu --domain "$DOMAIN" --wait 12 > "$OUT/hz" 2>&1 || true
expect "hz" "$OUT/hz" "^average rate: (19[0-9]|20[0-9])\."
timeout 20 "${SPY[@]}" agents --once --domain "$DOMAIN" --wait 15 > "$OUT/agents" 2>&1 || true
expect "agents: mav1" "$OUT/agents" "^mav1 +(take_off|explore|servo|grasp|deliver|release|land|landed|idle) "
expect "agents: mav2" "$OUT/agents" "^mav2 "
if ! kill -0 "$MISSION" 2> /dev/null; then
  echo "spy_check: the mission ended before the checks did"
  cat "$OUT/mission.log"
  fail=1
fi
[[ "$fail" == 0 ]] && echo "spy_check: list, info, echo, --field, hz and agents against a live mission: all good"
exit "$fail"
