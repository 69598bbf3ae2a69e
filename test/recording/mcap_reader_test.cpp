// McapReader: files written by McapWriter read back exactly (each compression, several chunks,
// Flush, unused channels), cut files read up to their last complete chunk without an error,
// corruption (CRC, framing, undefined channels) and non-MCAP input reported with the file name,
// and hand-built files exercising what McapWriter never writes (records outside chunks, skipped
// opcodes, CRC 0).
#include "magpie/recording/mcap_reader.hpp"

#include "magpie/recording/mcap_writer.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace magpie::recording {
namespace {

using Compression = McapWriterOptions::Compression;
using Bytes = std::vector<uint8_t>;

struct Case {
  Compression compression;
  const char* name;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

const Case kCases[] = {{Compression::kNone, "none"},
                       {Compression::kZstd, "zstd"},
                       {Compression::kLz4, "lz4"}};

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("magpie_mcap_reader_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

Bytes ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteFile(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

uint64_t GetLe(const Bytes& b, size_t pos, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) {
    v |= static_cast<uint64_t>(b.at(pos + static_cast<size_t>(i))) << (8 * i);
  }
  return v;
}

// Top-level records of a file (offset, opcode, total size), walked from after the magic.
struct TopRecord {
  size_t offset;
  uint8_t op;
  size_t total;
};
std::vector<TopRecord> TopRecords(const Bytes& file) {
  std::vector<TopRecord> out;
  size_t pos = 8;
  while (pos + 9 <= file.size()) {
    const uint8_t op = file[pos];
    const size_t total = 9 + static_cast<size_t>(GetLe(file, pos + 1, 8));
    if (pos + total > file.size()) {
      break;
    }
    out.push_back({pos, op, total});
    pos += total;
    if (op == 0x02) {
      break;  // Footer: the magic follows
    }
  }
  return out;
}

struct Expected {
  std::vector<McapMessage> messages;  // in write order
  std::vector<size_t> per_chunk;      // messages in each chunk, in file order (filled by caller)
};

Bytes RandomBytes(std::mt19937& rng, size_t n) {
  Bytes b(n);
  for (auto& x : b) {
    x = static_cast<uint8_t>(rng());
  }
  return b;
}

void WriteMessage(McapWriter& w, Expected& e, uint16_t channel, uint32_t sequence,
                  uint64_t log_time, uint64_t publish_time, Bytes data) {
  std::string error;
  ASSERT_TRUE(w.Write(channel, sequence, log_time, publish_time, data.data(), data.size(), &error))
      << error;
  McapMessage m;
  m.channel_id = channel;
  m.sequence = sequence;
  m.log_time_ns = log_time;
  m.publish_time_ns = publish_time;
  m.data = std::move(data);
  e.messages.push_back(std::move(m));
}

struct ReadResult {
  std::vector<McapMessage> messages;
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  bool truncated = false;
  std::string error;
  std::string open_error;
};

// Reads every message; checks each message's channel (and its schema) is known when returned.
ReadResult ReadAll(const std::string& path) {
  ReadResult r;
  McapReader reader;
  if (!reader.Open(path, &r.open_error)) {
    EXPECT_EQ(r.open_error, reader.error());
    return r;
  }
  McapMessage m;
  while (reader.Next(&m)) {
    const auto c = reader.channels().find(m.channel_id);
    EXPECT_NE(c, reader.channels().end()) << "message before its channel";
    if (c != reader.channels().end() && c->second.schema_id != 0) {
      EXPECT_EQ(reader.schemas().count(c->second.schema_id), 1u) << "channel before its schema";
    }
    r.messages.push_back(m);
  }
  EXPECT_FALSE(reader.Next(&m)) << "Next() stays false at the end";
  r.schemas = reader.schemas();
  r.channels = reader.channels();
  r.truncated = reader.truncated();
  r.error = reader.error();
  return r;
}

void ExpectSameMessages(const std::vector<McapMessage>& got, const std::vector<McapMessage>& want,
                        size_t count) {
  ASSERT_EQ(got.size(), count);
  ASSERT_GE(want.size(), count);
  for (size_t i = 0; i < count; ++i) {
    EXPECT_EQ(got[i].channel_id, want[i].channel_id) << i;
    EXPECT_EQ(got[i].sequence, want[i].sequence) << i;
    EXPECT_EQ(got[i].log_time_ns, want[i].log_time_ns) << i;
    EXPECT_EQ(got[i].publish_time_ns, want[i].publish_time_ns) << i;
    EXPECT_EQ(got[i].data, want[i].data) << i;
  }
}

const std::map<std::string, std::string> kQos{
    {"offered_qos_profiles", "- history: keep_last\n  depth: 10\n"}, {"type", "x"}};

// Two schemas, four channels (one without schema, one never used). Messages of varied sizes
// (empty, small, larger than a chunk), non-monotonic times, a Flush in the middle; chunk_size
// small so there are many chunks. `per_chunk` is not filled.
Expected WriteRoundTripFile(const std::string& path, Compression compression, bool crc = true,
                            bool close = true) {
  Expected e;
  McapWriter w;
  McapWriterOptions options;
  options.compression = compression;
  options.chunk_size = 2048;
  options.crc = crc;
  options.library = "magpie-test";
  std::string error;
  EXPECT_TRUE(w.Open(path, options, &error)) << error;
  const uint16_t s1 = w.AddSchema("geometry_msgs/msg/Point", "ros2msg", "float64 x\nfloat64 y\n");
  const uint16_t s2 = w.AddSchema("std_msgs/msg/String", "ros2msg", std::string("string\0data\n", 12));
  const uint16_t c1 = w.AddChannel("/mav1/point", "cdr", s1, kQos);
  const uint16_t c2 = w.AddChannel("/mav1/text", "cdr", s2, {});
  const uint16_t c3 = w.AddChannel("/raw", "application/octet-stream", 0, {{"k", ""}});
  const uint16_t unused = w.AddChannel("/unused", "cdr", s1, {});
  EXPECT_EQ(unused, 4);
  std::mt19937 rng(7);
  const uint16_t ids[3] = {c1, c2, c3};
  uint32_t seq[5] = {0, 0, 0, 0, 0};
  const uint64_t t0 = 1'700'000'000'000'000'000ull;
  for (uint32_t i = 0; i < 300; ++i) {
    if (i == 150) {
      EXPECT_TRUE(w.Flush(&error)) << error;
    }
    const uint16_t c = ids[i % 3];
    size_t size = (i * 37u) % 200u;
    if (i == 10) {
      size = 0;
    } else if (i == 77) {
      size = 10000;  // a chunk of its own
    }
    const uint64_t log = t0 + i * 1'000'000ull - (i % 5 == 2 ? 4'000'000ull : 0ull);
    WriteMessage(w, e, c, seq[c]++ * 2u + 0xFFFF0000u, log, log - 123, RandomBytes(rng, size));
  }
  if (close) {
    EXPECT_TRUE(w.Close(&error)) << error;
  } else {
    EXPECT_TRUE(w.Flush(&error)) << error;
    // The writer is destroyed here, which Close()s: copy the flushed file first.
    std::filesystem::copy_file(path, path + ".open", std::filesystem::copy_options::overwrite_existing);
  }
  return e;
}

class McapReaderCompression : public ::testing::TestWithParam<Case> {};

TEST_P(McapReaderCompression, RoundTripsWhatMcapWriterWrote) {
  const std::string path = TempPath(std::string("roundtrip_") + GetParam().name + ".mcap");
  const Expected e = WriteRoundTripFile(path, GetParam().compression);

  size_t chunks = 0;
  for (const TopRecord& r : TopRecords(ReadFile(path))) {
    chunks += r.op == 0x06 ? 1u : 0u;
  }
  EXPECT_GE(chunks, 5u);

  McapReader reader;
  std::string error;
  ASSERT_TRUE(reader.Open(path, &error)) << error;
  EXPECT_EQ(reader.profile(), "ros2");
  EXPECT_EQ(reader.library(), "magpie-test");
  EXPECT_EQ(reader.path(), path);
  EXPECT_TRUE(reader.is_open());
  EXPECT_EQ(reader.error(), "");
  EXPECT_TRUE(reader.schemas().empty());
  EXPECT_TRUE(reader.channels().empty());
  std::vector<McapMessage> got;
  McapMessage m;
  while (reader.Next(&m)) {
    got.push_back(m);
  }
  EXPECT_EQ(reader.error(), "");
  EXPECT_FALSE(reader.truncated());
  ExpectSameMessages(got, e.messages, e.messages.size());

  ASSERT_EQ(reader.schemas().size(), 2u);
  const McapSchema& s1 = reader.schemas().at(1);
  EXPECT_EQ(s1.id, 1);
  EXPECT_EQ(s1.name, "geometry_msgs/msg/Point");
  EXPECT_EQ(s1.encoding, "ros2msg");
  EXPECT_EQ(s1.data, "float64 x\nfloat64 y\n");
  const McapSchema& s2 = reader.schemas().at(2);
  EXPECT_EQ(s2.name, "std_msgs/msg/String");
  EXPECT_EQ(s2.data, std::string("string\0data\n", 12));

  ASSERT_EQ(reader.channels().size(), 4u) << "the unused channel (after the chunks) too";
  const McapChannel& c1 = reader.channels().at(1);
  EXPECT_EQ(c1.id, 1);
  EXPECT_EQ(c1.schema_id, 1);
  EXPECT_EQ(c1.topic, "/mav1/point");
  EXPECT_EQ(c1.message_encoding, "cdr");
  EXPECT_EQ(c1.metadata, kQos);
  EXPECT_EQ(reader.channels().at(2).schema_id, 2);
  EXPECT_TRUE(reader.channels().at(2).metadata.empty());
  const McapChannel& c3 = reader.channels().at(3);
  EXPECT_EQ(c3.schema_id, 0);
  EXPECT_EQ(c3.topic, "/raw");
  EXPECT_EQ(c3.message_encoding, "application/octet-stream");
  EXPECT_EQ(c3.metadata, (std::map<std::string, std::string>{{"k", ""}}));
  EXPECT_EQ(reader.channels().at(4).topic, "/unused");
  std::filesystem::remove(path);
}

TEST_P(McapReaderCompression, ReadsAFileWithoutCrcs) {
  const std::string path = TempPath(std::string("nocrc_") + GetParam().name + ".mcap");
  const Expected e = WriteRoundTripFile(path, GetParam().compression, /*crc=*/false);
  const ReadResult r = ReadAll(path);
  EXPECT_EQ(r.open_error, "");
  EXPECT_EQ(r.error, "");
  EXPECT_FALSE(r.truncated);
  ExpectSameMessages(r.messages, e.messages, e.messages.size());
  std::filesystem::remove(path);
}

TEST_P(McapReaderCompression, ReadsAFileStillOpenAfterFlushAsTruncated) {
  const std::string path = TempPath(std::string("open_") + GetParam().name + ".mcap");
  const Expected e = WriteRoundTripFile(path, GetParam().compression, true, /*close=*/false);
  const ReadResult r = ReadAll(path + ".open");
  EXPECT_EQ(r.open_error, "");
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(r.truncated) << "no DataEnd yet";
  ExpectSameMessages(r.messages, e.messages, e.messages.size());
  EXPECT_EQ(r.channels.size(), 3u) << "the unused channel is only written by Close()";
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".open");
}

// Writes 4 flushed chunks of 20 messages, each flush's file size noted.
struct FlushedFile {
  Expected expected;
  std::vector<uint64_t> chunk_starts;  // file offset where each chunk's Chunk record begins
  std::vector<uint64_t> chunk_ends;    // ... and where its message indexes end
};
FlushedFile WriteFlushedChunks(const std::string& path, Compression compression, int chunks,
                               int per_chunk, size_t payload) {
  FlushedFile f;
  McapWriter w;
  McapWriterOptions options;
  options.compression = compression;
  options.chunk_size = 1u << 20;
  std::string error;
  EXPECT_TRUE(w.Open(path, options, &error)) << error;
  const uint16_t s = w.AddSchema("std_msgs/msg/String", "ros2msg", "string data\n");
  const uint16_t c = w.AddChannel("/a", "cdr", s, kQos);
  const uint16_t d = w.AddChannel("/b", "cdr", 0, {});
  std::mt19937 rng(11);
  uint32_t seq = 0;
  for (int k = 0; k < chunks; ++k) {
    f.chunk_starts.push_back(w.bytes_written());
    for (int i = 0; i < per_chunk; ++i, ++seq) {
      WriteMessage(w, f.expected, seq % 2 == 0 ? c : d, seq, 1000u + seq, 2000u + seq,
                   RandomBytes(rng, payload + seq % 7));
    }
    EXPECT_TRUE(w.Flush(&error)) << error;
    f.chunk_ends.push_back(w.bytes_written());
    f.expected.per_chunk.push_back(static_cast<size_t>(per_chunk));
  }
  EXPECT_TRUE(w.Close(&error)) << error;
  return f;
}

TEST_P(McapReaderCompression, AFileCutInTheLastChunkReturnsTheCompleteChunksOnly) {
  const std::string path = TempPath(std::string("cut_") + GetParam().name + ".mcap");
  const FlushedFile f = WriteFlushedChunks(path, GetParam().compression, 4, 20, 300);
  const Bytes file = ReadFile(path);
  // The last chunk: its record starts at chunk_starts.back().
  const size_t start = static_cast<size_t>(f.chunk_starts.back());
  ASSERT_EQ(file.at(start), 0x06);
  const size_t chunk_total = 9 + static_cast<size_t>(GetLe(file, start + 1, 8));
  const std::string cut_path = path + ".cut";
  WriteFile(cut_path, Bytes(file.begin(), file.begin() + static_cast<long>(start + chunk_total / 2)));

  const ReadResult r = ReadAll(cut_path);
  EXPECT_EQ(r.open_error, "");
  EXPECT_EQ(r.error, "") << "a cut file is not an error";
  EXPECT_TRUE(r.truncated);
  ExpectSameMessages(r.messages, f.expected.messages, 3 * 20);
  EXPECT_EQ(r.channels.size(), 2u);
  std::filesystem::remove(path);
  std::filesystem::remove(cut_path);
}

// Every cut length: Open fails only before the Header is complete; afterwards exactly the
// messages of the chunks entirely inside the cut come back, no error, truncated unless the
// DataEnd record made it.
TEST_P(McapReaderCompression, AFileCutAtAnyByteReadsUpToItsLastCompleteChunk) {
  const std::string path = TempPath(std::string("everycut_") + GetParam().name + ".mcap");
  const FlushedFile f = WriteFlushedChunks(path, GetParam().compression, 3, 3, 20);
  const Bytes file = ReadFile(path);
  std::vector<size_t> chunk_record_ends;
  size_t data_end = 0;
  size_t header_end = 0;
  for (const TopRecord& r : TopRecords(file)) {
    if (r.op == 0x01) {
      header_end = r.offset + r.total;
    } else if (r.op == 0x06) {
      chunk_record_ends.push_back(r.offset + r.total);
    } else if (r.op == 0x0F) {
      data_end = r.offset + r.total;
    }
  }
  ASSERT_EQ(chunk_record_ends.size(), 3u);
  ASSERT_GT(data_end, 0u);
  const std::string cut_path = path + ".cut";
  for (size_t size = 0; size < file.size(); ++size) {
    WriteFile(cut_path, Bytes(file.begin(), file.begin() + static_cast<long>(size)));
    const ReadResult r = ReadAll(cut_path);
    if (size < header_end) {
      ASSERT_NE(r.open_error, "") << "cut at " << size;
      ASSERT_NE(r.open_error.find(cut_path), std::string::npos) << r.open_error;
      continue;
    }
    ASSERT_EQ(r.open_error, "") << "cut at " << size;
    ASSERT_EQ(r.error, "") << "cut at " << size;
    ASSERT_EQ(r.truncated, size < data_end) << "cut at " << size;
    size_t expected = 0;
    for (size_t k = 0; k < chunk_record_ends.size(); ++k) {
      expected += chunk_record_ends[k] <= size ? f.expected.per_chunk[k] : 0u;
    }
    ASSERT_EQ(r.messages.size(), expected) << "cut at " << size;
  }
  std::filesystem::remove(path);
  std::filesystem::remove(cut_path);
}

// A byte flipped in the middle of the second chunk's records: the first chunk's messages come
// back, then a CRC error naming the file. Random payloads leave the compressors nothing to
// compress, so the flip changes the output rather than breaking the compressed stream.
TEST_P(McapReaderCompression, AFlippedByteInAChunkIsACrcErrorNamingTheFile) {
  const std::string path = TempPath(std::string("flip_") + GetParam().name + ".mcap");
  const FlushedFile f = WriteFlushedChunks(path, GetParam().compression, 3, 10, 500);
  Bytes file = ReadFile(path);
  const size_t start = static_cast<size_t>(f.chunk_starts[1]);
  ASSERT_EQ(file.at(start), 0x06);
  const size_t chunk_total = 9 + static_cast<size_t>(GetLe(file, start + 1, 8));
  file.at(start + chunk_total / 2) ^= 0x10;
  WriteFile(path, file);

  const ReadResult r = ReadAll(path);
  EXPECT_EQ(r.open_error, "");
  EXPECT_NE(r.error.find("CRC"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(path), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("offset " + std::to_string(start)), std::string::npos) << r.error;
  EXPECT_FALSE(r.truncated);
  ExpectSameMessages(r.messages, f.expected.messages, 10);
  std::filesystem::remove(path);
}

// A flip anywhere in a chunk's records field (compressed stream framing included): either an
// error naming the file and no message from the chunk, or (a few bits of a compressed stream do
// not change what it decompresses to, e.g. an lz4 match offset turned into 0 copying bytes that
// happen to be equal) exactly the original messages. Never different data.
TEST_P(McapReaderCompression, AFlippedByteAnywhereInAChunkNeverGivesWrongMessages) {
  const std::string path = TempPath(std::string("flipall_") + GetParam().name + ".mcap");
  const FlushedFile f = WriteFlushedChunks(path, GetParam().compression, 1, 6, 40);
  const Bytes original = ReadFile(path);
  const size_t start = static_cast<size_t>(f.chunk_starts[0]);
  const size_t chunk_total = 9 + static_cast<size_t>(GetLe(original, start + 1, 8));
  const size_t compression_len = static_cast<size_t>(GetLe(original, start + 9 + 28, 4));
  const size_t records = start + 9 + 32 + compression_len + 8;  // first byte of `records`
  size_t errors = 0;
  for (size_t pos = records; pos < start + chunk_total; ++pos) {
    Bytes file = original;
    file[pos] ^= 0x01;
    WriteFile(path, file);
    const ReadResult r = ReadAll(path);
    ASSERT_EQ(r.open_error, "");
    if (r.error.empty()) {
      ExpectSameMessages(r.messages, f.expected.messages, f.expected.messages.size());
      ASSERT_FALSE(::testing::Test::HasFailure()) << "flip at " << pos - records;
    } else {
      ++errors;
      ASSERT_NE(r.error.find(path), std::string::npos) << r.error;
      ASSERT_TRUE(r.messages.empty()) << "flip at " << pos - records << ": " << r.error;
    }
  }
  const size_t flips = start + chunk_total - records;
  EXPECT_GE(errors, flips - flips / 20) << "nearly every flip is caught";
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(AllCompressions, McapReaderCompression, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& case_info) {
                           return std::string(case_info.param.name);
                         });

TEST(McapReader, ANonMcapFileIsAClearError) {
  const std::string path = TempPath("not.mcap");
  const std::string text = "this is a text file, certainly not MCAP\n";
  WriteFile(path, Bytes(text.begin(), text.end()));
  McapReader reader;
  std::string error;
  EXPECT_FALSE(reader.Open(path, &error));
  EXPECT_NE(error.find("not an MCAP file"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_EQ(reader.error(), error);
  EXPECT_FALSE(reader.is_open());
  McapMessage m;
  EXPECT_FALSE(reader.Next(&m));
  EXPECT_EQ(reader.error(), error);

  WriteFile(path, {});
  EXPECT_FALSE(reader.Open(path, &error));
  EXPECT_NE(error.find("empty"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;

  WriteFile(path, {0x89, 'M', 'C', 'A', 'P', 0x31, '\r', '\n', 1, 0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_FALSE(reader.Open(path, &error));
  EXPECT_NE(error.find("major version"), std::string::npos) << error;

  std::filesystem::remove(path);
  EXPECT_FALSE(reader.Open(path, &error));
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;

  const std::string dir = TempPath("a_directory");
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(reader.Open(dir, &error));
  EXPECT_NE(error.find(dir), std::string::npos) << error;
  std::filesystem::remove(dir);
}

TEST(McapReader, AnEmptyPathIsAClearError) {
  McapReader reader;
  std::string error;
  EXPECT_FALSE(reader.Open("", &error));
  EXPECT_NE(error.find("empty path"), std::string::npos) << error;
  EXPECT_EQ(reader.error(), error);
  McapMessage m;
  EXPECT_FALSE(reader.Next(&m));
  EXPECT_FALSE(reader.truncated());
  EXPECT_FALSE(reader.Open("", nullptr)) << "a null error pointer is allowed";
}

TEST(McapReader, NextWithoutOpenReturnsFalse) {
  McapReader reader;
  McapMessage m;
  EXPECT_FALSE(reader.Next(&m));
  EXPECT_NE(reader.error(), "");
}

TEST(McapReader, OpeningAgainStartsOverAndMovesWork) {
  const std::string a = TempPath("again_a.mcap");
  const std::string b = TempPath("again_b.mcap");
  const Expected ea = WriteRoundTripFile(a, Compression::kZstd);
  const FlushedFile fb = WriteFlushedChunks(b, Compression::kLz4, 2, 5, 10);
  McapReader reader;
  std::string error;
  ASSERT_TRUE(reader.Open(a, &error)) << error;
  McapMessage m;
  ASSERT_TRUE(reader.Next(&m));
  ASSERT_TRUE(reader.Open(b, &error)) << error;
  EXPECT_TRUE(reader.channels().empty());
  McapReader moved(std::move(reader));
  std::vector<McapMessage> got;
  while (moved.Next(&m)) {
    got.push_back(m);
  }
  EXPECT_EQ(moved.error(), "");
  ExpectSameMessages(got, fb.expected.messages, 10);
  EXPECT_EQ(moved.channels().size(), 2u);
  (void)ea;
  std::filesystem::remove(a);
  std::filesystem::remove(b);
}

// ---------------------------------------------------------------------------------------------
// Hand-built files: what McapWriter never writes.

class Builder {
public:
  Builder() {
    bytes_ = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
    Bytes header;
    Str(header, "ros1");
    Str(header, "hand");
    Record(bytes_, 0x01, header);
  }
  static void Le(Bytes& b, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) {
      b.push_back(static_cast<uint8_t>(v >> (8 * i)));
    }
  }
  static void Str(Bytes& b, const std::string& s) {
    Le(b, s.size(), 4);
    b.insert(b.end(), s.begin(), s.end());
  }
  static void Record(Bytes& out, uint8_t op, const Bytes& content) {
    out.push_back(op);
    Le(out, content.size(), 8);
    out.insert(out.end(), content.begin(), content.end());
  }
  static Bytes Schema(uint16_t id, const std::string& name) {
    Bytes c;
    Le(c, id, 2);
    Str(c, name);
    Str(c, "ros1msg");
    Str(c, "int32 x\n");
    Bytes r;
    Record(r, 0x03, c);
    return r;
  }
  static Bytes Channel(uint16_t id, uint16_t schema, const std::string& topic) {
    Bytes c;
    Le(c, id, 2);
    Le(c, schema, 2);
    Str(c, topic);
    Str(c, "ros1");
    Bytes map;
    Str(map, "key");
    Str(map, "value");
    Le(c, map.size(), 4);
    c.insert(c.end(), map.begin(), map.end());
    c.push_back(0xAB);  // an unknown trailing field: ignored
    Bytes r;
    Record(r, 0x04, c);
    return r;
  }
  static Bytes Message(uint16_t channel, uint32_t seq, uint64_t time, const Bytes& data) {
    Bytes c;
    Le(c, channel, 2);
    Le(c, seq, 4);
    Le(c, time, 8);
    Le(c, time + 1, 8);
    c.insert(c.end(), data.begin(), data.end());
    Bytes r;
    Record(r, 0x05, c);
    return r;
  }
  // An uncompressed chunk with CRC 0 (not checked).
  static Bytes Chunk(const Bytes& records) {
    Bytes c;
    Le(c, 0, 8);
    Le(c, 0, 8);
    Le(c, records.size(), 8);
    Le(c, 0, 4);
    Str(c, "");
    Le(c, records.size(), 8);
    c.insert(c.end(), records.begin(), records.end());
    Bytes r;
    Record(r, 0x06, c);
    return r;
  }
  Builder& Add(const Bytes& raw) {
    bytes_.insert(bytes_.end(), raw.begin(), raw.end());
    return *this;
  }
  Builder& Add(uint8_t op, const Bytes& content) {
    Record(bytes_, op, content);
    return *this;
  }
  Bytes Finish() {
    Bytes data_end;
    Le(data_end, 0, 4);
    Record(bytes_, 0x0F, data_end);
    Bytes footer(20, 0);
    Record(bytes_, 0x02, footer);
    bytes_.insert(bytes_.end(), {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
    return bytes_;
  }
  const Bytes& bytes() const { return bytes_; }

private:
  Bytes bytes_;
};

TEST(McapReader, ReadsRecordsOutsideChunksAndSkipsWhatItDoesNotNeed) {
  const std::string path = TempPath("hand.mcap");
  Builder b;
  b.Add(Builder::Schema(0, "ignored"))  // schema id 0: ignored
      .Add(Builder::Schema(5, "pkg/Five"))
      .Add(Builder::Channel(9, 5, "/nine"))
      .Add(Builder::Message(9, 1, 100, {1, 2, 3}))
      .Add(0x80, {1, 2, 3, 4})  // a private record
      .Add(0x0C, [] {  // Metadata: name, Map<string, string>, then an unknown trailing field
        Bytes c;
        Builder::Str(c, "magpie_recorder");
        Bytes map;
        Builder::Str(map, "dropped");
        Builder::Str(map, "3");
        Builder::Le(c, map.size(), 4);
        c.insert(c.end(), map.begin(), map.end());
        c.insert(c.end(), 6, 0);
        return c;
      }())
      .Add(0x09, Bytes(1000, 7))  // Attachment (skipped unread)
      .Add(Builder::Channel(9, 5, "/nine"))  // an identical repeat is fine
      .Add(Builder::Chunk([] {
        Bytes r = Builder::Channel(10, 0, "/ten");
        const Bytes m1 = Builder::Message(10, 2, 200, {});
        const Bytes priv = {0xF0, 0, 0, 0, 0, 0, 0, 0, 0};  // empty private record in a chunk
        const Bytes m2 = Builder::Message(9, 3, 300, {9});
        r.insert(r.end(), m1.begin(), m1.end());
        r.insert(r.end(), priv.begin(), priv.end());
        r.insert(r.end(), m2.begin(), m2.end());
        return r;
      }()))
      .Add(0x07, Bytes(6, 0))  // a Message Index
      .Add(Builder::Chunk({}))  // an empty chunk
      .Add(Builder::Message(10, 4, 400, Bytes(5000, 0x5A)));
  Bytes file = b.Finish();
  WriteFile(path, file);

  McapReader reader;
  std::string error;
  ASSERT_TRUE(reader.Open(path, &error)) << error;
  EXPECT_EQ(reader.profile(), "ros1");
  EXPECT_EQ(reader.library(), "hand");
  std::vector<McapMessage> got;
  McapMessage m;
  while (reader.Next(&m)) {
    got.push_back(m);
  }
  EXPECT_EQ(reader.error(), "");
  EXPECT_FALSE(reader.truncated());
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0].channel_id, 9);
  EXPECT_EQ(got[0].sequence, 1u);
  EXPECT_EQ(got[0].log_time_ns, 100u);
  EXPECT_EQ(got[0].publish_time_ns, 101u);
  EXPECT_EQ(got[0].data, (Bytes{1, 2, 3}));
  EXPECT_EQ(got[1].channel_id, 10);
  EXPECT_TRUE(got[1].data.empty());
  EXPECT_EQ(got[2].channel_id, 9);
  EXPECT_EQ(got[2].data, (Bytes{9}));
  EXPECT_EQ(got[3].sequence, 4u);
  EXPECT_EQ(got[3].data, Bytes(5000, 0x5A));
  ASSERT_EQ(reader.schemas().size(), 1u);
  EXPECT_EQ(reader.schemas().at(5).name, "pkg/Five");
  ASSERT_EQ(reader.channels().size(), 2u);
  EXPECT_EQ(reader.channels().at(9).metadata,
            (std::map<std::string, std::string>{{"key", "value"}}));
  EXPECT_EQ(reader.channels().at(10).schema_id, 0);
  ASSERT_EQ(reader.metadata().size(), 1u);
  EXPECT_EQ(reader.metadata()[0].name, "magpie_recorder");
  EXPECT_EQ(reader.metadata()[0].metadata, (std::map<std::string, std::string>{{"dropped", "3"}}));
  std::filesystem::remove(path);
}

// Reads a hand-built file to its end; returns the error (empty if none).
std::string HandBuiltError(const Bytes& file, size_t* messages) {
  const std::string path = TempPath("bad.mcap");
  WriteFile(path, file);
  const ReadResult r = ReadAll(path);
  std::filesystem::remove(path);
  *messages = r.messages.size();
  EXPECT_NE(r.error.find(path), std::string::npos) << r.error;
  EXPECT_FALSE(r.truncated);
  return r.error;
}

TEST(McapReader, ARecordRunningPastItsChunkIsAnError) {
  Bytes inner = Builder::Channel(1, 0, "/a");
  const Bytes msg = Builder::Message(1, 0, 0, {1, 2, 3});
  inner.insert(inner.end(), msg.begin(), msg.end());
  inner.push_back(0x05);  // a Message whose length (16 bytes) runs past the chunk
  Builder::Le(inner, 16, 8);
  inner.insert(inner.end(), 4, 0);
  Builder b;
  b.Add(Builder::Chunk(inner));
  size_t n = 0;
  const std::string error = HandBuiltError(b.Finish(), &n);
  EXPECT_NE(error.find("runs past the end of the chunk"), std::string::npos) << error;
  EXPECT_EQ(n, 0u) << "a damaged chunk returns none of its messages";
}

TEST(McapReader, AMessageOnAnUndefinedChannelIsAnError) {
  Builder b;
  b.Add(Builder::Channel(1, 0, "/a")).Add(Builder::Message(1, 0, 0, {})).Add(
      Builder::Message(2, 0, 0, {}));
  size_t n = 0;
  const std::string error = HandBuiltError(b.Finish(), &n);
  EXPECT_NE(error.find("channel 2"), std::string::npos) << error;
  EXPECT_EQ(n, 1u);
}

TEST(McapReader, AChannelOnAnUndefinedSchemaIsAnError) {
  Builder b;
  b.Add(Builder::Channel(1, 3, "/a"));
  size_t n = 0;
  const std::string error = HandBuiltError(b.Finish(), &n);
  EXPECT_NE(error.find("schema id 3"), std::string::npos) << error;
}

TEST(McapReader, ConflictingDefinitionsOfAnIdAreAnError) {
  Builder b;
  b.Add(Builder::Channel(1, 0, "/a")).Add(Builder::Channel(1, 0, "/b"));
  size_t n = 0;
  const std::string error = HandBuiltError(b.Finish(), &n);
  EXPECT_NE(error.find("redefines channel id 1"), std::string::npos) << error;
}

TEST(McapReader, AnUnknownCompressionIsAnError) {
  Bytes c;
  Builder::Le(c, 0, 8);
  Builder::Le(c, 0, 8);
  Builder::Le(c, 3, 8);
  Builder::Le(c, 0, 4);
  Builder::Str(c, "brotli");
  Builder::Le(c, 3, 8);
  c.insert(c.end(), {1, 2, 3});
  Builder b;
  b.Add(0x06, c);
  size_t n = 0;
  const std::string error = HandBuiltError(b.Finish(), &n);
  EXPECT_NE(error.find("unsupported compression 'brotli'"), std::string::npos) << error;
}

TEST(McapReader, AFileWithoutDataEndIsTruncatedNotAnError) {
  const std::string path = TempPath("nodataend.mcap");
  Builder b;
  b.Add(Builder::Channel(1, 0, "/a")).Add(Builder::Message(1, 0, 0, {4}));
  WriteFile(path, b.bytes());
  const ReadResult r = ReadAll(path);
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(r.messages.size(), 1u);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace magpie::recording
