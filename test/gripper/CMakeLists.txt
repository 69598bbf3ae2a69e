magpie_add_gtest(magpie_test_gripper
  SOURCES hall_contact_test.cpp gripper_component_test.cpp
  LIBS magpie_gripper_component magpie_gripper_logic magpie_sim_world
  TIMEOUT 60)
