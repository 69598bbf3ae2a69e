# The mission component: DDS adapter around magpie_mission_logic (+ coverage planning).
magpie_add_library(magpie_mission_adapter
  SOURCES src/mission_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_mission_logic magpie_coverage_planning magpie_common)
magpie_add_component_plugin(magpie_mission_component SOURCES src/plugin.cpp
                            LIBS magpie_mission_adapter)
