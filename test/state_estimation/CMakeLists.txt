magpie_add_gtest(magpie_test_state_estimation
  SOURCES estimator_test.cpp
  LIBS magpie_state_estimation)
magpie_add_gtest(magpie_test_state_estimation_component
  SOURCES state_estimation_component_test.cpp
  LIBS magpie_state_estimation_adapter
  TIMEOUT 60)
magpie_add_benchmark(magpie_bench_estimation
  SOURCES bench_estimation.cpp
  LIBS magpie_state_estimation)
