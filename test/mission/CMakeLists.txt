magpie_add_gtest(magpie_test_mission_logic
  SOURCES servoing_test.cpp claims_test.cpp mission_logic_test.cpp takeover_test.cpp drop_point_test.cpp
  LIBS magpie_mission_logic ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_test_mission_logic SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

# The mission flying the simulator's hexacopter model (needs the sim world library).
if(TARGET magpie_sim_world)
  magpie_add_gtest(magpie_test_mission_dynamics
    SOURCES mission_dynamics_test.cpp
    LIBS magpie_mission_logic magpie_sim_world)
endif()
