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

# End-to-end smoke test of magpie_tune_colors and magpie_eval_detection on a simulator frame.
if(TARGET magpie_eval_detection)
  add_test(NAME PerceptionTools.SmokeTest
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools_smoke_test.sh
                   $<TARGET_FILE:magpie_eval_detection> $<TARGET_FILE:magpie_tune_colors>
                   ${CMAKE_CURRENT_BINARY_DIR}/tools_smoke)
  set_tests_properties(PerceptionTools.SmokeTest PROPERTIES TIMEOUT 60)
endif()
