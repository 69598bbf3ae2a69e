#include "magpie/recording/mcap_writer.hpp"
#include "mcap_format.hpp"

#include <unistd.h>

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <tuple>
#include <utility>
#include <vector>

namespace magpie::recording {
namespace {

using Bytes = std::vector<uint8_t>;
using namespace mcap;  // opcodes, magic, record prefix, Crc32 (mcap_format.hpp)


// Little-endian serialisation into a growing byte buffer.
void PutLe(Bytes& b, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) {
    b.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
}
void PutU8(Bytes& b, uint8_t v) { b.push_back(v); }
void PutU16(Bytes& b, uint16_t v) { PutLe(b, v, 2); }
void PutU32(Bytes& b, uint32_t v) { PutLe(b, v, 4); }
void PutU64(Bytes& b, uint64_t v) { PutLe(b, v, 8); }
void PutRaw(Bytes& b, const void* data, size_t size) {
  if (size > 0) {
    const auto* p = static_cast<const uint8_t*>(data);
    b.insert(b.end(), p, p + size);
  }
}
void PutString(Bytes& b, const std::string& s) {  // uint32 length + bytes (String, 4-byte Bytes)
  PutU32(b, static_cast<uint32_t>(s.size()));
  PutRaw(b, s.data(), s.size());
}
// Overwrites n little-endian bytes at position pos (inside an in-memory buffer only).
void PatchLe(Bytes& b, size_t pos, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) {
    b[pos + static_cast<size_t>(i)] = static_cast<uint8_t>(v >> (8 * i));
  }
}
// Starts a record: opcode and a content length patched by EndRecord.
size_t BeginRecord(Bytes& b, uint8_t opcode) {
  PutU8(b, opcode);
  const size_t length_pos = b.size();
  PutU64(b, 0);
  return length_pos;
}
void EndRecord(Bytes& b, size_t length_pos) {
  PatchLe(b, length_pos, b.size() - length_pos - 8, 8);
}
// Map and Array: uint32 byte length then the entries; returns the length's position.
size_t BeginArray(Bytes& b) {
  const size_t pos = b.size();
  PutU32(b, 0);
  return pos;
}
void EndArray(Bytes& b, size_t pos) { PatchLe(b, pos, b.size() - pos - 4, 4); }

struct SchemaInfo {
  std::string name;
  std::string encoding;
  std::string data;
  bool written = false;  // a Schema record is in the data section (or the current chunk)
};

struct ChannelInfo {
  std::string topic;
  std::string message_encoding;
  uint16_t schema_id = 0;
  std::map<std::string, std::string> metadata;
  bool written = false;
  uint64_t message_count = 0;
};

void PutSchema(Bytes& b, uint16_t id, const SchemaInfo& s) {
  const size_t len = BeginRecord(b, kOpSchema);
  PutU16(b, id);
  PutString(b, s.name);
  PutString(b, s.encoding);
  PutString(b, s.data);  // uint32 length-prefixed bytes
  EndRecord(b, len);
}

void PutChannel(Bytes& b, uint16_t id, const ChannelInfo& c) {
  const size_t len = BeginRecord(b, kOpChannel);
  PutU16(b, id);
  PutU16(b, c.schema_id);
  PutString(b, c.topic);
  PutString(b, c.message_encoding);
  const size_t map_pos = BeginArray(b);
  for (const auto& [key, value] : c.metadata) {
    PutString(b, key);
    PutString(b, value);
  }
  EndArray(b, map_pos);
  EndRecord(b, len);
}

// The default sink: a stdio file.
class FileSink final : public McapSink {
public:
  explicit FileSink(std::FILE* file) : file_(file) {}
  ~FileSink() override {
    if (file_ != nullptr) {
      std::fclose(file_);
    }
  }
  bool Write(const uint8_t* data, size_t size, std::string* error) override {
    errno = 0;
    if (std::fwrite(data, 1, size, file_) != size) {
      *error = errno != 0 ? std::strerror(errno) : "short write";
      return false;
    }
    return true;
  }
  bool Flush(std::string* error) override {
    errno = 0;
    if (std::fflush(file_) != 0) {
      *error = errno != 0 ? std::strerror(errno) : "fflush";
      return false;
    }
    return true;
  }
  bool Sync(std::string* error) override {
    errno = 0;
    if (::fsync(::fileno(file_)) != 0 && errno != EINVAL && errno != EROFS) {
      *error = std::strerror(errno);
      return false;
    }
    return true;
  }
  bool Close(std::string* error) override {
    errno = 0;
    const int rc = std::fclose(file_);
    file_ = nullptr;
    if (rc != 0) {
      *error = errno != 0 ? std::strerror(errno) : "fclose";
      return false;
    }
    return true;
  }

private:
  std::FILE* file_;
};

}  // namespace

std::unique_ptr<McapSink> OpenFileSink(const std::string& path, std::string* error) {
  errno = 0;
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    if (error != nullptr) {
      *error = "cannot create MCAP file '" + path + "': " +
               (errno != 0 ? std::strerror(errno) : "fopen failed");
    }
    return nullptr;
  }
  return std::make_unique<FileSink>(file);
}

const char* CompressionName(McapWriterOptions::Compression compression) {
  switch (compression) {
    case McapWriterOptions::Compression::kZstd:
      return "zstd";
    case McapWriterOptions::Compression::kLz4:
      return "lz4";
    case McapWriterOptions::Compression::kNone:
      break;
  }
  return "";
}

struct McapWriter::Impl {
  // File state.
  std::unique_ptr<McapSink> file;
  std::string path;
  McapWriterOptions options;
  std::string failure;  // sticky: set by the first failed write, returned by every later call
  uint64_t offset = 0;  // bytes handed to the file
  uint32_t data_crc = 0;  // CRC-32 of every byte written so far (the data section until DataEnd)

  // Registered schemas and channels; id = index + 1.
  std::vector<SchemaInfo> schemas;
  std::map<std::tuple<std::string, std::string, std::string>, uint16_t> schema_ids;
  std::vector<ChannelInfo> channels;
  std::map<std::tuple<std::string, std::string, uint16_t, std::map<std::string, std::string>>,
           uint16_t>
      channel_ids;

  // The open chunk: its uncompressed records and, per channel, (log time, offset in records).
  Bytes chunk;
  uint64_t chunk_start_time = 0;
  uint64_t chunk_end_time = 0;
  uint64_t chunk_messages = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_message_index;

  // Summary material.
  Bytes chunk_indexes;  // serialised ChunkIndex records, one per written chunk
  uint64_t chunk_count = 0;
  uint64_t message_count = 0;
  uint64_t start_time = 0;
  uint64_t end_time = 0;

  // Scratch for a chunk record and its message indexes, reused.
  Bytes out;
  ZSTD_CCtx* zstd = nullptr;

  // Metadata Index material: (offset, length, name) of each Metadata record written.
  std::vector<std::tuple<uint64_t, uint64_t, std::string>> metadata_indexes;

  ~Impl() {
    if (zstd != nullptr) {
      ZSTD_freeCCtx(zstd);
    }
    if (file != nullptr) {
      std::string ignored;
      file->Close(&ignored);
    }
  }

  bool Fail(const std::string& message, std::string* error) const {
    if (error != nullptr) {
      *error = message;
    }
    return false;
  }

  // The sticky write failure, if any, and "not open".
  bool Usable(std::string* error) const {
    if (!failure.empty()) {
      return Fail(failure, error);
    }
    if (file == nullptr) {
      return Fail("MCAP writer: no file open", error);
    }
    return true;
  }

  bool WriteFailed(const std::string& what, std::string* error) {
    failure = "writing MCAP file '" + path + "' failed" + (what.empty() ? "" : " (" + what + ")");
    return Fail(failure, error);
  }

  // Appends bytes to the file; the only way bytes reach it.
  bool WriteBytes(const uint8_t* data, size_t size, std::string* error) {
    if (size == 0) {
      return true;
    }
    std::string reason;
    if (!file->Write(data, size, &reason)) {
      return WriteFailed(reason, error);
    }
    if (options.crc) {
      data_crc = Crc32(data_crc, data, size);
    }
    offset += size;
    return true;
  }

  bool FlushFile(std::string* error) {
    std::string reason;
    if (!file->Flush(&reason)) {
      return WriteFailed(reason, error);
    }
    return true;
  }

  // Schema (if needed) and Channel records of `channel_id` into `b`, once per file.
  void PutChannelOnce(Bytes& b, uint16_t channel_id) {
    ChannelInfo& c = channels[channel_id - 1u];
    if (c.written) {
      return;
    }
    if (c.schema_id != 0) {
      SchemaInfo& s = schemas[c.schema_id - 1u];
      if (!s.written) {
        PutSchema(b, c.schema_id, s);
        s.written = true;
      }
    }
    PutChannel(b, channel_id, c);
    c.written = true;
  }

  // A Message record's header in the chunk (its channel and schema first, once per chunk), for
  // `size` bytes of data that the caller appends; message_at is where the record starts.
  bool BeginMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                    uint64_t publish_time_ns, size_t size, std::string* error) {
    if (!Usable(error)) return false;
    if (channel_id == 0 || channel_id > channels.size()) {
      return Fail("MCAP file '" + path + "': unknown channel id " + std::to_string(channel_id) +
                      " (" + std::to_string(channels.size()) + " channels added)",
                  error);
    }
    PutChannelOnce(chunk, channel_id);
    message_at = chunk.size();
    PutU8(chunk, kOpMessage);
    PutU64(chunk, 2 + 4 + 8 + 8 + static_cast<uint64_t>(size));
    PutU16(chunk, channel_id);
    PutU32(chunk, sequence);
    PutU64(chunk, log_time_ns);
    PutU64(chunk, publish_time_ns);
    return true;
  }

  // After the data: the message index, times and counts; the chunk is written once full.
  bool EndMessage(uint16_t channel_id, uint64_t log_time_ns, std::string* error) {
    chunk_message_index[channel_id].emplace_back(log_time_ns, message_at);
    if (chunk_messages == 0) {
      chunk_start_time = chunk_end_time = log_time_ns;
    } else {
      chunk_start_time = std::min(chunk_start_time, log_time_ns);
      chunk_end_time = std::max(chunk_end_time, log_time_ns);
    }
    if (message_count == 0) {
      start_time = end_time = log_time_ns;
    } else {
      start_time = std::min(start_time, log_time_ns);
      end_time = std::max(end_time, log_time_ns);
    }
    ++chunk_messages;
    ++message_count;
    ++channels[channel_id - 1u].message_count;
    if (chunk.size() >= options.chunk_size) return WriteChunk(error);
    return true;
  }
  size_t message_at = 0;

  // Compresses `chunk` into `out` after `header_size` bytes; returns the compressed size.
  bool Compress(size_t header_size, size_t* compressed_size, std::string* error) {
    const size_t size = chunk.size();
    switch (options.compression) {
      case McapWriterOptions::Compression::kNone:
        out.resize(header_size + size);
        std::memcpy(out.data() + header_size, chunk.data(), size);
        *compressed_size = size;
        return true;
      case McapWriterOptions::Compression::kZstd: {
        if (zstd == nullptr && (zstd = ZSTD_createCCtx()) == nullptr) {
          return WriteFailed("cannot create a zstd context", error);
        }
        out.resize(header_size + ZSTD_compressBound(size));
        const int level = options.compression_level != 0 ? options.compression_level
                                                         : ZSTD_CLEVEL_DEFAULT;
        const size_t n = ZSTD_compressCCtx(zstd, out.data() + header_size, out.size() - header_size,
                                           chunk.data(), size, level);
        if (ZSTD_isError(n) != 0u) {
          return WriteFailed(std::string("zstd: ") + ZSTD_getErrorName(n), error);
        }
        *compressed_size = n;
        return true;
      }
      case McapWriterOptions::Compression::kLz4: {
        LZ4F_preferences_t prefs;
        std::memset(&prefs, 0, sizeof(prefs));
        prefs.compressionLevel = options.compression_level;
        prefs.frameInfo.contentSize = size;  // lets a reader check the decompressed size
        out.resize(header_size + LZ4F_compressFrameBound(size, &prefs));
        const size_t n = LZ4F_compressFrame(out.data() + header_size, out.size() - header_size,
                                            chunk.data(), size, &prefs);
        if (LZ4F_isError(n) != 0u) {
          return WriteFailed(std::string("lz4: ") + LZ4F_getErrorName(n), error);
        }
        *compressed_size = n;
        return true;
      }
    }
    return WriteFailed("unknown compression", error);
  }

  // Writes the open chunk and its message indexes in one go, then fflush()es.
  bool WriteChunk(std::string* error) {
    if (chunk.empty()) {
      return true;
    }
    const std::string compression = CompressionName(options.compression);
    const uint32_t uncompressed_crc = options.crc ? Crc32(0, chunk.data(), chunk.size()) : 0u;
    // Chunk record: start, end, uncompressed_size, uncompressed_crc, compression, records.
    const size_t header_size = kRecordPrefix + 8 + 8 + 8 + 4 + 4 + compression.size() + 8;
    out.clear();
    size_t compressed_size = 0;
    if (!Compress(header_size, &compressed_size, error)) {
      return false;
    }
    out.resize(header_size + compressed_size);
    {
      Bytes head;
      head.reserve(header_size);
      PutU8(head, kOpChunk);
      PutU64(head, header_size - kRecordPrefix + compressed_size);
      PutU64(head, chunk_start_time);
      PutU64(head, chunk_end_time);
      PutU64(head, chunk.size());
      PutU32(head, uncompressed_crc);
      PutString(head, compression);
      PutU64(head, compressed_size);
      std::memcpy(out.data(), head.data(), header_size);
    }
    const uint64_t chunk_offset = offset;
    const uint64_t chunk_length = out.size();

    // One Message Index record per channel with messages in the chunk, right after it.
    std::map<uint16_t, uint64_t> index_offsets;
    for (const auto& [channel_id, entries] : chunk_message_index) {
      index_offsets[channel_id] = chunk_offset + out.size();
      const size_t len = BeginRecord(out, kOpMessageIndex);
      PutU16(out, channel_id);
      const size_t array = BeginArray(out);
      for (const auto& [log_time, record_offset] : entries) {
        PutU64(out, log_time);
        PutU64(out, record_offset);
      }
      EndArray(out, array);
      EndRecord(out, len);
    }

    Bytes& ci = chunk_indexes;
    const size_t len = BeginRecord(ci, kOpChunkIndex);
    PutU64(ci, chunk_start_time);
    PutU64(ci, chunk_end_time);
    PutU64(ci, chunk_offset);
    PutU64(ci, chunk_length);
    const size_t map_pos = BeginArray(ci);
    for (const auto& [channel_id, index_offset] : index_offsets) {
      PutU16(ci, channel_id);
      PutU64(ci, index_offset);
    }
    EndArray(ci, map_pos);
    PutU64(ci, out.size() - chunk_length);  // message_index_length
    PutString(ci, compression);
    PutU64(ci, compressed_size);
    PutU64(ci, chunk.size());
    EndRecord(ci, len);

    chunk.clear();
    chunk_message_index.clear();
    chunk_messages = 0;
    chunk_start_time = 0;
    chunk_end_time = 0;
    ++chunk_count;
    return WriteBytes(out.data(), out.size(), error) && FlushFile(error);
  }

  // Summary Offset record of the group of `length` bytes at file offset `start`.
  static void PutSummaryOffset(Bytes& offsets, uint8_t opcode, uint64_t start, uint64_t length) {
    const size_t len = BeginRecord(offsets, kOpSummaryOffset);
    PutU8(offsets, opcode);
    PutU64(offsets, start);
    PutU64(offsets, length);
    EndRecord(offsets, len);
  }

  // Everything after the last chunk, as one write: unused Schema/Channel records, DataEnd,
  // summary, summary offsets, Footer, magic.
  bool WriteTail(std::string* error) {
    Bytes tail;
    // Schemas and channels no message used still belong in the data section (the summary
    // repeats data section records).
    for (size_t i = 0; i < channels.size(); ++i) {
      PutChannelOnce(tail, static_cast<uint16_t>(i + 1));
    }
    for (size_t i = 0; i < schemas.size(); ++i) {
      if (!schemas[i].written) {
        PutSchema(tail, static_cast<uint16_t>(i + 1), schemas[i]);
        schemas[i].written = true;
      }
    }
    const uint32_t data_section_crc =
        options.crc ? Crc32(data_crc, tail.data(), tail.size()) : 0u;
    {
      const size_t len = BeginRecord(tail, kOpDataEnd);
      PutU32(tail, data_section_crc);
      EndRecord(tail, len);
    }

    // Summary section, grouped by opcode (Channel before Statistics, as the spec requires).
    const uint64_t summary_start = offset + tail.size();
    Bytes offsets;  // summary offset section
    auto group_start = [&]() { return offset + tail.size(); };
    if (!schemas.empty()) {
      const uint64_t start = group_start();
      for (size_t i = 0; i < schemas.size(); ++i) {
        PutSchema(tail, static_cast<uint16_t>(i + 1), schemas[i]);
      }
      PutSummaryOffset(offsets, kOpSchema, start, group_start() - start);
    }
    if (!channels.empty()) {
      const uint64_t start = group_start();
      for (size_t i = 0; i < channels.size(); ++i) {
        PutChannel(tail, static_cast<uint16_t>(i + 1), channels[i]);
      }
      PutSummaryOffset(offsets, kOpChannel, start, group_start() - start);
    }
    if (!chunk_indexes.empty()) {
      const uint64_t start = group_start();
      PutRaw(tail, chunk_indexes.data(), chunk_indexes.size());
      PutSummaryOffset(offsets, kOpChunkIndex, start, group_start() - start);
    }
    if (!metadata_indexes.empty()) {
      const uint64_t start = group_start();
      for (const auto& [record_offset, record_length, name] : metadata_indexes) {
        const size_t len = BeginRecord(tail, kOpMetadataIndex);
        PutU64(tail, record_offset);
        PutU64(tail, record_length);
        PutString(tail, name);
        EndRecord(tail, len);
      }
      PutSummaryOffset(offsets, kOpMetadataIndex, start, group_start() - start);
    }
    {
      const uint64_t start = group_start();
      const size_t len = BeginRecord(tail, kOpStatistics);
      PutU64(tail, message_count);
      PutU16(tail, static_cast<uint16_t>(schemas.size()));
      PutU32(tail, static_cast<uint32_t>(channels.size()));
      PutU32(tail, 0);  // attachment_count
      PutU32(tail, static_cast<uint32_t>(metadata_indexes.size()));  // metadata_count
      PutU32(tail, static_cast<uint32_t>(chunk_count));
      PutU64(tail, start_time);
      PutU64(tail, end_time);
      const size_t map_pos = BeginArray(tail);
      for (size_t i = 0; i < channels.size(); ++i) {
        PutU16(tail, static_cast<uint16_t>(i + 1));
        PutU64(tail, channels[i].message_count);
      }
      EndArray(tail, map_pos);
      EndRecord(tail, len);
      PutSummaryOffset(offsets, kOpStatistics, start, group_start() - start);
    }
    const uint64_t summary_offset_start = group_start();
    PutRaw(tail, offsets.data(), offsets.size());

    // Footer; summary_crc covers the summary start up to and including summary_offset_start.
    const size_t summary_pos = static_cast<size_t>(summary_start - offset);
    PutU8(tail, kOpFooter);
    PutU64(tail, 8 + 8 + 4);
    PutU64(tail, summary_start);
    PutU64(tail, summary_offset_start);
    const uint32_t summary_crc =
        options.crc ? Crc32(0, tail.data() + summary_pos, tail.size() - summary_pos) : 0u;
    PutU32(tail, summary_crc);
    PutRaw(tail, kMagic, sizeof(kMagic));
    return WriteBytes(tail.data(), tail.size(), error) && FlushFile(error);
  }

  void Reset() {
    path.clear();
    failure.clear();
    offset = 0;
    data_crc = 0;
    schemas.clear();
    schema_ids.clear();
    channels.clear();
    channel_ids.clear();
    chunk.clear();
    chunk_start_time = chunk_end_time = chunk_messages = 0;
    chunk_message_index.clear();
    chunk_indexes.clear();
    metadata_indexes.clear();
    chunk_count = message_count = start_time = end_time = 0;
  }
};

McapWriter::McapWriter() : impl_(std::make_unique<Impl>()) {}

McapWriter::~McapWriter() { Close(nullptr); }

bool McapWriter::Open(const std::string& path, const McapWriterOptions& options,
                      std::string* error) {
  Impl& m = *impl_;
  if (m.file != nullptr) {
    return m.Fail("MCAP writer already has '" + m.path + "' open (cannot open '" + path + "')",
                  error);
  }
  std::unique_ptr<McapSink> sink = OpenFileSink(path, error);
  if (sink == nullptr) {
    return false;
  }
  return Open(std::move(sink), path, options, error);
}

bool McapWriter::Open(std::unique_ptr<McapSink> sink, const std::string& name,
                      const McapWriterOptions& options, std::string* error) {
  Impl& m = *impl_;
  if (m.file != nullptr) {
    return m.Fail("MCAP writer already has '" + m.path + "' open (cannot open '" + name + "')",
                  error);
  }
  if (sink == nullptr) {
    return m.Fail("MCAP writer: no sink given for '" + name + "'", error);
  }
  m.Reset();
  m.file = std::move(sink);
  m.path = name;
  m.options = options;
  Bytes head;
  PutRaw(head, kMagic, sizeof(kMagic));
  const size_t len = BeginRecord(head, kOpHeader);
  PutString(head, options.profile);
  PutString(head, options.library);
  EndRecord(head, len);
  if (!m.WriteBytes(head.data(), head.size(), error) || !m.FlushFile(error)) {
    std::string ignored;
    m.file->Close(&ignored);
    m.file.reset();
    return false;
  }
  const uint64_t expected_chunk = std::min<uint64_t>(options.chunk_size, 64u << 20);
  m.chunk.reserve(static_cast<size_t>(expected_chunk + expected_chunk / 8 + 1024));
  return true;
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data, std::string* error) {
  Impl& m = *impl_;
  if (!m.Usable(error)) {
    return 0;
  }
  auto key = std::make_tuple(name, encoding, data);
  if (const auto it = m.schema_ids.find(key); it != m.schema_ids.end()) {
    return it->second;
  }
  if (m.schemas.size() >= std::numeric_limits<uint16_t>::max()) {
    m.Fail("MCAP file '" + m.path + "': too many schemas (65535)", error);
    return 0;
  }
  if (data.size() > std::numeric_limits<uint32_t>::max() ||
      name.size() > std::numeric_limits<uint32_t>::max() ||
      encoding.size() > std::numeric_limits<uint32_t>::max()) {
    m.Fail("MCAP file '" + m.path + "': schema '" + name.substr(0, 100) + "' is over 4 GiB",
           error);
    return 0;
  }
  m.schemas.push_back(SchemaInfo{name, encoding, data, false});
  const auto id = static_cast<uint16_t>(m.schemas.size());
  m.schema_ids.emplace(std::move(key), id);
  return id;
}

uint16_t McapWriter::AddChannel(const std::string& topic, const std::string& message_encoding,
                                uint16_t schema_id,
                                const std::map<std::string, std::string>& metadata,
                                std::string* error) {
  Impl& m = *impl_;
  if (!m.Usable(error)) {
    return 0;
  }
  if (schema_id > m.schemas.size()) {
    m.Fail("MCAP file '" + m.path + "': channel '" + topic + "' names unknown schema id " +
               std::to_string(schema_id) + " (" + std::to_string(m.schemas.size()) +
               " schemas added)",
           error);
    return 0;
  }
  auto key = std::make_tuple(topic, message_encoding, schema_id, metadata);
  if (const auto it = m.channel_ids.find(key); it != m.channel_ids.end()) {
    return it->second;
  }
  if (m.channels.size() >= std::numeric_limits<uint16_t>::max()) {
    m.Fail("MCAP file '" + m.path + "': too many channels (65535)", error);
    return 0;
  }
  m.channels.push_back(ChannelInfo{topic, message_encoding, schema_id, metadata, false, 0});
  const auto id = static_cast<uint16_t>(m.channels.size());
  m.channel_ids.emplace(std::move(key), id);
  return id;
}

bool McapWriter::Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                       uint64_t publish_time_ns, const uint8_t* data, size_t size,
                       std::string* error) {
  Impl& m = *impl_;
  if (data == nullptr && size > 0) {
    return m.Fail("MCAP file '" + m.path + "': message without data on channel " +
                      std::to_string(channel_id),
                  error);
  }
  if (!m.BeginMessage(channel_id, sequence, log_time_ns, publish_time_ns, size, error)) return false;
  PutRaw(m.chunk, data, size);
  return m.EndMessage(channel_id, log_time_ns, error);
}

bool McapWriter::WriteInPlace(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                              uint64_t publish_time_ns, size_t max_size, const FillMessage& fill,
                              std::string* error) {
  Impl& m = *impl_;
  // The record's length is written for max_size and corrected once fill() says how much it wrote.
  if (!m.BeginMessage(channel_id, sequence, log_time_ns, publish_time_ns, max_size, error)) {
    return false;
  }
  const size_t data_at = m.chunk.size();
  m.chunk.resize(data_at + max_size);  // value-initialised: fill() gets zeroed bytes
  size_t length = 0;
  if (!fill(m.chunk.data() + data_at, max_size, &length) || length > max_size) {
    m.chunk.resize(m.message_at);  // the message was never added (its channel's records stay)
    return m.Fail("MCAP file '" + m.path + "': a message on channel " + std::to_string(channel_id) +
                      " could not be written in place",
                  error);
  }
  m.chunk.resize(data_at + length);
  const uint64_t record_length = 2 + 4 + 8 + 8 + static_cast<uint64_t>(length);
  for (int i = 0; i < 8; ++i) {
    m.chunk[m.message_at + 1 + i] = static_cast<uint8_t>(record_length >> (8 * i));
  }
  return m.EndMessage(channel_id, log_time_ns, error);
}

bool McapWriter::WriteMetadata(const std::string& name,
                               const std::map<std::string, std::string>& metadata,
                               std::string* error) {
  Impl& m = *impl_;
  if (!m.Usable(error)) {
    return false;
  }
  uint64_t size = name.size();
  for (const auto& [key, value] : metadata) {
    size += 8 + key.size() + value.size();
  }
  if (name.size() > std::numeric_limits<uint32_t>::max() ||
      size > std::numeric_limits<uint32_t>::max()) {
    return m.Fail("MCAP file '" + m.path + "': metadata '" + name.substr(0, 100) +
                      "' is over 4 GiB",
                  error);
  }
  if (!m.WriteChunk(error)) {
    return false;
  }
  // Metadata record: name, metadata (Map<string, string>).
  Bytes b;
  const size_t len = BeginRecord(b, kOpMetadata);
  PutString(b, name);
  const size_t map_pos = BeginArray(b);
  for (const auto& [key, value] : metadata) {
    PutString(b, key);
    PutString(b, value);
  }
  EndArray(b, map_pos);
  EndRecord(b, len);
  const uint64_t record_offset = m.offset;
  if (!m.WriteBytes(b.data(), b.size(), error) || !m.FlushFile(error)) {
    return false;
  }
  m.metadata_indexes.emplace_back(record_offset, b.size(), name);
  return true;
}

bool McapWriter::Flush(std::string* error) {
  Impl& m = *impl_;
  if (!(m.Usable(error) && m.WriteChunk(error) && m.FlushFile(error))) return false;
  // To the disk, not only the kernel: what is flushed survives a power cut too (called about
  // once a second by the recorder, not per chunk).
  std::string reason;
  if (!m.file->Sync(&reason)) {
    return m.WriteFailed(reason, error);
  }
  return true;
}

bool McapWriter::Close(std::string* error) {
  Impl& m = *impl_;
  if (m.file == nullptr) {
    return true;
  }
  bool ok = m.Usable(error) && m.WriteChunk(error) && m.WriteTail(error);
  std::string reason;
  if (!m.file->Close(&reason) && ok) {
    ok = m.WriteFailed(reason, error);
  }
  m.file.reset();
  return ok;
}

bool McapWriter::is_open() const { return impl_->file != nullptr; }
const std::string& McapWriter::path() const { return impl_->path; }
uint64_t McapWriter::bytes_written() const { return impl_->offset; }
uint64_t McapWriter::message_count() const { return impl_->message_count; }
uint64_t McapWriter::chunk_count() const { return impl_->chunk_count; }
uint64_t McapWriter::metadata_count() const { return impl_->metadata_indexes.size(); }

}  // namespace magpie::recording
