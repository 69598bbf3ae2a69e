# magpie_camera_driver: the camera's calibration file (ROS camera_info YAML) and frame sources
# (a video file or an image sequence through OpenCV); pure C++, no DDS. component/: the
# magpie_camera plugin that publishes image_raw and camera_info as the simulator does.
magpie_add_library(magpie_camera_driver
  SOURCES src/camera_calibration.cpp src/file_source.cpp
  PUBLIC_LIBS ${OpenCV_LIBS}
  PRIVATE_LIBS yaml-cpp)
target_include_directories(magpie_camera_driver SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
add_subdirectory(component)
