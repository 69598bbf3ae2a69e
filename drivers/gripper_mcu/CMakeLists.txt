# Gripper MCU (docs/hardware.md, "Gripper MCU"): the serial protocol and the host's link logic
# (pure, no DDS, no termios), the driver component and its plugin, and the fuzz tool.
# The plugin is magpie_gripper_mcu (the name container configs use); the pure library is
# magpie_gripper_mcu_logic, as components/gripper's magpie_gripper / magpie_gripper_logic.
magpie_add_library(magpie_gripper_mcu_logic
  SOURCES src/protocol.cpp src/link.cpp src/fuzz.cpp)

magpie_add_executable(magpie_fuzz_gripper_mcu
  SOURCES tools/fuzz_gripper_mcu.cpp
  LIBS magpie_gripper_mcu_logic)

add_subdirectory(component)
