# Fuzz inputs and checks (shared with test/drivers/ublox) and magpie_fuzz_ublox, the long run.
magpie_add_library(magpie_ublox_fuzz SOURCES fuzz_inputs.cpp PUBLIC_LIBS magpie_ublox)
target_include_directories(magpie_ublox_fuzz PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
magpie_add_executable(magpie_fuzz_ublox SOURCES main_fuzz.cpp LIBS magpie_ublox_fuzz)
