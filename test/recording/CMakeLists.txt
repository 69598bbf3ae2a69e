# MCAP writer: an independent record walker in the test parses our files back (zlib, zstd and
# lz4 recompute CRCs and decompress chunks), and the official TypeScript reader (@mcap/core from
# npm, test only) reads them as Foxglove would.
find_package(ZLIB REQUIRED)
magpie_add_gtest(magpie_test_recording
  SOURCES mcap_writer_test.cpp mcap_reader_test.cpp record_writer_test.cpp
  LIBS magpie_recording ${MAGPIE_ZSTD_LIBRARY} ${MAGPIE_LZ4_LIBRARY} ZLIB::ZLIB)
target_include_directories(magpie_test_recording PRIVATE ${MAGPIE_ZSTD_INCLUDE_DIR}
                                                         ${MAGPIE_LZ4_INCLUDE_DIR})

# Writes sample files (each compression, several chunks, a truncated copy) for mcap_check.mjs.
magpie_add_executable(magpie_mcap_write_sample SOURCES mcap_write_sample.cpp
                      LIBS magpie_recording)
add_test(NAME Recording.McapFilesReadByTheOfficialReader
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mcap_check.sh ${CMAKE_BINARY_DIR} ${MAGPIE_SOURCE_DIR})
set_tests_properties(Recording.McapFilesReadByTheOfficialReader PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop)

# The recorder: queue policy, selection, QoS metadata, and a recorded simulated mission.
magpie_add_gtest(magpie_test_recorder
  SOURCES recorder_test.cpp
  LIBS magpie_recorder_lib magpie_mission_runner
  TIMEOUT 300
  LABELS scenario)
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
add_dependencies(magpie_test_recorder ${magpie_plugins})
add_test(NAME Recording.RecordedMissionReadByFoxgloveReaders
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/recorded_mission_check.sh ${CMAKE_BINARY_DIR}
          ${MAGPIE_SOURCE_DIR})
set_tests_properties(Recording.RecordedMissionReadByFoxgloveReaders PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS interop RUN_SERIAL TRUE)  # a live mission, wall-paced

# Replay fidelity: a short simulated mission recorded by the recorder component in each
# container, one agent's estimator inputs replayed in lockstep into the estimator alone: the
# same odometry, bit for bit (eval/recording, docs/recording.md "Replay fidelity").
magpie_add_gtest(magpie_test_replay_fidelity
  SOURCES replay_fidelity_test.cpp
  LIBS magpie_replay_fidelity
  TIMEOUT 300
  LABELS scenario
  RUN_SERIAL)
add_dependencies(magpie_test_replay_fidelity ${magpie_plugins})
