# The position_control component: DDS adapter around magpie_position_control.
magpie_add_library(magpie_position_control_adapter
  SOURCES src/position_control_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_position_control magpie_common
  PRIVATE_LIBS magpie_coverage_planning)
magpie_add_component_plugin(magpie_position_control_component SOURCES src/plugin.cpp
                            LIBS magpie_position_control_adapter)
