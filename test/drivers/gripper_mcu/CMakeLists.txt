# The gripper MCU driver against an emulator of the MCU's firmware (docs/hardware.md, "Gripper
# MCU"): the emulator (pure firmware logic + a pty transport) is a test library.
magpie_add_library(magpie_gripper_mcu_emulator
  SOURCES mcu_firmware.cpp pty_mcu.cpp
  PUBLIC_LIBS magpie_gripper_mcu_logic Threads::Threads)
target_include_directories(magpie_gripper_mcu_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Codec, parser fuzz (10^5 inputs), link logic on a fake clock: no threads, no DDS.
magpie_add_gtest(magpie_test_gripper_mcu
  SOURCES protocol_test.cpp link_test.cpp
  LIBS magpie_gripper_mcu_logic magpie_gripper_mcu_emulator
  TIMEOUT 120)

# The driver component in a container, against the emulator over a pty (wall clock).
magpie_add_gtest(magpie_test_gripper_mcu_component
  SOURCES component_test.cpp
  LIBS magpie_gripper_mcu_component magpie_gripper_mcu_emulator magpie_runtime
  TIMEOUT 120)
add_dependencies(magpie_test_gripper_mcu_component magpie_gripper_mcu)

# Frame arrival -> decoded state (pure), and -> gripper/raw received, through the pty.
magpie_add_benchmark(magpie_bench_gripper_mcu
  SOURCES bench_gripper_mcu.cpp
  LIBS magpie_gripper_mcu_component magpie_gripper_mcu_emulator magpie_runtime)
add_dependencies(magpie_bench_gripper_mcu magpie_gripper_mcu)
target_compile_definitions(magpie_bench_gripper_mcu PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
