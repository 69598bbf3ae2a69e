#!/usr/bin/env bash
# Fast DDS issue 3296: a Fast DDS 2.9.1 participant that has not registered a type crashes when
# it discovers a writer announcing that type's TypeObject with a sequence of structs, and so does
# fast-discovery-server. magpie's types carry no type objects (cmake/MagpieIdl.cmake); this test
# shows that peers survive a running mission:
#   1. a fast-discovery-server, a bare participant (none of our types) and a two-MAV mission in
#      --processes mode, all clients of that server (ROS_DISCOVERY_SERVER, as ROS 2 sets it):
#      the mission delivers everything, the bare participant discovers the mission's writers
#      through the server, and both are still alive at the end;
#      and none of the mission's writers announced a type object;
#   2. negative control: a writer announcing PositionReference's TypeObject (generated with
#      -typeobject, a test-only copy) is flagged by the same check and crashes the bare
#      participant or the server (else this test could not tell).
#   test/interop/typeobject_crash_test.sh BUILD_DIR SOURCE_DIR
# Exit 77 (skipped) without fast-discovery-server (Debian fastdds-tools).
set -euo pipefail
BUILD="$1"
SRC="$2"
SERVER_BIN="$(command -v fast-discovery-server || true)"
if [[ -z "$SERVER_BIN" ]]; then
  echo "typeobject_crash_test: fast-discovery-server not found (apt-get install fastdds-tools); skipped"
  exit 77
fi
# A DDS domain no other test holds.
source "$SRC/test/lib/reserve_domain.sh"
WORK="$(mktemp -d)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -9 "$p" 2> /dev/null || true; done
  rm -rf "$WORK"
}
trap cleanup EXIT

start_server() {  # start_server PORT LOG -> pid in SERVER
  "$SERVER_BIN" -i 0 -l 127.0.0.1 -p "$1" > "$2" 2>&1 &
  SERVER=$!
  PIDS+=("$SERVER")
  sleep 1  # the server must listen before clients announce; it prints nothing machine-readable
}

# --- 1. A mission with a bare participant and a discovery server --------------------------------
PORT=$((30000 + DOMAIN * 10 + $$ % 10))
start_server "$PORT" "$WORK/server.log"
# A super client (as ros2 CLI tools run) is told about every endpoint, not only matching ones;
# it talks to the server only, so what it discovers came through the server.
"$BUILD/bin/magpie_bare_participant" --domain "$DOMAIN" --seconds 25 --min-writers 20 \
  --no-typeobject --server "127.0.0.1:$PORT" > "$WORK/bare.log" 2>&1 &
BARE=$!
PIDS+=("$BARE")
status=0
ROS_DISCOVERY_SERVER="127.0.0.1:$PORT" "$BUILD/bin/magpie_mission" --scenario "$SRC/bringup/scenarios/crossing.yaml" --processes \
  --speed 4 --quiet --domain "$DOMAIN" --log-level warn --report "$WORK/report.json" \
  > "$WORK/mission.log" 2>&1 &
MISSION=$!
PIDS+=("$MISSION")
# The spy on the discovery-server setup: a super client of the server sees the team.
"$BUILD/bin/magpie_spy" agents --once --domain "$DOMAIN" --server "127.0.0.1:$PORT" --wait 20 \
  > "$WORK/spy.log" 2>&1 || true
wait "$MISSION" || status=$?
bare_status=0
wait "$BARE" || bare_status=$?
cat "$WORK/bare.log"
tail -n 5 "$WORK/mission.log"
fail=0
if [[ "$status" != 0 ]]; then
  echo "typeobject_crash_test: the mission on the discovery server exited $status (0 = all delivered)"
  fail=1
fi
if [[ "$bare_status" != 0 ]]; then
  echo "typeobject_crash_test: the bare participant exited $bare_status (139 = segfault; 1 = too few writers or a writer announced a type object)"
  fail=1
fi
if ! kill -0 "$SERVER" 2> /dev/null; then
  echo "typeobject_crash_test: fast-discovery-server died during the mission:"
  cat "$WORK/server.log"
  fail=1
fi
grep -q "rt/mav1/position_reference" "$WORK/bare.log" || {
  echo "typeobject_crash_test: the bare participant never discovered rt/mav1/position_reference"
  fail=1
}
cat "$WORK/spy.log"
grep -Eq "^mav1 " "$WORK/spy.log" || {
  echo "typeobject_crash_test: magpie_spy --server did not see mav1 through the discovery server"
  fail=1
}
kill "$SERVER" 2> /dev/null || true
[[ "$fail" == 0 ]] || exit 1
echo "typeobject_crash_test: mission all delivered on the discovery server; bare participant and server survived"

# --- 2. Negative control: a writer that announces a type object of that shape does crash them --
# (PositionReference generated with -typeobject, registered under its ROS 2 type name.)
"$BUILD/bin/magpie_bare_participant" --domain "$DOMAIN" --seconds 8 --min-writers 0 \
  > "$WORK/victim.log" 2>&1 &
VICTIM=$!
PIDS+=("$VICTIM")
"$BUILD/bin/magpie_bare_participant" --domain "$DOMAIN" --seconds 5 --min-writers 0 \
  --announce-typeobject > "$WORK/announcer.log" 2>&1 || true
victim_status=0
wait "$VICTIM" || victim_status=$?
PORT2=$((PORT + 5))
start_server "$PORT2" "$WORK/server2.log"
ROS_DISCOVERY_SERVER="127.0.0.1:$PORT2" "$BUILD/bin/magpie_bare_participant" --domain "$DOMAIN" \
  --seconds 5 --min-writers 0 --announce-typeobject > "$WORK/announcer2.log" 2>&1 || true
server_alive=1
kill -0 "$SERVER" 2> /dev/null || server_alive=0
cat "$WORK/announcer.log"
echo "typeobject_crash_test: negative control: bare participant exited $victim_status (139 = segfault), server alive: $server_alive"
grep -q "TYPEOBJECT" "$WORK/announcer.log" || {
  echo "typeobject_crash_test: the announcer's type object was not seen: the check is blind"
  exit 1
}
if [[ "$victim_status" == 0 && "$server_alive" == 1 ]]; then
  echo "typeobject_crash_test: the negative control crashed nothing: this test cannot see the hazard"
  exit 1
fi
echo "typeobject_crash_test: passed"
