# The PX4 interface (issue 17): frames and setpoints, the companion's offboard client, the
# emulated PX4 commander of the simulator, the px4_msgs IDL layout.
magpie_add_gtest(magpie_test_px4
  SOURCES frames_test.cpp offboard_client_test.cpp px4_idl_test.cpp sensors_test.cpp
  LIBS magpie_px4 magpie_msgs)
# px4_bridge on the lockstep executor, a probe playing PX4.
magpie_add_gtest(magpie_test_px4_bridge
  SOURCES px4_bridge_component_test.cpp
  LIBS magpie_px4_bridge_adapter
  TIMEOUT 60)
magpie_add_gtest(magpie_test_px4_commander
  SOURCES px4_commander_test.cpp
  LIBS magpie_sim_px4)

# magpie_mission --fcu px4: the whole system through the PX4 interface (scenario tests).
if(TARGET magpie_mission_runner)
  magpie_add_gtest(magpie_test_px4_mission
    SOURCES px4_mission_test.cpp
    LIBS magpie_mission_runner
    TIMEOUT 900
    LABELS scenario)
  get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
  add_dependencies(magpie_test_px4_mission ${magpie_plugins})
endif()
