#!/usr/bin/env bash
# magpie_spy against a secure live mission (magpie_mission --secure, real time) on a domain of
# its own: with the keystore's tools enclave it sees the team; without a certificate it sees
# nobody; a bad enclave is refused with the file named.
#   test/spy/spy_secure_check.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
source "$SRC/test/lib/reserve_domain.sh"
OUT="$(mktemp -d)"
MISSION=""
cleanup() {
  [[ -n "$MISSION" ]] && kill -9 "$MISSION" 2> /dev/null || true
  rm -rf "$OUT"
}
trap cleanup EXIT
bash "$SRC/bringup/security/make_keystore.sh" "$OUT/ks" --agents mav1,mav2 > /dev/null
"$BUILD/bin/magpie_mission" --scenario "$SRC/bringup/scenarios/crossing.yaml" --domain "$DOMAIN" \
  --speed 1 --time-limit 90 --camera 160x120 --quiet --log-level warn --secure --keystore "$OUT/ks" \
  > "$OUT/mission.log" 2>&1 &
MISSION=$!
SPY=("$BUILD/bin/magpie_spy")
fail=0
timeout 45 "${SPY[@]}" agents --once --domain "$DOMAIN" --wait 30 --keystore "$OUT/ks" > "$OUT/secure" 2>&1 || true
for id in mav1 mav2; do
  if ! grep -Eq "^$id " "$OUT/secure"; then
    echo "spy_secure_check: FAIL: the tools enclave does not see $id:"; cat "$OUT/secure"; fail=1
  fi
done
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
[[ "$fail" == 0 ]] && echo "spy_secure_check: tools enclave sees mav1 and mav2, no certificate sees nobody, a bad enclave is named: all good"
exit "$fail"
