# magpie_foxglove: a Foxglove WebSocket protocol server (foxglove.websocket.v1,
# https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md), no DDS (the bridge component
# uses it).
#   magpie_foxglove_protocol: the messages and the per-client queue; pure C++17 and nlohmann-json
#                             (Debian nlohmann-json3-dev), kept out of the public headers.
#   magpie_foxglove:          the server on websocketpp 0.8.2 (Debian libwebsocketpp-dev, header
#                             only) over standalone Asio (Debian libasio-dev), one io thread.
find_package(nlohmann_json 3 REQUIRED)
find_package(websocketpp REQUIRED)
find_path(MAGPIE_ASIO_INCLUDE_DIR asio.hpp REQUIRED)

magpie_add_library(magpie_foxglove_protocol
  SOURCES src/protocol.cpp src/client_queue.cpp
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

# websocketpp with standalone Asio (no Boost): ASIO_STANDALONE. websocketpp 0.8.2 compiles
# against Debian 12's asio (1.22.1) as is: asio still has the io_service names websocketpp uses
# (later asio releases removed them). Their headers live in /usr/include, a system directory:
# their warnings stay out of our build.
magpie_add_library(magpie_foxglove
  SOURCES src/server.cpp
  PUBLIC_LIBS magpie_foxglove_protocol
  PRIVATE_LIBS websocketpp::websocketpp Threads::Threads)
target_include_directories(magpie_foxglove SYSTEM PRIVATE ${MAGPIE_ASIO_INCLUDE_DIR})
target_compile_definitions(magpie_foxglove PRIVATE ASIO_STANDALONE)
