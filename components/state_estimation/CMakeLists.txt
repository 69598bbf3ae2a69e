# magpie_state_estimation: global error-state EKF (IMU + VIO + RTK-GNSS + magnetometer).
magpie_add_library(magpie_state_estimation
  SOURCES src/ekf.cpp src/estimator.cpp src/options.cpp src/types.cpp
  PUBLIC_LIBS Eigen3::Eigen)

# Evaluation on the simulator's vehicle and sensor models (sim/world).
magpie_add_executable(magpie_eval_estimation
  SOURCES tools/eval_estimation.cpp
  LIBS magpie_state_estimation magpie_sim_world magpie_common ${OpenCV_LIBS})

# DDS component adapter (written by the runtime/adapter engineer) around the library.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/component/CMakeLists.txt)
  add_subdirectory(component)
endif()
