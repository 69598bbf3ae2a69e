# The gripper MCU driver on DDS: a static library tests construct directly, and its plugin
# magpie_gripper_mcu (container configs: `plugin: magpie_gripper_mcu`).
magpie_add_library(magpie_gripper_mcu_component
  SOURCES src/gripper_mcu_component.cpp src/serial_port.cpp
  PUBLIC_LIBS magpie_runtime magpie_gripper_mcu_logic
  PRIVATE_LIBS Threads::Threads)
magpie_add_component_plugin(magpie_gripper_mcu SOURCES src/plugin.cpp LIBS magpie_gripper_mcu_component)
