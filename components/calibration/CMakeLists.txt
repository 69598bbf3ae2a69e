# Calibration with Ceres (docs/hardware.md "Calibration"): the camera's mounting on the body from
# a recorded flight over surveyed discs. magpie_calibration: the least-squares problem and the
# matching to the survey (pure: Eigen, Ceres); magpie_calibration_log: what it reads from an MCAP
# flight log, the survey YAML and the parameters it writes; tools/: magpie_calibrate.
magpie_add_library(magpie_calibration
  SOURCES src/camera_mount.cpp
  PUBLIC_LIBS Eigen3::Eigen
  PRIVATE_LIBS Ceres::ceres)
# The mount convention is object_detection's own header (perception::CameraMountT_BC).
target_include_directories(magpie_calibration PRIVATE ${MAGPIE_SOURCE_DIR}/components/object_detection/include)

magpie_add_library(magpie_calibration_log
  SOURCES src/flight_log.cpp
  PUBLIC_LIBS magpie_calibration
  PRIVATE_LIBS magpie_recording magpie_msgs yaml-cpp ${OpenCV_LIBS})

add_subdirectory(tools)
