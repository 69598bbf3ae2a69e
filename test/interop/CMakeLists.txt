# ROS 2 interoperability at the byte level: an independent ROS 2 CDR reader decodes our topics.
magpie_add_executable(magpie_dump_cdr SOURCES dump_cdr.cpp LIBS magpie_msgs)
add_test(NAME Ros2Interop.Ros2ReaderDecodesOurTopicsFromOurIdl
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros2_decode.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Ros2Interop.Ros2ReaderDecodesOurTopicsFromOurIdl PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop)
