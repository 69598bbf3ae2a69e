# ROS 2 interoperability at the byte level: an independent ROS 2 CDR reader decodes our topics.
magpie_add_executable(magpie_dump_cdr SOURCES dump_cdr.cpp LIBS magpie_msgs magpie_schemas)
add_test(NAME Ros2Interop.Ros2ReaderDecodesOurTopicsFromOurIdl
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros2_decode.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Ros2Interop.Ros2ReaderDecodesOurTopicsFromOurIdl PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop)

# Fast DDS issue 3296: a running mission must not crash a bare participant or a discovery server
# (magpie's types carry no type objects); the negative control announces PositionReference
# generated as it was before, with -typeobject (a test-only copy, linked by nothing else).
magpie_generate_idl(magpie_test_msgs ROOT ${MAGPIE_SOURCE_DIR}/idl TYPEOBJECT
  IDL_FILES builtin_interfaces/msg/Time.idl std_msgs/msg/Header.idl geometry_msgs/msg/Point.idl
            geometry_msgs/msg/Vector3.idl magpie_msgs/msg/PositionReferencePoint.idl
            magpie_msgs/msg/PositionReference.idl)
magpie_add_executable(magpie_bare_participant SOURCES bare_participant.cpp LIBS magpie_test_msgs)
add_test(NAME Interop.BareParticipantAndDiscoveryServerSurviveAMission
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/typeobject_crash_test.sh ${CMAKE_BINARY_DIR}
          ${MAGPIE_SOURCE_DIR})
set_tests_properties(Interop.BareParticipantAndDiscoveryServerSurviveAMission PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop RUN_SERIAL TRUE)  # --processes, wall-paced
