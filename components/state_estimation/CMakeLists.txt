# magpie_state_estimation: global error-state EKF (IMU + VIO + RTK-GNSS + magnetometer).
magpie_add_library(magpie_state_estimation
  SOURCES src/ekf.cpp src/estimator.cpp src/options.cpp src/types.cpp
  PUBLIC_LIBS Eigen3::Eigen)
