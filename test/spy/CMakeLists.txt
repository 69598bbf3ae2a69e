# The spy's CDR printer: samples serialized by our generated types printed from their ros2idl
# schema texts alone, field selection, truncated and garbage samples, schema parse errors.
magpie_add_gtest(magpie_test_spy_printer
  SOURCES cdr_printer_test.cpp
  LIBS magpie_spy_printer magpie_msgs magpie_schemas
  TIMEOUT 60)

# The spy against a live simulated mission; the rate and bandwidth windows.
magpie_add_gtest(magpie_test_spy SOURCES rate_window_test.cpp LIBS magpie_spy_printer)
target_include_directories(magpie_test_spy PRIVATE ${MAGPIE_SOURCE_DIR}/components/spy/component/include)
add_test(NAME Spy.ListInfoEchoHzAgentsAgainstALiveMission
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/spy_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Spy.ListInfoEchoHzAgentsAgainstALiveMission PROPERTIES TIMEOUT 300 LABELS interop
                     RUN_SERIAL TRUE)  # a live mission paced in wall time
