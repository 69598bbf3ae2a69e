// What the MCAP writer and reader share of the file format (MCAP specification, "Records"):
// opcodes, the magic, the record prefix, CRC-32. Private to magpie_recording.
#pragma once

#include <zlib.h>

#include <cstddef>
#include <cstdint>

namespace magpie::recording::mcap {

constexpr uint8_t kOpHeader = 0x01;
constexpr uint8_t kOpFooter = 0x02;
constexpr uint8_t kOpSchema = 0x03;
constexpr uint8_t kOpChannel = 0x04;
constexpr uint8_t kOpMessage = 0x05;
constexpr uint8_t kOpChunk = 0x06;
constexpr uint8_t kOpMessageIndex = 0x07;
constexpr uint8_t kOpChunkIndex = 0x08;
constexpr uint8_t kOpStatistics = 0x0B;
constexpr uint8_t kOpMetadata = 0x0C;
constexpr uint8_t kOpMetadataIndex = 0x0D;
constexpr uint8_t kOpSummaryOffset = 0x0E;
constexpr uint8_t kOpDataEnd = 0x0F;

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
constexpr size_t kRecordPrefix = 1 + 8;  // opcode + uint64 content length

// Continues `crc` over data[0, size) (zlib's crc32_z returns 0 for a null buffer, so an empty
// range leaves `crc` as it is).
inline uint32_t Crc32(uint32_t crc, const uint8_t* data, size_t size) {
  return size == 0 ? crc : static_cast<uint32_t>(crc32_z(crc, data, size));
}

}  // namespace magpie::recording::mcap
