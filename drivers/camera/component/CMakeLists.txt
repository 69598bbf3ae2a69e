magpie_add_library(magpie_camera_adapter
  SOURCES src/camera_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_camera_driver)
magpie_add_component_plugin(magpie_camera SOURCES src/plugin.cpp LIBS magpie_camera_adapter)
