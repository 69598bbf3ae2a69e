# The bridge's DDS side: Bridge (discovery, pass-through readers on demand, the team view, the
# MissionCommand writer) on the Foxglove WebSocket server, its component plugin
# (magpie_bridge_component) and the standalone command magpie_bridge.
magpie_add_library(magpie_bridge_dds
  SOURCES src/bridge.cpp src/bridge_component.cpp
  PUBLIC_LIBS magpie_team_view magpie_foxglove magpie_recorder_lib magpie_runtime magpie_schemas)
magpie_add_component_plugin(magpie_bridge_component SOURCES src/plugin.cpp LIBS magpie_bridge_dds)
magpie_add_executable(magpie_bridge SOURCES src/bridge_main.cpp LIBS magpie_bridge_dds)
