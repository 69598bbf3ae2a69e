#!/usr/bin/env bash
# magpie_spy, magpie_record and magpie_bridge against a secure live mission (magpie_mission
# --secure, real time) on a domain of its own: with the keystore's tools (spy, recorder) and
# ground (bridge) enclaves they see the team; without a certificate the spy and the bridge see
# nobody; a bad enclave is refused with the file named.
#   test/spy/spy_secure_check.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/reserve_domain.sh"
source "$SRC/test/lib/live_mission.sh"
bash "$SRC/bringup/security/make_keystore.sh" "$OUT/ks" --agents mav1,mav2 > /dev/null
start_live_mission --time-limit 150 --secure --keystore "$OUT/ks"
SPY=("$BUILD/bin/magpie_spy")
fail=0
# The table every second for 25 s (authentication handshakes take a while on a loaded machine:
# each agent's participant may be heard seconds after the first).
timeout 25 "${SPY[@]}" agents --domain "$DOMAIN" --keystore "$OUT/ks" > "$OUT/secure" 2>&1 || true
for id in mav1 mav2; do
  if ! grep -Eq "^$id " "$OUT/secure"; then
    echo "spy_secure_check: FAIL: the tools enclave does not see $id:"; cat "$OUT/secure"; fail=1
  fi
done
# The recorder with the same enclave records the team topic.
timeout 30 "$BUILD/bin/magpie_record" -o "$OUT/secure.mcap" --domain "$DOMAIN" --keystore "$OUT/ks" \
  --topics 'rt/swarm/agent_state' --duration 5 > "$OUT/record" 2>&1 || true
if ! grep -Eq "^ *[1-9][0-9]* recorded .*rt/swarm/agent_state" "$OUT/record"; then
  echo "spy_secure_check: FAIL: magpie_record with the tools enclave recorded no AgentState:"; cat "$OUT/record"; fail=1
fi
# The bridge with the ground enclave offers the team's topics; without one it finds none but its
# own (rt/swarm/mission_command, the operator page's commands).
timeout 30 "$BUILD/bin/magpie_bridge" --port 0 --domain "$DOMAIN" --keystore "$OUT/ks" --duration 8 \
  > "$OUT/bridge" 2>&1 || true
if ! grep -Eq "^magpie_bridge: [1-9][0-9]+ channels" "$OUT/bridge"; then
  echo "spy_secure_check: FAIL: magpie_bridge with the ground enclave offers no channel:"; cat "$OUT/bridge"; fail=1
fi
timeout 30 "$BUILD/bin/magpie_bridge" --port 0 --domain "$DOMAIN" --duration 6 > "$OUT/bridge_plain" 2>&1 || true
if ! grep -Eq "^magpie_bridge: [01] channels" "$OUT/bridge_plain"; then
  echo "spy_secure_check: FAIL: magpie_bridge without a certificate sees the team's topics:"; cat "$OUT/bridge_plain"; fail=1
fi
timeout 20 "${SPY[@]}" agents --once --domain "$DOMAIN" --wait 8 > "$OUT/plain" 2>&1 || true
if grep -Eq "^mav[12] " "$OUT/plain"; then
  echo "spy_secure_check: FAIL: a spy without a certificate sees the team:"; cat "$OUT/plain"; fail=1
fi
if "${SPY[@]}" agents --once --domain "$DOMAIN" --wait 1 --keystore "$OUT/ks" --enclave nope > "$OUT/bad" 2>&1; then
  echo "spy_secure_check: FAIL: a missing enclave was accepted"; fail=1
elif ! grep -q "enclaves/nope: no such enclave in keystore" "$OUT/bad"; then
  echo "spy_secure_check: FAIL: no clear error for a missing enclave:"; cat "$OUT/bad"; fail=1
fi
if ! kill -0 "$MISSION" 2> /dev/null; then
  echo "spy_secure_check: the mission ended before the checks did"; cat "$OUT/mission.log"; fail=1
fi
grep -h "channels" "$OUT/bridge" "$OUT/bridge_plain"
[[ "$fail" == 0 ]] && echo "spy_secure_check: tools enclave sees mav1 and mav2 (spy) and records AgentState (recorder), ground enclave offers the topics (bridge), no certificate sees nobody, a bad enclave is named: all good"
exit "$fail"
