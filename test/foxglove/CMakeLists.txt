# Foxglove WebSocket server: the protocol messages and parser, the client queue, and the server
# against a websocketpp client on an ephemeral port (no DDS).
find_package(nlohmann_json 3 REQUIRED)
find_package(websocketpp REQUIRED)
magpie_add_gtest(magpie_test_foxglove
  SOURCES protocol_test.cpp client_queue_test.cpp server_test.cpp
  LIBS magpie_foxglove nlohmann_json::nlohmann_json websocketpp::websocketpp Threads::Threads)
target_include_directories(magpie_test_foxglove SYSTEM PRIVATE ${MAGPIE_ASIO_INCLUDE_DIR})
target_compile_definitions(magpie_test_foxglove PRIVATE ASIO_STANDALONE)

# A server with one CDR channel (std_msgs/msg/Header, serialized by our generated type) and a
# client "json" channel, for ws_check.mjs: Foxglove's own client library talks to it.
magpie_add_executable(magpie_test_foxglove_fixture SOURCES fixture_server.cpp
                      LIBS magpie_foxglove magpie_msgs)
add_test(NAME Foxglove.OfficialClientTalksToTheFixture
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ws_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Foxglove.OfficialClientTalksToTheFixture PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop)
