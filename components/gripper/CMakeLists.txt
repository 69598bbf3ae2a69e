# gripper: EPM pulse spacing and Hall-sensor contact inference. The pure logic (HallContact,
# PulseQueue) is its own library, unit-tested without DDS; the adapter is a static library tests
# construct directly; and its plugin.
magpie_add_library(magpie_gripper_logic SOURCES src/hall_contact.cpp)
magpie_add_library(magpie_gripper_component
  SOURCES src/gripper_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_gripper_logic)
magpie_add_component_plugin(magpie_gripper SOURCES src/plugin.cpp LIBS magpie_gripper_component)
