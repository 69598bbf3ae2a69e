# The bridge: the team view and command parser (pure), and the live check: a simulated mission
# served with --view, read by Foxglove's own WebSocket client and ROS 2 CDR reader from npm, and
# the operator page driven in Debian's Chromium by playwright-core ("return and land all").
find_package(nlohmann_json 3 REQUIRED)
magpie_add_gtest(magpie_test_bridge
  SOURCES team_view_test.cpp
  LIBS magpie_team_view nlohmann_json::nlohmann_json)

# The component in a container (plugin magpie_bridge_component).
magpie_add_gtest(magpie_test_bridge_component
  SOURCES bridge_component_test.cpp
  LIBS magpie_runtime)
add_dependencies(magpie_test_bridge_component magpie_bridge_component)

add_test(NAME Bridge.LiveMissionInFoxgloveClientAndOperatorPage
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bridge_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Bridge.LiveMissionInFoxgloveClientAndOperatorPage PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 400 LABELS interop RUN_SERIAL TRUE)  # a live mission, wall-paced
