magpie_add_gtest(magpie_test_runtime
  SOURCES parameters_test.cpp executor_test.cpp component_test.cpp container_test.cpp
          process_test.cpp msg_convert_test.cpp unicast_discovery_test.cpp domain_test.cpp link_emulation_test.cpp
          guarded_type_test.cpp security_test.cpp intra_process_test.cpp discovery_test.cpp
  LIBS magpie_runtime magpie_runtime_examples
  TIMEOUT 120)
# The process tests run bin/magpie_container and load the example plugins.
add_dependencies(magpie_test_runtime magpie_container magpie_example_talker
                 magpie_example_listener)

magpie_add_benchmark(magpie_bench_runtime SOURCES bench_runtime.cpp LIBS magpie_runtime)
target_compile_definitions(magpie_bench_runtime PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}"
                                                    MAGPIE_BINARY_DIR="${CMAKE_BINARY_DIR}")
