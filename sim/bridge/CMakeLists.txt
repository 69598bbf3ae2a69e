# The simulator as a component (SimBridge) and the standalone magpie_sim executable.
# The emulated PX4 commander (`fcu: px4`): pure, no DDS (test/px4).
magpie_add_library(magpie_sim_px4
  SOURCES src/px4_commander.cpp
  PUBLIC_LIBS magpie_sim_world magpie_px4)
magpie_add_library(magpie_sim_bridge
  SOURCES src/sim_bridge.cpp
  PUBLIC_LIBS magpie_runtime magpie_sim_world magpie_sim_render magpie_sim_px4 ${OpenCV_LIBS})
magpie_add_component_plugin(magpie_sim_component SOURCES src/plugin.cpp LIBS magpie_sim_bridge)
magpie_add_executable(magpie_sim SOURCES src/sim_main.cpp LIBS magpie_sim_bridge)
target_compile_definitions(magpie_sim PRIVATE
  MAGPIE_DEFAULT_QOS="${MAGPIE_SOURCE_DIR}/bringup/qos_profiles.xml")
