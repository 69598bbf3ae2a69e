# u-blox GNSS driver (docs/hardware.md, "GNSS (u-blox)"): the receiver's emulator on a pty pair
# (test code), the pure library's tests, the fuzz test, the driver in a container, the benchmark.
magpie_add_library(magpie_ublox_emulator SOURCES ublox_emulator.cpp PUBLIC_LIBS magpie_ublox Threads::Threads)
target_include_directories(magpie_ublox_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

magpie_add_gtest(magpie_test_ublox
  SOURCES ubx_test.cpp fuzz_test.cpp
  LIBS magpie_ublox magpie_ublox_fuzz magpie_ublox_emulator
  TIMEOUT 120)

# The driver: as a plugin in a container, and built directly.
magpie_add_gtest(magpie_test_ublox_gnss
  SOURCES ublox_gnss_component_test.cpp
  LIBS magpie_ublox_gnss_component magpie_ublox_emulator
  TIMEOUT 120)
add_dependencies(magpie_test_ublox_gnss magpie_ublox_gnss)

magpie_add_benchmark(magpie_bench_ublox
  SOURCES bench_ublox.cpp
  LIBS magpie_ublox_gnss_component magpie_ublox_emulator)
target_compile_definitions(magpie_bench_ublox PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}"
                                                      MAGPIE_BINARY_DIR="${CMAKE_BINARY_DIR}")
