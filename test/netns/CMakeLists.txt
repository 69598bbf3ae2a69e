# Multi-host deployment on one machine: sim and MAV containers in separate network namespaces,
# once per discovery mode (magpie_mission --discovery).
foreach(mode simple peers server)
  if(mode STREQUAL "simple")
    set(name NetnsMission.SimAndContainersInSeparateNamespacesCompleteAMission)
  else()
    set(name NetnsMission.DiscoveryMode_${mode})
  endif()
  add_test(NAME ${name}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns_mission.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR} ${mode})
  set_tests_properties(${name} PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS "scenario;netns" RUN_SERIAL TRUE)
endforeach()
