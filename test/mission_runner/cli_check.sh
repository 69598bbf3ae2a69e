#!/usr/bin/env bash
# magpie_mission refuses bad command-line values before any simulation: a usage error (exit 2)
# naming the option, the expected value and what it got; a report or plot path that cannot be
# written is a configuration error (exit 1) before the run, not a report lost after it.
#   test/mission_runner/cli_check.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
MISSION=("$BUILD/bin/magpie_mission" --scenario "$SRC/bringup/scenarios/crossing.yaml")
fail=0
expect() {  # expect RC REGEX ARGS...
  local rc_want="$1" regex="$2"
  shift 2
  local out rc
  out="$(timeout 20 "${MISSION[@]}" "$@" 2>&1)"
  rc=$?
  if [[ "$rc" != "$rc_want" ]] || ! grep -Eq -e "$regex" <<< "$out"; then
    echo "cli_check: FAIL: magpie_mission $*: expected exit $rc_want and '$regex', got exit $rc:"
    echo "$out" | tail -n 5
    fail=1
  fi
}
expect 2 "--seed: expected a seed, an integer >= 0, got 'abc'" --seed abc
expect 2 "--seed: expected .* got '-3'" --seed -3
expect 2 "--domain: expected a DDS domain id in \[0, 232\], got 'abc'" --domain abc
expect 2 "--domain: expected .* got '300'" --domain 300
expect 2 "--time-limit: expected a simulated time in \[0.001, 1e6\] s, got '1e12'" --time-limit 1e12
expect 2 "--time-limit: expected .* got '10s'" --time-limit 10s
expect 2 "--camera-rate: expected a rate in \[0, 1000\] Hz, got 'fast'" --camera-rate fast
expect 2 "--speed: expected max or a factor > 0, got '0'" --speed 0
expect 2 "--link-loss: expected a probability in \[0, 1\], got '1.5'" --link-loss 1.5
expect 2 "--link-latency-ms: expected a latency in \[0, 60000\] ms, got 'nan'" --link-latency-ms nan
expect 2 "--view: expected a TCP port in \[0, 65535\] \(0: any free\), got '70000'" --view 70000
expect 2 "--discovery: expected simple, peers or server, got 'mdns'" --discovery mdns
expect 2 "--discovery peers needs --processes" --discovery peers
expect 2 "--discovery-peers: expected IPv4 addresses .* got 'mav2'" --processes --discovery peers --discovery-peers 10.0.0.1,mav2
expect 2 "--discovery-server needs --discovery server" --processes --discovery-server 10.0.0.1
expect 1 "--discovery-server: port '0', expected 1..65535" --processes --discovery server --discovery-server 127.0.0.1:0
expect 1 "--report /nonexistent_dir/r.json: cannot write there" --report /nonexistent_dir/r.json
expect 1 "--plot /nonexistent_dir/p.png: cannot write there" --plot /nonexistent_dir/p.png
[[ "$fail" == 0 ]] && echo "cli_check: every bad value refused before the run, naming the option"
exit "$fail"
