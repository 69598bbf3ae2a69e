// McapWriter, checked against the MCAP specification by an independent record walker written
// here (opcode, uint64 length, fields): magic at both ends, record order, every offset the index
// and the footer give, every CRC (recomputed with zlib), chunk decompression (zstd, LZ4 frame),
// statistics, truncated files and error reporting.
#include "magpie/recording/mcap_writer.hpp"

#include <lz4frame.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

namespace magpie::recording {

// Test names and messages show "zstd", not the enum's bytes.
void PrintTo(McapWriterOptions::Compression c, std::ostream* os) {
  *os << '"' << CompressionName(c) << '"';
}

namespace {

using Compression = McapWriterOptions::Compression;
using Bytes = std::vector<uint8_t>;

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// ---------------------------------------------------------------------------------------------
// An independent reader of the serialisation rules ("Serialization" in the spec).

// Bounds-checked little-endian field reader over [data, data + size).
class Fields {
public:
  Fields(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == size_; }
  size_t remaining() const { return size_ - pos_; }
  uint64_t Uint(int n) {
    if (!ok_ || remaining() < static_cast<size_t>(n)) {
      ok_ = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) {
      v |= static_cast<uint64_t>(data_[pos_ + static_cast<size_t>(i)]) << (8 * i);
    }
    pos_ += static_cast<size_t>(n);
    return v;
  }
  uint8_t U8() { return static_cast<uint8_t>(Uint(1)); }
  uint16_t U16() { return static_cast<uint16_t>(Uint(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Uint(4)); }
  uint64_t U64() { return Uint(8); }
  Bytes Raw(uint64_t n) {
    if (!ok_ || remaining() < n) {
      ok_ = false;
      return {};
    }
    Bytes out(data_ + pos_, data_ + pos_ + n);
    pos_ += static_cast<size_t>(n);
    return out;
  }
  std::string String() {
    const Bytes b = Raw(U32());
    return std::string(b.begin(), b.end());
  }
  // Map<K, V> / Array<T>: uint32 byte length, then entries read by `entry` until it is used up.
  template <typename F>
  void Sized(F entry) {
    const uint32_t n = U32();
    if (!ok_ || remaining() < n) {
      ok_ = false;
      return;
    }
    Fields inner(data_ + pos_, n);
    while (inner.ok() && !inner.at_end()) {
      entry(inner);
    }
    ok_ = inner.ok();
    pos_ += n;
  }

private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  bool ok_ = true;
};

struct Record {
  uint8_t op = 0;
  uint64_t offset = 0;  // of the opcode, within the buffer walked
  uint64_t length = 0;  // content length
  const uint8_t* content = nullptr;
  uint64_t total() const { return 9 + length; }
  Fields fields() const { return Fields(content, static_cast<size_t>(length)); }
};

// Records in buf[begin, end); stops before an incomplete record (*complete = false).
std::vector<Record> WalkRecords(const Bytes& buf, size_t begin, size_t end, bool* complete) {
  std::vector<Record> out;
  size_t pos = begin;
  *complete = true;
  while (pos < end) {
    Fields f(buf.data() + pos, end - pos);
    Record r;
    r.op = f.U8();
    r.length = f.U64();
    if (!f.ok() || f.remaining() < r.length) {
      *complete = false;
      break;
    }
    r.offset = pos;
    r.content = buf.data() + pos + 9;
    out.push_back(r);
    pos += static_cast<size_t>(r.total());
    if (r.op == kFooter) {
      break;  // the trailing magic follows
    }
  }
  return out;
}

struct Schema {
  uint16_t id = 0;
  std::string name, encoding, data;
};
Schema ParseSchema(const Record& r) {
  Fields f = r.fields();
  Schema s;
  s.id = f.U16();
  s.name = f.String();
  s.encoding = f.String();
  s.data = f.String();
  EXPECT_TRUE(f.ok() && f.at_end()) << "Schema at " << r.offset;
  return s;
}

struct Channel {
  uint16_t id = 0, schema_id = 0;
  std::string topic, encoding;
  std::map<std::string, std::string> metadata;
};
Channel ParseChannel(const Record& r) {
  Fields f = r.fields();
  Channel c;
  c.id = f.U16();
  c.schema_id = f.U16();
  c.topic = f.String();
  c.encoding = f.String();
  f.Sized([&](Fields& e) {
    std::string k = e.String();
    c.metadata[k] = e.String();
  });
  EXPECT_TRUE(f.ok() && f.at_end()) << "Channel at " << r.offset;
  return c;
}

struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
  Bytes data;
};
Message ParseMessage(const Record& r) {
  Fields f = r.fields();
  Message m;
  m.channel_id = f.U16();
  m.sequence = f.U32();
  m.log_time = f.U64();
  m.publish_time = f.U64();
  m.data = f.Raw(f.remaining());
  EXPECT_TRUE(f.ok()) << "Message at " << r.offset;
  return m;
}

struct Chunk {
  uint64_t start = 0, end = 0, uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  Bytes records;
};
Chunk ParseChunk(const Record& r) {
  Fields f = r.fields();
  Chunk c;
  c.start = f.U64();
  c.end = f.U64();
  c.uncompressed_size = f.U64();
  c.uncompressed_crc = f.U32();
  c.compression = f.String();
  c.records = f.Raw(f.U64());
  EXPECT_TRUE(f.ok() && f.at_end()) << "Chunk at " << r.offset;
  return c;
}

struct MessageIndex {
  uint16_t channel_id = 0;
  std::vector<std::pair<uint64_t, uint64_t>> entries;  // log time, offset in chunk records
};
MessageIndex ParseMessageIndex(const Record& r) {
  Fields f = r.fields();
  MessageIndex m;
  m.channel_id = f.U16();
  f.Sized([&](Fields& e) {
    const uint64_t t = e.U64();
    m.entries.emplace_back(t, e.U64());
  });
  EXPECT_TRUE(f.ok() && f.at_end()) << "MessageIndex at " << r.offset;
  return m;
}

struct ChunkIndex {
  uint64_t start = 0, end = 0, chunk_offset = 0, chunk_length = 0;
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length = 0;
  std::string compression;
  uint64_t compressed_size = 0, uncompressed_size = 0;
};
ChunkIndex ParseChunkIndex(const Record& r) {
  Fields f = r.fields();
  ChunkIndex c;
  c.start = f.U64();
  c.end = f.U64();
  c.chunk_offset = f.U64();
  c.chunk_length = f.U64();
  f.Sized([&](Fields& e) {
    const uint16_t id = e.U16();
    c.message_index_offsets[id] = e.U64();
  });
  c.message_index_length = f.U64();
  c.compression = f.String();
  c.compressed_size = f.U64();
  c.uncompressed_size = f.U64();
  EXPECT_TRUE(f.ok() && f.at_end()) << "ChunkIndex at " << r.offset;
  return c;
}

struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  uint64_t start = 0, end = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};
Statistics ParseStatistics(const Record& r) {
  Fields f = r.fields();
  Statistics s;
  s.message_count = f.U64();
  s.schema_count = f.U16();
  s.channel_count = f.U32();
  s.attachment_count = f.U32();
  s.metadata_count = f.U32();
  s.chunk_count = f.U32();
  s.start = f.U64();
  s.end = f.U64();
  f.Sized([&](Fields& e) {
    const uint16_t id = e.U16();
    s.channel_message_counts[id] = e.U64();
  });
  EXPECT_TRUE(f.ok() && f.at_end()) << "Statistics at " << r.offset;
  return s;
}

struct Footer {
  uint64_t summary_start = 0, summary_offset_start = 0;
  uint32_t summary_crc = 0;
};

uint32_t Crc(const uint8_t* data, size_t size) {
  return static_cast<uint32_t>(crc32_z(0, data, size));
}

// Decompresses chunk records as a reader would; nullopt (with a test failure) if impossible.
std::optional<Bytes> Decompress(const Chunk& c) {
  if (c.compression.empty()) {
    return c.records;
  }
  Bytes out(static_cast<size_t>(c.uncompressed_size));
  if (c.compression == "zstd") {
    EXPECT_EQ(ZSTD_getFrameContentSize(c.records.data(), c.records.size()), c.uncompressed_size);
    const size_t n = ZSTD_decompress(out.data(), out.size(), c.records.data(), c.records.size());
    if (ZSTD_isError(n) != 0u || n != out.size()) {
      ADD_FAILURE() << "zstd: " << (ZSTD_isError(n) != 0u ? ZSTD_getErrorName(n) : "size");
      return std::nullopt;
    }
    return out;
  }
  if (c.compression == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)) != 0u) {
      return std::nullopt;
    }
    size_t in_pos = 0, out_pos = 0, hint = 1;
    while (hint != 0 && in_pos < c.records.size()) {
      size_t in_n = c.records.size() - in_pos;
      size_t out_n = out.size() - out_pos;
      hint = LZ4F_decompress(ctx, out.data() + out_pos, &out_n, c.records.data() + in_pos, &in_n,
                             nullptr);
      if (LZ4F_isError(hint) != 0u) {
        ADD_FAILURE() << "lz4: " << LZ4F_getErrorName(hint);
        LZ4F_freeDecompressionContext(ctx);
        return std::nullopt;
      }
      in_pos += in_n;
      out_pos += out_n;
      if (in_n == 0 && out_n == 0) {
        break;
      }
    }
    LZ4F_freeDecompressionContext(ctx);
    // The whole input is one complete frame that fills exactly uncompressed_size bytes.
    EXPECT_EQ(hint, 0u) << "lz4 frame incomplete";
    EXPECT_EQ(in_pos, c.records.size());
    EXPECT_EQ(out_pos, out.size());
    return out;
  }
  ADD_FAILURE() << "unknown compression '" << c.compression << "'";
  return std::nullopt;
}

// A streaming reader: reads from the start, record by record, into chunks, as a reader
// following a file being written (or a file cut by a crash) would. Checks the spec's ordering
// rules (Header first, Schema before a Channel using it, Channel before its messages, chunk CRC).
struct StreamResult {
  std::string error;  // empty: everything read was valid
  bool footer = false;  // reached the Footer and the trailing magic
  std::vector<Message> messages;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::optional<uint32_t> data_section_crc;  // DataEnd's, once verified
  uint64_t complete_chunks = 0;
  uint64_t end = 0;  // offset after the last complete record
};
StreamResult StreamRead(const Bytes& file) {
  StreamResult res;
  if (file.size() < 8 || !std::equal(kMagic, kMagic + 8, file.begin())) {
    res.error = "no leading magic";
    return res;
  }
  bool complete = true;
  const std::vector<Record> records = WalkRecords(file, 8, file.size(), &complete);
  res.end = 8;
  bool header = false;
  bool data_end = false;
  auto check_inner = [&](const Record& r) -> bool {
    if (r.op == kSchema) {
      const Schema s = ParseSchema(r);
      if (s.id == 0) {
        res.error = "schema id 0";
        return false;
      }
      res.schemas[s.id] = s;
    } else if (r.op == kChannel) {
      const Channel c = ParseChannel(r);
      if (c.schema_id != 0 && res.schemas.count(c.schema_id) == 0) {
        res.error = "channel " + std::to_string(c.id) + " before its schema";
        return false;
      }
      res.channels[c.id] = c;
    } else if (r.op == kMessage) {
      Message m = ParseMessage(r);
      if (res.channels.count(m.channel_id) == 0) {
        res.error = "message before its channel " + std::to_string(m.channel_id);
        return false;
      }
      if (!data_end) {
        res.messages.push_back(std::move(m));
      }
    }
    return true;
  };
  for (const Record& r : records) {
    if (!header) {
      if (r.op != kHeader) {
        res.error = "first record is not a Header";
        return res;
      }
      header = true;
    } else if (r.op == kHeader) {
      res.error = "second Header";
      return res;
    } else if (r.op == kChunk) {
      if (data_end) {
        res.error = "Chunk after DataEnd";
        return res;
      }
      const Chunk c = ParseChunk(r);
      const std::optional<Bytes> inner = Decompress(c);
      if (!inner || inner->size() != c.uncompressed_size) {
        res.error = "chunk at " + std::to_string(r.offset) + " does not decompress";
        return res;
      }
      if (c.uncompressed_crc != 0 && Crc(inner->data(), inner->size()) != c.uncompressed_crc) {
        res.error = "chunk CRC mismatch at " + std::to_string(r.offset);
        return res;
      }
      bool inner_complete = true;
      for (const Record& ir : WalkRecords(*inner, 0, inner->size(), &inner_complete)) {
        if (ir.op != kSchema && ir.op != kChannel && ir.op != kMessage) {
          res.error = "opcode " + std::to_string(ir.op) + " inside a chunk";
          return res;
        }
        if (!check_inner(ir)) {
          return res;
        }
      }
      if (!inner_complete) {
        res.error = "chunk records do not end on a record boundary";
        return res;
      }
      ++res.complete_chunks;
    } else if (r.op == kDataEnd) {
      data_end = true;
      Fields f = r.fields();
      const uint32_t crc = f.U32();
      if (crc != 0 && crc != Crc(file.data(), static_cast<size_t>(r.offset))) {
        res.error = "DataEnd.data_section_crc mismatch";
        return res;
      }
      res.data_section_crc = crc;
    } else if (!check_inner(r)) {
      return res;
    }
    res.end = r.offset + r.total();
    if (r.op == kFooter) {
      // The trailing magic, or (in a cut file) the start of it.
      const size_t after = file.size() - static_cast<size_t>(res.end);
      const bool magic_so_far =
          std::equal(file.begin() + static_cast<long>(res.end), file.end(), kMagic,
                     kMagic + std::min<size_t>(after, 8));
      res.footer = after == 8 && magic_so_far;
      if (after > 8 || !magic_so_far) {
        res.error = "no trailing magic after the Footer";
      }
      return res;
    }
  }
  if (complete && res.end != file.size()) {
    res.error = "bytes after the last record";
  }
  return res;
}

// ---------------------------------------------------------------------------------------------

Bytes ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("magpie_mcap_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// Deterministic message payloads.
Bytes Payload(uint16_t channel, uint32_t sequence) {
  Bytes b(16 + (sequence * 13u) % 97u);
  for (size_t k = 0; k < b.size(); ++k) {
    b[k] = static_cast<uint8_t>(sequence * 31u + k * 7u + channel * 101u);
  }
  return b;
}

// Log times step by 1 ms but every 7th message goes 3 ms back (not monotonic).
uint64_t LogTime(uint32_t i) {
  return 1'700'000'000'000'000'000ull + i * 1'000'000ull - (i % 7 == 3 ? 3'000'000ull : 0ull);
}

struct Written {
  std::vector<Message> messages;  // in write order
  std::map<uint16_t, uint64_t> counts;
};

// Two schemas, three channels (the third never used), `n` messages on channels 1 and 2.
Written WriteSample(McapWriter& w, uint32_t n) {
  Written out;
  std::string error;
  const uint16_t s1 = w.AddSchema("geometry_msgs/msg/Point", "ros2msg", "float64 x\nfloat64 y\n");
  const uint16_t s2 = w.AddSchema("std_msgs/msg/String", "ros2msg", "string data\n");
  EXPECT_EQ(s1, 1);
  EXPECT_EQ(s2, 2);
  const std::map<std::string, std::string> qos{{"offered_qos_profiles", "- history: keep_last\n"}};
  const uint16_t c1 = w.AddChannel("/mav1/point", "cdr", s1, qos);
  const uint16_t c2 = w.AddChannel("/mav1/text", "cdr", s2, {});
  const uint16_t c3 = w.AddChannel("/mav1/unused", "cdr", s1, {});
  EXPECT_EQ(c1, 1);
  EXPECT_EQ(c2, 2);
  EXPECT_EQ(c3, 3);
  uint32_t seq[3] = {0, 0, 0};
  for (uint32_t i = 0; i < n; ++i) {
    Message m;
    m.channel_id = i % 3 == 2 ? c2 : c1;
    m.sequence = seq[m.channel_id]++;
    m.log_time = LogTime(i);
    m.publish_time = m.log_time - 500;
    m.data = Payload(m.channel_id, m.sequence);
    EXPECT_TRUE(w.Write(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data.data(),
                        m.data.size(), &error))
        << error;
    ++out.counts[m.channel_id];
    out.messages.push_back(std::move(m));
  }
  return out;
}

void ExpectSameMessages(const std::vector<Message>& got, const std::vector<Message>& want,
                        size_t count) {
  ASSERT_EQ(got.size(), count);
  ASSERT_GE(want.size(), count);
  for (size_t i = 0; i < count; ++i) {
    EXPECT_EQ(got[i].channel_id, want[i].channel_id) << i;
    EXPECT_EQ(got[i].sequence, want[i].sequence) << i;
    EXPECT_EQ(got[i].log_time, want[i].log_time) << i;
    EXPECT_EQ(got[i].publish_time, want[i].publish_time) << i;
    EXPECT_EQ(got[i].data, want[i].data) << i;
  }
}

class McapWriterCompression : public ::testing::TestWithParam<Compression> {};

TEST_P(McapWriterCompression, FileStructureIndexesAndCrcsFollowTheSpec) {
  const std::string path = TempPath(std::string("structure_") + CompressionName(GetParam()));
  McapWriter w;
  McapWriterOptions options;
  options.compression = GetParam();
  options.chunk_size = 4096;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  const Written written = WriteSample(w, 500);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  EXPECT_EQ(w.bytes_written(), file.size());
  EXPECT_EQ(w.message_count(), 500u);

  // Magic at both ends.
  ASSERT_GT(file.size(), 16u);
  EXPECT_TRUE(std::equal(kMagic, kMagic + 8, file.begin()));
  EXPECT_TRUE(std::equal(kMagic, kMagic + 8, file.end() - 8));

  bool complete = false;
  const std::vector<Record> records = WalkRecords(file, 8, file.size() - 8, &complete);
  ASSERT_TRUE(complete);
  ASSERT_GE(records.size(), 3u);
  EXPECT_EQ(records.back().offset + records.back().total(), file.size() - 8);

  // Header.
  ASSERT_EQ(records[0].op, kHeader);
  {
    Fields f = records[0].fields();
    EXPECT_EQ(f.String(), "ros2");
    EXPECT_EQ(f.String(), "magpie");
    EXPECT_TRUE(f.ok() && f.at_end());
  }

  // Data section: chunks each followed by Message Index records, then the unused channel
  // (and nothing else: its schema was already written), then DataEnd.
  size_t i = 1;
  std::vector<size_t> chunk_records;
  while (i < records.size() && records[i].op == kChunk) {
    chunk_records.push_back(i++);
    const size_t first_index = i;
    while (i < records.size() && records[i].op == kMessageIndex) {
      ++i;
    }
    EXPECT_GT(i, first_index) << "chunk without message indexes";
  }
  ASSERT_GE(chunk_records.size(), 3u) << "expected several chunks";
  EXPECT_EQ(w.chunk_count(), chunk_records.size());
  ASSERT_LT(i, records.size());
  ASSERT_EQ(records[i].op, kChannel);
  EXPECT_EQ(ParseChannel(records[i]).id, 3);
  ++i;
  ASSERT_LT(i, records.size());
  ASSERT_EQ(records[i].op, kDataEnd);
  const Record data_end = records[i++];
  {
    Fields f = data_end.fields();
    const uint32_t crc = f.U32();
    EXPECT_TRUE(f.ok() && f.at_end());
    EXPECT_NE(crc, 0u);
    EXPECT_EQ(crc, Crc(file.data(), static_cast<size_t>(data_end.offset)));
  }

  // Summary: grouped by opcode, in this order, then the summary offsets and the Footer.
  const size_t summary_begin = i;
  std::vector<uint8_t> groups;
  std::map<uint8_t, std::pair<uint64_t, uint64_t>> group_extent;  // opcode -> start, length
  for (; i < records.size(); ++i) {
    const Record& r = records[i];
    if (groups.empty() || groups.back() != r.op) {
      groups.push_back(r.op);
      EXPECT_EQ(group_extent.count(r.op), 0u) << "opcode " << int(r.op) << " not grouped";
      group_extent[r.op] = {r.offset, 0};
    }
    group_extent[r.op].second += r.total();
  }
  EXPECT_EQ(groups, (std::vector<uint8_t>{kSchema, kChannel, kChunkIndex, kStatistics,
                                          kSummaryOffset, kFooter}));

  // Footer.
  const Record& footer_record = records.back();
  ASSERT_EQ(footer_record.op, kFooter);
  Footer footer;
  {
    Fields f = footer_record.fields();
    footer.summary_start = f.U64();
    footer.summary_offset_start = f.U64();
    footer.summary_crc = f.U32();
    EXPECT_TRUE(f.ok() && f.at_end());
  }
  EXPECT_EQ(footer.summary_start, records[summary_begin].offset);
  EXPECT_EQ(records[summary_begin].op, kSchema);
  EXPECT_EQ(footer.summary_offset_start, group_extent[kSummaryOffset].first);
  EXPECT_NE(footer.summary_crc, 0u);
  EXPECT_EQ(footer.summary_crc,
            Crc(file.data() + footer.summary_start,
                static_cast<size_t>(footer_record.offset + 1 + 8 + 8 + 8 - footer.summary_start)));

  // Summary Offset records: one per group, each pointing at its group.
  std::map<uint8_t, std::pair<uint64_t, uint64_t>> offsets;
  std::map<uint16_t, Schema> summary_schemas;
  std::map<uint16_t, Channel> summary_channels;
  std::vector<ChunkIndex> chunk_indexes;
  std::optional<Statistics> stats;
  for (size_t k = summary_begin; k < records.size(); ++k) {
    const Record& r = records[k];
    if (r.op == kSummaryOffset) {
      Fields f = r.fields();
      const uint8_t op = f.U8();
      const uint64_t start = f.U64();
      const uint64_t length = f.U64();
      EXPECT_TRUE(f.ok() && f.at_end());
      EXPECT_TRUE(offsets.emplace(op, std::make_pair(start, length)).second);
    } else if (r.op == kSchema) {
      const Schema s = ParseSchema(r);
      summary_schemas[s.id] = s;
    } else if (r.op == kChannel) {
      const Channel c = ParseChannel(r);
      summary_channels[c.id] = c;
    } else if (r.op == kChunkIndex) {
      chunk_indexes.push_back(ParseChunkIndex(r));
    } else if (r.op == kStatistics) {
      stats = ParseStatistics(r);
    }
  }
  for (const uint8_t op : {kSchema, kChannel, kChunkIndex, kStatistics}) {
    ASSERT_EQ(offsets.count(op), 1u) << "no Summary Offset for opcode " << int(op);
    EXPECT_EQ(offsets[op], group_extent[op]) << "opcode " << int(op);
  }
  EXPECT_EQ(offsets.size(), 4u);

  // Schemas and channels in the summary.
  ASSERT_EQ(summary_schemas.size(), 2u);
  EXPECT_EQ(summary_schemas[1].name, "geometry_msgs/msg/Point");
  EXPECT_EQ(summary_schemas[1].encoding, "ros2msg");
  EXPECT_EQ(summary_schemas[1].data, "float64 x\nfloat64 y\n");
  EXPECT_EQ(summary_schemas[2].name, "std_msgs/msg/String");
  ASSERT_EQ(summary_channels.size(), 3u);
  EXPECT_EQ(summary_channels[1].topic, "/mav1/point");
  EXPECT_EQ(summary_channels[1].encoding, "cdr");
  EXPECT_EQ(summary_channels[1].schema_id, 1);
  EXPECT_EQ(summary_channels[1].metadata.at("offered_qos_profiles"), "- history: keep_last\n");
  EXPECT_EQ(summary_channels[2].topic, "/mav1/text");
  EXPECT_EQ(summary_channels[2].schema_id, 2);
  EXPECT_TRUE(summary_channels[2].metadata.empty());
  EXPECT_EQ(summary_channels[3].topic, "/mav1/unused");

  // Chunk Index records: one per chunk, in file order, each pointing at its Chunk and at its
  // Message Index records; the chunks decompress, their CRCs verify, every message is indexed.
  ASSERT_EQ(chunk_indexes.size(), chunk_records.size());
  std::map<uint64_t, const Record*> by_offset;
  for (const Record& r : records) {
    by_offset[r.offset] = &r;
  }
  std::vector<Message> all;
  const std::string compression = CompressionName(GetParam());
  for (size_t k = 0; k < chunk_indexes.size(); ++k) {
    SCOPED_TRACE("chunk " + std::to_string(k));
    const ChunkIndex& ci = chunk_indexes[k];
    const Record& cr = records[chunk_records[k]];
    EXPECT_EQ(ci.chunk_offset, cr.offset);
    ASSERT_EQ(by_offset.count(ci.chunk_offset), 1u);
    EXPECT_EQ(by_offset[ci.chunk_offset]->op, kChunk);
    EXPECT_EQ(ci.chunk_length, cr.total());
    const Chunk chunk = ParseChunk(cr);
    EXPECT_EQ(chunk.compression, compression);
    EXPECT_EQ(ci.compression, compression);
    EXPECT_EQ(ci.compressed_size, chunk.records.size());
    EXPECT_EQ(ci.uncompressed_size, chunk.uncompressed_size);
    EXPECT_EQ(ci.start, chunk.start);
    EXPECT_EQ(ci.end, chunk.end);
    if (GetParam() == Compression::kNone) {
      EXPECT_EQ(chunk.records.size(), chunk.uncompressed_size);
    } else {
      EXPECT_LT(chunk.records.size(), chunk.uncompressed_size);
    }
    const std::optional<Bytes> inner = Decompress(chunk);
    ASSERT_TRUE(inner.has_value());
    ASSERT_EQ(inner->size(), chunk.uncompressed_size);
    EXPECT_NE(chunk.uncompressed_crc, 0u);
    EXPECT_EQ(chunk.uncompressed_crc, Crc(inner->data(), inner->size()));
    // Closed once its records reached chunk_size (the last one possibly earlier).
    if (k + 1 < chunk_indexes.size()) {
      EXPECT_GE(chunk.uncompressed_size, options.chunk_size);
    }

    bool inner_complete = false;
    const std::vector<Record> inner_records =
        WalkRecords(*inner, 0, inner->size(), &inner_complete);
    EXPECT_TRUE(inner_complete);
    std::map<uint64_t, Message> messages_at;
    uint64_t lo = UINT64_MAX, hi = 0;
    for (const Record& ir : inner_records) {
      if (ir.op == kMessage) {
        Message m = ParseMessage(ir);
        lo = std::min(lo, m.log_time);
        hi = std::max(hi, m.log_time);
        all.push_back(m);
        messages_at[ir.offset] = std::move(m);
      } else {
        EXPECT_TRUE(ir.op == kSchema || ir.op == kChannel) << int(ir.op);
      }
    }
    EXPECT_EQ(chunk.start, lo);
    EXPECT_EQ(chunk.end, hi);

    // Message Index records right after the chunk, one per channel present.
    uint64_t index_length = 0;
    size_t indexed = 0;
    std::map<uint16_t, uint64_t> index_offsets;
    for (size_t j = chunk_records[k] + 1; records[j].op == kMessageIndex; ++j) {
      const MessageIndex mi = ParseMessageIndex(records[j]);
      index_offsets[mi.channel_id] = records[j].offset;
      index_length += records[j].total();
      for (const auto& [log_time, offset] : mi.entries) {
        ASSERT_EQ(messages_at.count(offset), 1u) << "index entry at " << offset;
        EXPECT_EQ(messages_at[offset].channel_id, mi.channel_id);
        EXPECT_EQ(messages_at[offset].log_time, log_time);
        ++indexed;
      }
    }
    EXPECT_EQ(indexed, messages_at.size());
    EXPECT_EQ(ci.message_index_offsets, index_offsets);
    EXPECT_EQ(ci.message_index_length, index_length);
  }
  ExpectSameMessages(all, written.messages, written.messages.size());

  // Statistics.
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->message_count, 500u);
  EXPECT_EQ(stats->schema_count, 2u);
  EXPECT_EQ(stats->channel_count, 3u);
  EXPECT_EQ(stats->attachment_count, 0u);
  EXPECT_EQ(stats->metadata_count, 0u);
  EXPECT_EQ(stats->chunk_count, chunk_records.size());
  uint64_t lo = UINT64_MAX, hi = 0;
  for (const Message& m : written.messages) {
    lo = std::min(lo, m.log_time);
    hi = std::max(hi, m.log_time);
  }
  EXPECT_EQ(stats->start, lo);
  EXPECT_EQ(stats->end, hi);
  EXPECT_EQ(stats->channel_message_counts,
            (std::map<uint16_t, uint64_t>{{1, written.counts.at(1)}, {2, written.counts.at(2)},
                                          {3, 0}}));

  // A streaming reader sees every schema before its channel and every channel before its
  // messages, and reads the whole file.
  const StreamResult stream = StreamRead(file);
  EXPECT_EQ(stream.error, "");
  EXPECT_TRUE(stream.footer);
  EXPECT_EQ(stream.complete_chunks, chunk_records.size());
  ExpectSameMessages(stream.messages, written.messages, written.messages.size());
}

INSTANTIATE_TEST_SUITE_P(AllCompressions, McapWriterCompression,
                         ::testing::Values(Compression::kNone, Compression::kZstd,
                                           Compression::kLz4),
                         [](const auto& test_info) {
                           const std::string name = CompressionName(test_info.param);
                           return name.empty() ? std::string("none") : name;
                         });

// Messages in the complete chunks of `file` (from its own chunk records, walked directly).
std::vector<uint64_t> ChunkEnds(const Bytes& file, std::vector<size_t>* messages_per_chunk) {
  bool complete = false;
  std::vector<uint64_t> ends;
  for (const Record& r : WalkRecords(file, 8, file.size(), &complete)) {
    if (r.op == kChunk) {
      ends.push_back(r.offset + r.total());
      const std::optional<Bytes> inner = Decompress(ParseChunk(r));
      size_t n = 0;
      bool inner_complete = false;
      for (const Record& ir : WalkRecords(*inner, 0, inner->size(), &inner_complete)) {
        n += ir.op == kMessage ? 1 : 0;
      }
      messages_per_chunk->push_back(n);
    }
  }
  return ends;
}

TEST(McapWriter, AFileCutInTheLastChunkReadsUpToTheLastCompleteChunk) {
  const std::string path = TempPath("truncated.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.chunk_size = 8192;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  const Written written = WriteSample(w, 1000);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);

  std::vector<size_t> per_chunk;
  const std::vector<uint64_t> ends = ChunkEnds(file, &per_chunk);
  ASSERT_GE(ends.size(), 3u);
  // Cut in the middle of the last chunk.
  bool complete = false;
  const std::vector<Record> records = WalkRecords(file, 8, file.size(), &complete);
  const auto last_chunk = std::find_if(records.rbegin(), records.rend(),
                                       [](const Record& r) { return r.op == kChunk; });
  ASSERT_NE(last_chunk, records.rend());
  const Bytes cut(file.begin(),
                  file.begin() + static_cast<long>(last_chunk->offset + last_chunk->total() / 2));

  const StreamResult res = StreamRead(cut);
  EXPECT_EQ(res.error, "");
  EXPECT_FALSE(res.footer);
  EXPECT_EQ(res.complete_chunks, ends.size() - 1);
  EXPECT_EQ(res.end, last_chunk->offset) << "stops right before the cut chunk";
  size_t expected = 0;
  for (size_t k = 0; k + 1 < per_chunk.size(); ++k) {
    expected += per_chunk[k];
  }
  ExpectSameMessages(res.messages, written.messages, expected);
}

TEST(McapWriter, AFileCutAtAnyByteReadsCleanlyUpToItsLastCompleteChunk) {
  const std::string path = TempPath("every_cut.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.compression = Compression::kLz4;
  options.chunk_size = 600;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  const Written written = WriteSample(w, 60);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  std::vector<size_t> per_chunk;
  const std::vector<uint64_t> ends = ChunkEnds(file, &per_chunk);
  ASSERT_GE(ends.size(), 4u);

  for (size_t size = 8; size < file.size(); ++size) {
    const Bytes cut(file.begin(), file.begin() + static_cast<long>(size));
    const StreamResult res = StreamRead(cut);
    size_t expected = 0;
    uint64_t chunks = 0;
    for (size_t k = 0; k < ends.size(); ++k) {
      if (ends[k] <= size) {
        expected += per_chunk[k];
        ++chunks;
      }
    }
    ASSERT_EQ(res.error, "") << "cut at " << size;
    ASSERT_FALSE(res.footer) << "cut at " << size;
    ASSERT_EQ(res.complete_chunks, chunks) << "cut at " << size;
    ASSERT_EQ(res.messages.size(), expected) << "cut at " << size;
  }
  ExpectSameMessages(StreamRead(file).messages, written.messages, written.messages.size());
}

TEST(McapWriter, AfterFlushTheFileOnDiskIsReadableWhileStillOpen) {
  const std::string path = TempPath("flush.mcap");
  McapWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(path, McapWriterOptions{}, &error)) << error;  // 4 MiB chunks
  const Written written = WriteSample(w, 100);
  EXPECT_EQ(w.chunk_count(), 0u);
  ASSERT_TRUE(w.Flush(&error)) << error;
  EXPECT_EQ(w.chunk_count(), 1u);
  // What a process killed now would leave behind.
  const Bytes snapshot = ReadFile(path);
  EXPECT_EQ(snapshot.size(), w.bytes_written());
  const StreamResult res = StreamRead(snapshot);
  EXPECT_EQ(res.error, "");
  EXPECT_FALSE(res.footer);
  ExpectSameMessages(res.messages, written.messages, 100);
  // A flush with nothing pending writes nothing.
  ASSERT_TRUE(w.Flush(&error)) << error;
  EXPECT_EQ(w.bytes_written(), snapshot.size());
  EXPECT_EQ(w.chunk_count(), 1u);

  ASSERT_TRUE(w.Write(1, 1000, 5, 5, nullptr, 0, &error)) << error;
  ASSERT_TRUE(w.Close(&error)) << error;
  EXPECT_FALSE(w.is_open());
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), file.begin()))
      << "earlier bytes were rewritten";
  const StreamResult full = StreamRead(file);
  EXPECT_EQ(full.error, "");
  EXPECT_TRUE(full.footer);
  EXPECT_NE(full.data_section_crc.value_or(0), 0u);
  ASSERT_EQ(full.messages.size(), 101u);
  EXPECT_EQ(full.messages.back().log_time, 5u);
  EXPECT_TRUE(full.messages.back().data.empty());
  EXPECT_EQ(full.complete_chunks, 2u);
}

TEST(McapWriter, EveryChunkReachesTheFileAsSoonAsItIsClosed) {
  const std::string path = TempPath("auto_chunks.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.chunk_size = 1000;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  const Written written = WriteSample(w, 55);
  ASSERT_GE(w.chunk_count(), 3u);
  // No Flush(): what a process killed now leaves holds every chunk written so far.
  const Bytes snapshot = ReadFile(path);
  EXPECT_EQ(snapshot.size(), w.bytes_written());
  const StreamResult res = StreamRead(snapshot);
  EXPECT_EQ(res.error, "");
  EXPECT_EQ(res.complete_chunks, w.chunk_count());
  EXPECT_EQ(res.end, snapshot.size());
  ASSERT_GT(res.messages.size(), 0u);
  ExpectSameMessages(res.messages, written.messages, res.messages.size());
  ASSERT_TRUE(w.Close(&error)) << error;
  std::filesystem::remove(path);
}

TEST(McapWriter, EmptyFileHasHeaderDataEndStatisticsAndFooter) {
  const std::string path = TempPath("empty.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.profile = "";
  options.library = "magpie test";
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  bool complete = false;
  const std::vector<Record> records = WalkRecords(file, 8, file.size() - 8, &complete);
  ASSERT_TRUE(complete);
  std::vector<uint8_t> ops;
  for (const Record& r : records) {
    ops.push_back(r.op);
  }
  EXPECT_EQ(ops, (std::vector<uint8_t>{kHeader, kDataEnd, kStatistics, kSummaryOffset, kFooter}));
  Fields header = records[0].fields();
  EXPECT_EQ(header.String(), "");
  EXPECT_EQ(header.String(), "magpie test");
  Fields footer = records.back().fields();
  EXPECT_EQ(footer.U64(), records[2].offset);
  EXPECT_EQ(footer.U64(), records[3].offset);
  const Statistics s = ParseStatistics(records[2]);
  EXPECT_EQ(s.message_count, 0u);
  EXPECT_EQ(s.chunk_count, 0u);
  EXPECT_EQ(s.start, 0u);
  EXPECT_EQ(s.end, 0u);
  EXPECT_TRUE(s.channel_message_counts.empty());
  const StreamResult res = StreamRead(file);
  EXPECT_EQ(res.error, "");
  EXPECT_TRUE(res.footer);
  EXPECT_NE(res.data_section_crc.value_or(0), 0u);
}

TEST(McapWriter, WithoutCrcTheCrcFieldsAreZero) {
  const std::string path = TempPath("nocrc.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.crc = false;
  options.chunk_size = 1024;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  WriteSample(w, 50);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  bool complete = false;
  size_t chunks = 0;
  for (const Record& r : WalkRecords(file, 8, file.size() - 8, &complete)) {
    Fields f = r.fields();
    if (r.op == kChunk) {
      ++chunks;
      EXPECT_EQ(ParseChunk(r).uncompressed_crc, 0u);
    } else if (r.op == kDataEnd) {
      EXPECT_EQ(f.U32(), 0u);
    } else if (r.op == kFooter) {
      f.U64();
      f.U64();
      EXPECT_EQ(f.U32(), 0u);
    }
  }
  EXPECT_GT(chunks, 1u);
  EXPECT_EQ(StreamRead(file).messages.size(), 50u);
}

TEST(McapWriter, SameSchemaOrChannelTwiceGetsTheSameId) {
  const std::string path = TempPath("ids.mcap");
  McapWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(path, McapWriterOptions{}, &error)) << error;
  const uint16_t a = w.AddSchema("pkg/msg/A", "ros2msg", "int32 x\n");
  EXPECT_EQ(a, 1);
  EXPECT_EQ(w.AddSchema("pkg/msg/A", "ros2msg", "int32 x\n"), a);
  EXPECT_EQ(w.AddSchema("pkg/msg/A", "ros2msg", "int64 x\n"), 2);
  EXPECT_EQ(w.AddSchema("pkg/msg/A", "ros2idl", "int32 x\n"), 3);
  EXPECT_EQ(w.AddSchema("pkg/msg/A", "ros2msg", std::string("int32 x\n\0", 9)), 4);
  const uint16_t c = w.AddChannel("/a", "cdr", a, {{"k", "v"}});
  EXPECT_EQ(c, 1);
  EXPECT_EQ(w.AddChannel("/a", "cdr", a, {{"k", "v"}}), c);
  EXPECT_EQ(w.AddChannel("/a", "cdr", a, {{"k", "w"}}), 2);
  EXPECT_EQ(w.AddChannel("/a", "cdr", 0, {}), 3);  // no schema
  ASSERT_TRUE(w.Write(3, 0, 1, 1, reinterpret_cast<const uint8_t*>("{}"), 2, &error)) << error;
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  const StreamResult res = StreamRead(file);
  EXPECT_EQ(res.error, "");
  EXPECT_EQ(res.schemas.size(), 4u);  // every schema reaches the data section
  EXPECT_EQ(res.channels.size(), 3u);
  EXPECT_EQ(res.channels.at(3).schema_id, 0);
  ASSERT_EQ(res.messages.size(), 1u);
  EXPECT_EQ(res.messages[0].channel_id, 3);
}

TEST(McapWriter, ABigMessageMakesAChunkOfItsOwnAndChunkSizeZeroOneMessagePerChunk) {
  const std::string path = TempPath("big.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.chunk_size = 0;
  options.compression = Compression::kZstd;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  WriteSample(w, 5);
  EXPECT_EQ(w.chunk_count(), 5u);
  ASSERT_TRUE(w.Close(&error)) << error;
  EXPECT_EQ(w.chunk_count(), 5u);

  options.chunk_size = 1000;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;  // a writer can be reused
  EXPECT_EQ(w.message_count(), 0u);
  EXPECT_EQ(w.chunk_count(), 0u);
  const uint16_t ch = w.AddChannel("/big", "cdr", 0, {});
  ASSERT_EQ(ch, 1);
  const Bytes big(100000, 0x5a);
  ASSERT_TRUE(w.Write(ch, 0, 10, 10, big.data(), 10, &error)) << error;
  ASSERT_TRUE(w.Write(ch, 1, 20, 20, big.data(), big.size(), &error)) << error;
  EXPECT_EQ(w.chunk_count(), 1u);
  ASSERT_TRUE(w.Write(ch, 2, 30, 30, big.data(), 10, &error)) << error;
  ASSERT_TRUE(w.Close(&error)) << error;
  EXPECT_EQ(w.chunk_count(), 2u);
  const StreamResult res = StreamRead(ReadFile(path));
  std::filesystem::remove(path);
  EXPECT_EQ(res.error, "");
  ASSERT_EQ(res.messages.size(), 3u);
  EXPECT_EQ(res.messages[1].data, big);
}

TEST(McapWriter, ErrorsAreReturnedAndNameTheFile) {
  McapWriter w;
  std::string error;
  const uint8_t byte = 1;
  EXPECT_FALSE(w.Write(1, 0, 0, 0, &byte, 1, &error));
  EXPECT_NE(error.find("no file open"), std::string::npos) << error;
  EXPECT_FALSE(w.Flush(&error));
  EXPECT_EQ(w.AddSchema("a", "b", "c", &error), 0);
  EXPECT_TRUE(w.Close(&error)) << "closing a closed writer is fine";

  const std::string bad = "/nonexistent_magpie_dir/x.mcap";
  EXPECT_FALSE(w.Open(bad, McapWriterOptions{}, &error));
  EXPECT_NE(error.find(bad), std::string::npos) << error;
  EXPECT_NE(error.find("No such file or directory"), std::string::npos) << error;
  EXPECT_FALSE(w.is_open());

  const std::string path = TempPath("errors.mcap");
  ASSERT_TRUE(w.Open(path, McapWriterOptions{}, &error)) << error;
  EXPECT_FALSE(w.Open(path, McapWriterOptions{}, &error));
  EXPECT_NE(error.find("already"), std::string::npos) << error;
  const uint16_t ch = w.AddChannel("/a", "cdr", 0, {});
  error.clear();
  EXPECT_EQ(w.AddChannel("/b", "cdr", 9, {}, &error), 0);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("unknown schema id 9"), std::string::npos) << error;
  for (const uint16_t id : {uint16_t{0}, uint16_t{7}}) {
    error.clear();
    EXPECT_FALSE(w.Write(id, 0, 0, 0, &byte, 1, &error));
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find("unknown channel id " + std::to_string(id)), std::string::npos) << error;
  }
  EXPECT_FALSE(w.Write(ch, 0, 0, 0, nullptr, 4, &error));
  // Bad calls do not spoil the file.
  ASSERT_TRUE(w.Write(ch, 0, 0, 0, &byte, 1, &error)) << error;
  ASSERT_TRUE(w.Close(&error)) << error;
  const StreamResult res = StreamRead(ReadFile(path));
  std::filesystem::remove(path);
  EXPECT_EQ(res.error, "");
  EXPECT_TRUE(res.footer);
  EXPECT_EQ(res.messages.size(), 1u);
}

TEST(McapWriter, OpeningAFullDeviceFailsWithTheReason) {
  if (!std::filesystem::exists("/dev/full")) {
    GTEST_SKIP() << "no /dev/full";
  }
  McapWriter w;
  std::string error;
  McapWriterOptions options;
  options.chunk_size = 100;
  // The header goes out at once (fflush), so the disk-full error shows up in Open already.
  EXPECT_FALSE(w.Open("/dev/full", options, &error));
  EXPECT_NE(error.find("'/dev/full'"), std::string::npos) << error;
  EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
  EXPECT_FALSE(w.is_open());
  EXPECT_FALSE(w.Write(1, 0, 0, 0, nullptr, 0, &error));
}

TEST(McapWriter, AWriteFailingMidFileSticksAndLeavesAReadablePrefix) {
  // The disk "fills up" at 64 KiB: a file size limit makes write() fail with EFBIG (SIGXFSZ
  // ignored) part way through a chunk. Restored before any assertion can return.
  const std::string path = TempPath("efbig.mcap");
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit limit = old_limit;
  limit.rlim_cur = 64 * 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  McapWriter w;
  McapWriterOptions options;
  options.compression = Compression::kNone;
  options.chunk_size = 10000;
  std::string error;
  const bool opened = w.Open(path, options, &error);
  const uint16_t ch = w.AddChannel("/a", "cdr", 0, {});
  const Bytes payload(100, 0x11);
  bool failed = false;
  uint32_t written = 0;
  for (uint32_t i = 0; i < 2000 && !failed; ++i) {
    failed = !w.Write(ch, i, i, i, payload.data(), payload.size(), &error);
    written += failed ? 0u : 1u;
  }
  std::string later_error;
  const bool later_write = w.Write(ch, 0, 0, 0, payload.data(), payload.size(), &later_error);
  std::string close_error;
  const bool closed = w.Close(&close_error);
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  ASSERT_TRUE(opened) << error;
  ASSERT_TRUE(failed) << "64 KiB limit never reached";
  EXPECT_NE(error.find("writing MCAP file '" + path + "' failed"), std::string::npos) << error;
  EXPECT_NE(error.find("File too large"), std::string::npos) << error;
  EXPECT_FALSE(later_write);
  EXPECT_EQ(later_error, error) << "the failure sticks";
  EXPECT_FALSE(closed);
  EXPECT_EQ(close_error, error);
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  EXPECT_EQ(file.size(), 64u * 1024u);
  const StreamResult res = StreamRead(file);
  EXPECT_EQ(res.error, "");
  EXPECT_FALSE(res.footer);
  EXPECT_GT(res.complete_chunks, 3u);
  EXPECT_GT(res.messages.size(), 0u);
  EXPECT_LT(res.messages.size(), written);
}

}  // namespace
}  // namespace magpie::recording

namespace magpie::recording {
namespace {

constexpr uint8_t kMetadata = 0x0C;
constexpr uint8_t kMetadataIndex = 0x0D;

std::map<std::string, std::string> ParseMetadata(const Record& r, std::string* name) {
  Fields f = r.fields();
  *name = f.String();
  std::map<std::string, std::string> out;
  f.Sized([&](Fields& e) {
    std::string k = e.String();
    out[k] = e.String();
  });
  EXPECT_TRUE(f.ok() && f.at_end()) << "Metadata at " << r.offset;
  return out;
}

// Metadata records (the recorder's drop counts): in the data section between chunks (never
// inside one), each indexed by a Metadata Index record in the summary (offset, length, name),
// counted in Statistics, with a Summary Offset for the group; every CRC still verifies.
TEST(McapWriter, MetadataRecordsAreInTheDataSectionAndIndexedInTheSummary) {
  const std::string path = TempPath("metadata.mcap");
  McapWriter w;
  McapWriterOptions options;
  options.chunk_size = 4096;
  std::string error;
  ASSERT_TRUE(w.Open(path, options, &error)) << error;
  const Written first = WriteSample(w, 100);
  const uint64_t chunks_before = w.chunk_count();
  ASSERT_TRUE(w.WriteMetadata("calibration", {{"imu", "a b c"}, {"empty", ""}}, &error)) << error;
  EXPECT_EQ(w.chunk_count(), chunks_before + 1) << "the open chunk is closed first";
  const uint16_t ch = 1;
  const Bytes payload(40, 0x42);
  ASSERT_TRUE(w.Write(ch, 999, LogTime(1000), LogTime(1000), payload.data(), payload.size(), &error));
  ASSERT_TRUE(w.WriteMetadata("magpie_recorder", {{"dropped", "0"}}, &error)) << error;
  EXPECT_EQ(w.metadata_count(), 2u);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);

  bool complete = false;
  const std::vector<Record> records = WalkRecords(file, 8, file.size() - 8, &complete);
  ASSERT_TRUE(complete);
  std::vector<const Record*> metadata;
  size_t data_end = 0;
  for (size_t i = 0; i < records.size(); ++i) {
    if (records[i].op == kDataEnd) data_end = i;
    if (records[i].op == kMetadata) {
      EXPECT_EQ(data_end, 0u) << "Metadata after DataEnd";
      metadata.push_back(&records[i]);
    }
  }
  ASSERT_EQ(metadata.size(), 2u);
  std::string name;
  EXPECT_EQ(ParseMetadata(*metadata[0], &name),
            (std::map<std::string, std::string>{{"empty", ""}, {"imu", "a b c"}}));
  EXPECT_EQ(name, "calibration");
  EXPECT_EQ(ParseMetadata(*metadata[1], &name),
            (std::map<std::string, std::string>{{"dropped", "0"}}));
  EXPECT_EQ(name, "magpie_recorder");

  // Summary: MetadataIndex records pointing at them, a Summary Offset for their group, the count.
  std::vector<std::tuple<uint64_t, uint64_t, std::string>> indexes;
  std::map<uint8_t, std::pair<uint64_t, uint64_t>> offsets, extent;
  std::optional<Statistics> stats;
  for (size_t i = data_end + 1; i < records.size(); ++i) {
    const Record& r = records[i];
    if (extent.count(r.op) == 0) extent[r.op] = {r.offset, 0};
    extent[r.op].second += r.total();
    if (r.op == kMetadataIndex) {
      Fields f = r.fields();
      const uint64_t offset = f.U64();
      const uint64_t length = f.U64();
      indexes.emplace_back(offset, length, f.String());
      EXPECT_TRUE(f.ok() && f.at_end());
    } else if (r.op == kSummaryOffset) {
      Fields f = r.fields();
      const uint8_t op = f.U8();
      const uint64_t start = f.U64();
      offsets[op] = {start, f.U64()};
    } else if (r.op == kStatistics) {
      stats = ParseStatistics(r);
    }
  }
  ASSERT_EQ(indexes.size(), 2u);
  EXPECT_EQ(indexes[0], std::make_tuple(metadata[0]->offset, metadata[0]->total(), std::string("calibration")));
  EXPECT_EQ(indexes[1], std::make_tuple(metadata[1]->offset, metadata[1]->total(), std::string("magpie_recorder")));
  ASSERT_EQ(offsets.count(kMetadataIndex), 1u);
  EXPECT_EQ(offsets[kMetadataIndex], extent[kMetadataIndex]);
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->metadata_count, 2u);
  EXPECT_EQ(stats->message_count, 101u);

  // The streaming walker (CRCs, order rules) reads it whole; the reader returns the records.
  const StreamResult stream = StreamRead(file);
  EXPECT_EQ(stream.error, "");
  EXPECT_TRUE(stream.footer);
  EXPECT_EQ(stream.messages.size(), 101u);
  ExpectSameMessages(std::vector<Message>(stream.messages.begin(), stream.messages.begin() + 100),
                     first.messages, 100);
}

TEST(McapWriter, MetadataOnAClosedWriterFails) {
  McapWriter w;
  std::string error;
  EXPECT_FALSE(w.WriteMetadata("x", {}, &error));
  EXPECT_NE(error.find("no file open"), std::string::npos) << error;
}

// WriteInPlace: the data is written straight into the chunk (zeroed bytes handed to the filler),
// the record's length is the filler's; a filler that fails adds nothing and leaves the writer
// usable; both kinds of message read back as written, in order, CRCs checked.
TEST(McapWriter, MessagesWrittenInPlaceReadBackLikeCopiedOnes) {
  const std::string path = TempPath("in_place.mcap");
  McapWriter w;
  std::string error;
  McapWriterOptions o;
  o.compression = McapWriterOptions::Compression::kNone;
  ASSERT_TRUE(w.Open(path, o, &error)) << error;
  const uint16_t c = w.AddChannel("/a", "cdr", 0, {});
  const Bytes copied = {1, 2, 3};
  ASSERT_TRUE(w.Write(c, 1, 10, 10, copied.data(), copied.size(), &error)) << error;
  bool all_zero = true;
  ASSERT_TRUE(w.WriteInPlace(
      c, 2, 20, 20, 64,
      [&](uint8_t* out, size_t max, size_t* length) {
        for (size_t i = 0; i < max; ++i) all_zero = all_zero && out[i] == 0;
        out[0] = 9;
        out[1] = 8;
        *length = 2;  // fewer than offered
        return true;
      },
      &error))
      << error;
  EXPECT_TRUE(all_zero) << "the filler gets zeroed bytes";
  EXPECT_FALSE(w.WriteInPlace(
      c, 3, 30, 30, 16, [](uint8_t*, size_t, size_t*) { return false; }, &error));
  EXPECT_NE(error.find("could not be written in place"), std::string::npos) << error;
  EXPECT_FALSE(w.WriteInPlace(
      c, 3, 30, 30, 4,
      [](uint8_t*, size_t, size_t* length) {
        *length = 5;  // more than it was given: refused
        return true;
      },
      &error));
  ASSERT_TRUE(w.Write(c, 4, 40, 40, copied.data(), copied.size(), &error)) << error;
  EXPECT_EQ(w.message_count(), 3u);
  ASSERT_TRUE(w.Close(&error)) << error;
  const Bytes file = ReadFile(path);
  std::filesystem::remove(path);
  const StreamResult res = StreamRead(file);
  EXPECT_EQ(res.error, "");
  ASSERT_EQ(res.messages.size(), 3u);
  EXPECT_EQ(res.messages[0].data, copied);
  EXPECT_EQ(res.messages[1].sequence, 2u);
  EXPECT_EQ(res.messages[1].data, (Bytes{9, 8}));
  EXPECT_EQ(res.messages[2].sequence, 4u);
  EXPECT_EQ(res.messages[2].data, copied);
}

}  // namespace
}  // namespace magpie::recording
