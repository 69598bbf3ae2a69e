# object_detection: the DDS adapter around magpie_perception's Detector (Image + CameraInfo +
# Odometry -> ObjectDetections), a static library tests construct directly, and its plugin.
magpie_add_library(magpie_object_detection_component
  SOURCES src/pose_buffer.cpp src/object_detection_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_perception Eigen3::Eigen)
magpie_add_component_plugin(magpie_object_detection SOURCES src/plugin.cpp
                            LIBS magpie_object_detection_component)
