magpie_add_gtest(magpie_test_sim_world
  SOURCES
    fcu_failsafe_test.cpp
    geodesy_test.cpp
    multicopter_test.cpp
    scenario_test.cpp
    sensors_test.cpp
    world_test.cpp
  LIBS magpie_sim_world magpie_common ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_test_sim_world SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
