magpie_add_gtest(magpie_test_position_control
  SOURCES
    model_test.cpp
    nmpc_test.cpp
    agent_filter_test.cpp
    position_controller_test.cpp
    closed_loop_test.cpp
    options_yaml_test.cpp
    dense_qp_test.cpp
    landing_test.cpp
  LIBS magpie_position_control_closed_loop
  TIMEOUT 60)

magpie_add_benchmark(magpie_bench_control
  SOURCES bench_control.cpp
  LIBS magpie_position_control_closed_loop)
