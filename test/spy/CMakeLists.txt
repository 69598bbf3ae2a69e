# The spy against a live simulated mission; the rate and bandwidth windows.
magpie_add_gtest(magpie_test_spy SOURCES rate_window_test.cpp LIBS magpie_cdr)
target_include_directories(magpie_test_spy PRIVATE ${MAGPIE_SOURCE_DIR}/components/spy/component/include)
add_test(NAME Spy.ListInfoEchoHzAgentsAgainstALiveMission
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/spy_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Spy.ListInfoEchoHzAgentsAgainstALiveMission PROPERTIES TIMEOUT 300 LABELS interop
                     RUN_SERIAL TRUE)  # a live mission paced in wall time
add_test(NAME Spy.SeesASecureTeamOnlyWithAnEnclave
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/spy_secure_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Spy.SeesASecureTeamOnlyWithAnEnclave PROPERTIES TIMEOUT 300 LABELS interop
                     RUN_SERIAL TRUE)  # a live secure mission paced in wall time
