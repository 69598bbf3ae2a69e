magpie_add_gtest(magpie_test_object_tracking
  SOURCES object_tracking_test.cpp
  LIBS magpie_object_tracking_component
  TIMEOUT 60)
