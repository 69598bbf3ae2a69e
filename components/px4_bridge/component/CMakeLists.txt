# The px4_bridge component: DDS adapter around magpie_px4 (the companion's side of PX4's
# uXRCE-DDS interface).
magpie_add_library(magpie_px4_bridge_adapter
  SOURCES src/px4_bridge_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_px4)
magpie_add_component_plugin(magpie_px4_bridge SOURCES src/plugin.cpp LIBS magpie_px4_bridge_adapter)
