# The simulator as a component (SimBridge) and the standalone magpie_sim executable.
magpie_add_library(magpie_sim_bridge
  SOURCES src/sim_bridge.cpp
  PUBLIC_LIBS magpie_runtime magpie_sim_world magpie_sim_render ${OpenCV_LIBS})
magpie_add_component_plugin(magpie_sim_component SOURCES src/plugin.cpp LIBS magpie_sim_bridge)
magpie_add_executable(magpie_sim SOURCES src/sim_main.cpp LIBS magpie_sim_bridge)
target_compile_definitions(magpie_sim PRIVATE
  MAGPIE_DEFAULT_QOS="${MAGPIE_SOURCE_DIR}/bringup/qos_profiles.xml")
