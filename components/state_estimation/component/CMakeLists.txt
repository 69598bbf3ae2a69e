# The state_estimation component: DDS adapter around magpie_state_estimation.
magpie_add_library(magpie_state_estimation_adapter
  SOURCES src/state_estimation_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_state_estimation magpie_common)
magpie_add_component_plugin(magpie_state_estimation_component SOURCES src/plugin.cpp
                            LIBS magpie_state_estimation_adapter)
