# magpie_team_view: what the ground station shows of the team (TeamView: the operator page's
# snapshot and the Foxglove scene as JSON) and the operator command parser; pure C++ (Eigen,
# nlohmann-json), no DDS, no sockets. The DDS side and the WebSocket server are in component/.
find_package(nlohmann_json 3 REQUIRED)

# The operator page, embedded at build time (generated source in the build tree).
set(page_cpp ${CMAKE_CURRENT_BINARY_DIR}/operator_page.cpp)
add_custom_command(OUTPUT ${page_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/web/operator.html -DOUT=${page_cpp}
          -DNAMESPACE=magpie::bridge -DNAME=OperatorPage -P ${MAGPIE_SOURCE_DIR}/cmake/MagpieEmbed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/operator.html ${MAGPIE_SOURCE_DIR}/cmake/MagpieEmbed.cmake
  COMMENT "Embedding the operator page")

magpie_add_library(magpie_team_view
  SOURCES src/team_view.cpp ${page_cpp}
  PUBLIC_LIBS Eigen3::Eigen
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
