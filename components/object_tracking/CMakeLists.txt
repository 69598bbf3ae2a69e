# object_tracking: the DDS adapter around magpie_perception's Tracker (ObjectDetections ->
# ObjectTracks), a static library tests construct directly, and its plugin.
magpie_add_library(magpie_object_tracking_component
  SOURCES src/object_tracking_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_perception Eigen3::Eigen)
magpie_add_component_plugin(magpie_object_tracking SOURCES src/plugin.cpp
                            LIBS magpie_object_tracking_component)
