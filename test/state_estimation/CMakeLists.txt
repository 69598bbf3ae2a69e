magpie_add_gtest(magpie_test_state_estimation
  SOURCES estimator_test.cpp
  LIBS magpie_state_estimation)
