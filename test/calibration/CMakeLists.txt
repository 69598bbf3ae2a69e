# Camera-mount calibration (components/calibration): the solver, the matching, the pose track,
# the survey file and a flight log written to MCAP and read back.
magpie_add_gtest(magpie_test_calibration
  SOURCES calibration_test.cpp
  LIBS magpie_calibration_log magpie_recording magpie_msgs magpie_sim_world yaml-cpp ${OpenCV_LIBS}
  TIMEOUT 120)
if(TARGET magpie_calibrate)
  add_dependencies(magpie_test_calibration magpie_calibrate)  # its CLI test runs the tool
endif()

# A calibration flight end to end (short): flown, recorded to MCAP, calibrated.
magpie_add_gtest(magpie_test_calibration_flight
  SOURCES calibration_flight_test.cpp
  LIBS magpie_calibration_flight
  TIMEOUT 300
  LABELS scenario)
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
add_dependencies(magpie_test_calibration_flight ${magpie_plugins})
