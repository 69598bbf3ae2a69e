magpie_add_gtest(magpie_test_perception
  SOURCES
    camera_model_test.cpp
    color_table_test.cpp
    detector_test.cpp
    hungarian_test.cpp
    inverse_projection_test.cpp
    tracker_test.cpp
  LIBS magpie_perception
  TIMEOUT 60)

magpie_add_benchmark(magpie_bench_perception
  SOURCES perception_bench.cpp
  LIBS magpie_perception)
