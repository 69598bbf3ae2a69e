// Streaming MCAP file reader (https://mcap.dev/spec, major version 0), written from the
// specification: reads the data section front to back, the way a replay tool consumes it.
//
// Only the data section is read; the summary, the indexes and the Footer are never consulted, so
// a file cut short (recorder killed, disk full: no summary) reads as well as a closed one, up to
// its last complete record. Memory: one chunk (compressed and uncompressed) at a time.
//
//   McapReader reader;
//   std::string error;
//   if (!reader.Open(path, &error)) { ... }
//   McapMessage message;
//   while (reader.Next(&message)) {
//     const McapChannel& channel = reader.channels().at(message.channel_id);
//     ...
//   }
//   if (!reader.error().empty()) { ... corrupt file ... }
//   else if (reader.truncated()) { ... cut file, everything readable was returned ... }
//
// Chunks compressed with zstd or lz4 (LZ4 frame format), or not compressed, are supported; a
// chunk's CRC-32 is checked when it is non-zero. The data-section CRC (DataEnd) is not checked.
// Metadata records of the data section are collected (metadata()); records the reader does not
// need (Message Index, Attachment, private and unknown opcodes, unknown trailing fields of known
// records) are skipped.
//
// Not thread-safe. No exceptions cross the API (allocation failure while reading a chunk is
// reported through error()).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace magpie::recording {

struct McapSchema {
  uint16_t id = 0;
  std::string name;
  std::string encoding;  // "ros2msg", "ros2idl", ... ("" = no schema)
  std::string data;      // the schema text or bytes
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;  // "cdr", ...
  std::map<std::string, std::string> metadata;
};

struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;
  uint64_t publish_time_ns = 0;
  std::vector<uint8_t> data;
};

struct McapMetadata {
  std::string name;
  std::map<std::string, std::string> metadata;
  uint64_t offset = 0;  // of the Metadata record in the file
};

class McapReader {
public:
  McapReader();
  ~McapReader();
  McapReader(McapReader&&) noexcept;  // a moved-from reader may only be destroyed or assigned to
  McapReader& operator=(McapReader&&) noexcept;
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  // Opens `path`, checks the leading magic and reads the Header record. False with *error (and
  // error()) set, naming the file, if it cannot be opened, is not an MCAP file (wrong magic) or
  // ends before its Header. Opening again closes the previous file and forgets its state.
  bool Open(const std::string& path, std::string* error);

  // The next Message record in file order, inside or outside chunks. Schema and Channel records
  // met on the way are added to schemas() / channels() before the message that uses them is
  // returned. False at the end of the data section (the DataEnd record, or a Footer), at the end
  // of a file cut short (truncated() true, error() empty: a record running past the end of the
  // file is the cut tail and is ignored) and on corruption (error() set, naming the file and the
  // offset): bad CRC, failed decompression, a record running past the end of its chunk, a message
  // on a channel never defined, conflicting definitions of one id. Once false, stays false.
  // `out` must not be null; its data buffer is reused.
  bool Next(McapMessage* out);

  // Every Schema / Channel record read so far, by id (schema id 0 records are ignored).
  const std::map<uint16_t, McapSchema>& schemas() const;
  const std::map<uint16_t, McapChannel>& channels() const;
  // Every Metadata record of the data section read so far, in file order (all of them once
  // Next() has returned false at the end of the data section).
  const std::vector<McapMetadata>& metadata() const;

  const std::string& profile() const;  // Header.profile ("ros2", ...)
  const std::string& library() const;  // Header.library (the writer's name)
  const std::string& path() const;
  bool is_open() const;
  // The file ended before the DataEnd record (set once Next() has returned false for it).
  bool truncated() const;
  // Empty unless Open() failed or Next() stopped on corruption.
  const std::string& error() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magpie::recording
