# Multi-host deployment on one machine: sim and MAV containers in separate network namespaces.
add_test(NAME NetnsMission.SimAndContainersInSeparateNamespacesCompleteAMission
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns_mission.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(NetnsMission.SimAndContainersInSeparateNamespacesCompleteAMission PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS "scenario;netns" RUN_SERIAL TRUE)
