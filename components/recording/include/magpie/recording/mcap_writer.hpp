// MCAP file writer (https://mcap.dev/spec, major version 0), written from the specification.
//
// File layout:
//   <magic><Header>
//   <Chunk><MessageIndex per channel in the chunk>   ... one group per chunk
//   [<Metadata>]                                      ... between chunks, where WriteMetadata put it
//   [<Schema>/<Channel> records never used by a message]
//   <DataEnd>
//   <Schema...><Channel...><ChunkIndex...>[<MetadataIndex...>]<Statistics>  (summary, by opcode)
//   <SummaryOffset per group><Footer><magic>
//
// Every message goes into a chunk, compressed with McapWriterOptions::compression. A Schema and
// its Channel records are written into the chunk that holds the channel's first message, just
// before that message, so a streaming reader meets them before any message that uses them.
//
// Crash safety: the file only ever grows (no byte is rewritten, no seek back), and each chunk is
// written with its message indexes in a single fwrite followed by fflush. A file cut at any moment
// (process killed, disk full) is therefore a prefix a streaming reader can read up to its last
// complete chunk; without Close() it has no summary, so indexed readers reject it. Flush()
// closes the current chunk early to bound what a crash can lose.
//
// The bytes go to an McapSink: a file (OpenFileSink) unless the caller gives another one (a test
// giving a slow or stalled disk, for instance).
//
// Not thread-safe: one thread at a time. No exceptions cross the API (allocation failure aside).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace magpie::recording {

// Where an McapWriter's bytes go, in order; the writer never seeks. Every call may block (a slow
// disk): the writer calls it on its own thread only.
class McapSink {
public:
  virtual ~McapSink() = default;
  // Appends data[0, size). False with *error set to the reason (e.g. strerror) if not all of it
  // was accepted; the writer then fails for good.
  virtual bool Write(const uint8_t* data, size_t size, std::string* error) = 0;
  // Hands what Write() buffered to the operating system (fflush).
  virtual bool Flush(std::string* error) = 0;
  // Makes what was flushed durable (fsync).
  virtual bool Sync(std::string* error) = 0;
  // Releases the sink (fclose); it is not used afterwards.
  virtual bool Close(std::string* error) = 0;
};

// Creates (truncates) `path`; nullptr with *error ("cannot create MCAP file 'path': reason").
std::unique_ptr<McapSink> OpenFileSink(const std::string& path, std::string* error);

struct McapWriterOptions {
  enum class Compression { kNone, kZstd, kLz4 };

  std::string profile = "ros2";  // Header.profile ("ros2": cdr messages, ros2msg/ros2idl schemas)
  std::string library = "magpie";  // Header.library: free-form writer name
  Compression compression = Compression::kZstd;
  // zstd level (1..19) or lz4 level (0..2 fast, 3..12 high compression); 0: the library's
  // default (zstd 3, lz4 fast).
  int compression_level = 0;
  // A chunk is closed and written once its uncompressed records reach this many bytes (a
  // single message larger than this makes a chunk of its own). 0: one message per chunk.
  uint64_t chunk_size = 4u * 1024u * 1024u;
  // Fill the chunk, data-section and summary CRC-32 fields (0 = "not available" otherwise).
  bool crc = true;
};

class McapWriter {
public:
  McapWriter();
  ~McapWriter();  // Close()s an open file, ignoring errors
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Creates (truncates) `path` and writes the magic and the Header. False with *error set
  // (naming the file) if the file cannot be created or the writer is already open.
  bool Open(const std::string& path, const McapWriterOptions& options, std::string* error);
  // The same into `sink` (not null); `name` stands for the file in messages and path().
  bool Open(std::unique_ptr<McapSink> sink, const std::string& name,
            const McapWriterOptions& options, std::string* error);

  // Registers a schema; returns its id (>= 1). The same name, encoding and data again return
  // the same id. 0 on failure (not open, 65535 schemas, data over 4 GiB) with *error set.
  uint16_t AddSchema(const std::string& name, const std::string& encoding,
                     const std::string& data, std::string* error = nullptr);

  // Registers a channel; returns its id (>= 1). schema_id 0 means "no schema", any other value
  // must come from AddSchema. An identical channel again returns the same id. 0 on failure
  // with *error set.
  uint16_t AddChannel(const std::string& topic, const std::string& message_encoding,
                      uint16_t schema_id, const std::map<std::string, std::string>& metadata,
                      std::string* error = nullptr);

  // Appends one message to the current chunk, writing the chunk when it reaches chunk_size.
  // Log times need not be monotonic. False with *error set on an unknown channel id or a
  // failed write; after a failed write every later call fails with the same error.
  bool Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
             uint64_t publish_time_ns, const uint8_t* data, size_t size, std::string* error);
  // Writes a message's data in place, without a copy: `fill` gets `max_size` zeroed bytes of the
  // chunk, writes the data there and sets *length (<= max_size). If it returns false, the message
  // is not added and false is returned with *error set; the writer stays usable.
  using FillMessage = std::function<bool(uint8_t* out, size_t max_size, size_t* length)>;
  bool WriteInPlace(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                    uint64_t publish_time_ns, size_t max_size, const FillMessage& fill,
                    std::string* error);

  // Writes a Metadata record (a name and string key/value pairs) into the data section now,
  // after the current chunk (which it closes: a Metadata record cannot be inside a chunk), and
  // flushes; the summary indexes it (Metadata Index). False with *error when not open, on a
  // name or map over 4 GiB, or on a failed write (which sticks, as for Write()).
  bool WriteMetadata(const std::string& name, const std::map<std::string, std::string>& metadata,
                     std::string* error);

  // Writes the current chunk (if it holds anything), fflush()es and fsync()s: a file cut after this
  // returns is readable up to here.
  bool Flush(std::string* error);

  // Writes the last chunk, DataEnd, the summary, the summary offsets, the Footer and the
  // closing magic, then closes the file. Closing a writer that is not open succeeds.
  bool Close(std::string* error);

  bool is_open() const;
  const std::string& path() const;
  uint64_t bytes_written() const;  // bytes handed to the file so far (the file's size once flushed)
  uint64_t message_count() const;  // messages accepted by Write()
  uint64_t chunk_count() const;    // chunks written to the file
  uint64_t metadata_count() const; // Metadata records written to the file

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "", "zstd" or "lz4": the Chunk.compression string of a compression.
const char* CompressionName(McapWriterOptions::Compression compression);

}  // namespace magpie::recording
