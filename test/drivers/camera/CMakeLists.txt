# The camera driver: calibration files, the file frame source, the component in a container.
magpie_add_gtest(magpie_test_camera_driver
  SOURCES camera_test.cpp
  LIBS magpie_camera_adapter)
