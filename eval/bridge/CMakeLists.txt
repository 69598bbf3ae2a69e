# magpie_eval_bridge: the bridge's CPU cost on a live --processes team, with a WebSocket client.
find_package(nlohmann_json 3 REQUIRED)
find_package(websocketpp REQUIRED)
find_path(MAGPIE_ASIO_INCLUDE_DIR asio.hpp REQUIRED)
magpie_add_executable(magpie_eval_bridge SOURCES eval_bridge.cpp
  LIBS magpie_runtime magpie_common nlohmann_json::nlohmann_json websocketpp::websocketpp Threads::Threads)
target_include_directories(magpie_eval_bridge SYSTEM PRIVATE ${MAGPIE_ASIO_INCLUDE_DIR})
target_compile_definitions(magpie_eval_bridge PRIVATE ASIO_STANDALONE
                                                      MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
add_dependencies(magpie_eval_bridge magpie_bridge magpie_mission)
