magpie_add_gtest(magpie_test_object_detection
  SOURCES object_detection_test.cpp
  LIBS magpie_object_detection_component magpie_sim_render magpie_sim_world
  TIMEOUT 60)
