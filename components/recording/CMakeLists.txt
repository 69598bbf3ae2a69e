# magpie_recording: MCAP file writer and reader (https://mcap.dev/spec), the recorder's queue,
# writer thread (record_writer), per-file metadata, topic selection and `info`; pure C++17, no
# DDS (the DDS side is in component/). Chunks are
# compressed with zstd or lz4 (LZ4 frame format), CRC-32 from zlib.
find_path(MAGPIE_ZSTD_INCLUDE_DIR zstd.h REQUIRED)
find_library(MAGPIE_ZSTD_LIBRARY NAMES zstd REQUIRED)
find_path(MAGPIE_LZ4_INCLUDE_DIR lz4frame.h REQUIRED)
find_library(MAGPIE_LZ4_LIBRARY NAMES lz4 REQUIRED)
find_package(ZLIB REQUIRED)

magpie_add_library(magpie_recording
  SOURCES src/mcap_writer.cpp src/mcap_reader.cpp src/mcap_info.cpp src/record_queue.cpp
          src/record_writer.cpp src/record_metadata.cpp src/selection.cpp
  PRIVATE_LIBS ${MAGPIE_ZSTD_LIBRARY} ${MAGPIE_LZ4_LIBRARY} ${ZLIB_LIBRARIES})
target_include_directories(magpie_recording PRIVATE ${MAGPIE_ZSTD_INCLUDE_DIR}
                                                    ${MAGPIE_LZ4_INCLUDE_DIR} ${ZLIB_INCLUDE_DIRS})
