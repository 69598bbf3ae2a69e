magpie_add_gtest(magpie_test_sim_world
  SOURCES
    geodesy_test.cpp
    multicopter_test.cpp
    scenario_test.cpp
    sensors_test.cpp
  LIBS magpie_sim_world magpie_common)
