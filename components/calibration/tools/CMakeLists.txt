find_package(nlohmann_json 3 REQUIRED)
magpie_add_executable(magpie_calibrate SOURCES calibrate_main.cpp
                      LIBS magpie_calibration_log magpie_common nlohmann_json::nlohmann_json)
