# The PX4 interface (issue 17): frame conversions ENU/FLU <-> NED/FRD, AttitudeThrustCommand ->
# VehicleAttitudeSetpoint, the arming/offboard client state machine, and the PX4 definitions
# magpie uses (command ids, result codes, nav states). Pure library: Eigen only, no DDS; the DDS
# adapter is component/ (px4_bridge), the emulated PX4 that uses these conversions is sim/bridge.
magpie_add_library(magpie_px4
  SOURCES src/frames.cpp src/setpoint.cpp src/offboard_client.cpp src/sensors.cpp
  PUBLIC_LIBS magpie_common Eigen3::Eigen)
