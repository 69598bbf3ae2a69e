magpie_add_gtest(magpie_test_mission_runner
  SOURCES mission_runner_test.cpp
  LIBS magpie_mission_runner
  TIMEOUT 600
  LABELS scenario)
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
add_dependencies(magpie_test_mission_runner ${magpie_plugins})
if(TARGET magpie_mission)
  add_dependencies(magpie_test_mission_runner magpie_mission)  # the SIGINT test runs it
endif()

# --processes mode (paced in wall time, one process per agent): alone on the machine.
magpie_add_gtest(magpie_test_mission_processes
  SOURCES mission_runner_processes_test.cpp
  LIBS magpie_mission_runner
  TIMEOUT 600
  LABELS scenario
  RUN_SERIAL)
add_dependencies(magpie_test_mission_processes ${magpie_plugins})
if(TARGET magpie_container)
  add_dependencies(magpie_test_mission_processes magpie_container)
endif()

# A faulty or malicious team member (claims, a fake agent over the box, NaN odometry, an
# oversized key, a track flood): the team still completes; the report stays valid JSON.
find_package(nlohmann_json 3 REQUIRED)
magpie_add_gtest(magpie_test_faulty_members
  SOURCES faulty_member_test.cpp
  LIBS magpie_mission_runner nlohmann_json::nlohmann_json
  TIMEOUT 600
  LABELS scenario)
add_dependencies(magpie_test_faulty_members ${magpie_plugins})

# Intruders (no certificate, another CA's, another agent's, forged permissions) against a secure
# mission: nothing read or accepted, the team completes; without security the same one reads.
magpie_add_gtest(magpie_test_intruders
  SOURCES intruder_test.cpp
  LIBS magpie_mission_runner nlohmann_json::nlohmann_json
  TIMEOUT 600
  LABELS scenario)
add_dependencies(magpie_test_intruders ${magpie_plugins})

# Bad command-line values are refused before any simulation, naming the option.
add_test(NAME MissionCli.BadValuesAreRefusedBeforeTheRunNamingTheOption
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(MissionCli.BadValuesAreRefusedBeforeTheRunNamingTheOption PROPERTIES TIMEOUT 120)
