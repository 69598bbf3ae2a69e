# The camera-mount calibration end to end: a calibration flight recorded, calibrated, compared
# with the simulator's true mount (docs/hardware.md "Calibration", results.md). The flight is a
# library so that its test (test/calibration) runs the same code.
find_package(nlohmann_json 3 REQUIRED)
magpie_add_library(magpie_calibration_flight SOURCES src/calibration_flight.cpp
  PUBLIC_LIBS magpie_calibration_log magpie_mission_runner
  PRIVATE_LIBS magpie_recorder_lib)
magpie_add_executable(magpie_eval_calibration SOURCES eval_calibration.cpp
  LIBS magpie_calibration_flight magpie_common nlohmann_json::nlohmann_json)
target_compile_definitions(magpie_eval_calibration PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
if(magpie_plugins)
  add_dependencies(magpie_eval_calibration ${magpie_plugins})
endif()
