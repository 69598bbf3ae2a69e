// Writes the sample MCAP files mcap_check.mjs reads with the official TypeScript reader:
//   magpie_mcap_write_sample OUT_DIR
// OUT_DIR/{none,zstd,lz4}.mcap: 2 schemas, 2 channels, 1000 messages over several chunks, log
// times not monotonic, and the recorder's magpie_recorder Metadata record (as the recorder
// writes it on closing a file); OUT_DIR/<compression>_cut.mcap: a copy cut in the middle of the
// last chunk (so without the metadata); OUT_DIR/manifest.json: what the reader should find. Payloads follow a formula the
// script recomputes (Payload below). Exit 0 on success, 1 with a message on stderr otherwise.
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "magpie/recording/mcap_writer.hpp"
#include "magpie/recording/record_metadata.hpp"

namespace {

using magpie::recording::CompressionName;
using magpie::recording::McapWriter;
using magpie::recording::McapWriterOptions;

constexpr uint32_t kMessages = 1000;
constexpr uint32_t kBeforeLastChunk = 900;  // messages before the last chunk (Flush there)
constexpr uint64_t kT0 = 1'700'000'000'000'000'000ull;

std::vector<uint8_t> Payload(uint16_t channel, uint32_t sequence) {
  std::vector<uint8_t> b(16 + (sequence * 13u) % 97u);
  for (size_t k = 0; k < b.size(); ++k) {
    b[k] = static_cast<uint8_t>(sequence * 31u + k * 7u + channel * 101u);
  }
  return b;
}

uint64_t LogTime(uint32_t i) { return kT0 + i * 1'000'000ull - (i % 7 == 3 ? 3'000'000ull : 0); }

bool Fail(const std::string& message) {
  std::cerr << "magpie_mcap_write_sample: " << message << "\n";
  return false;
}

// Writes `path`; *last_chunk_offset = where the last chunk starts.
bool WriteFile(const std::string& path, McapWriterOptions::Compression compression,
               uint64_t* last_chunk_offset) {
  McapWriter w;
  McapWriterOptions options;
  options.compression = compression;
  options.chunk_size = 16 * 1024;
  std::string error;
  if (!w.Open(path, options, &error)) {
    return Fail(error);
  }
  const uint16_t point = w.AddSchema("geometry_msgs/msg/Point", "ros2msg",
                                     "float64 x\nfloat64 y\nfloat64 z\n", &error);
  const uint16_t text = w.AddSchema("std_msgs/msg/String", "ros2msg", "string data\n", &error);
  const uint16_t c1 = w.AddChannel(
      "/mav1/position", "cdr", point,
      {{"offered_qos_profiles", "- history: 1\n  depth: 10\n  reliability: 1\n"}}, &error);
  const uint16_t c2 = w.AddChannel("/mav1/status", "cdr", text, {}, &error);
  if (point == 0 || text == 0 || c1 == 0 || c2 == 0) {
    return Fail(error);
  }
  uint32_t seq[3] = {0, 0, 0};
  for (uint32_t i = 0; i < kMessages; ++i) {
    if (i == kBeforeLastChunk) {
      if (!w.Flush(&error)) {
        return Fail(error);
      }
      *last_chunk_offset = w.bytes_written();
    }
    const uint16_t ch = i % 3 == 2 ? c2 : c1;
    const uint32_t s = seq[ch]++;
    const std::vector<uint8_t> data = Payload(ch, s);
    if (!w.Write(ch, s, LogTime(i), LogTime(i) - 500, data.data(), data.size(), &error)) {
      return Fail(error);
    }
  }
  // What the recorder writes when it closes a file (record_metadata.hpp).
  magpie::recording::RecordFileMetadata md;
  md.closed_by = "stop";
  md.written = kMessages;
  md.written_by_topic = {{"/mav1/position", seq[c1]}, {"/mav1/status", seq[c2]}};
  md.dropped = 2;
  md.dropped_since_start = 2;
  md.dropped_by_topic = {{"/mav1/camera/image_raw", 2}};
  md.queue_max_bytes = 256000000;
  md.queue_high_water_bytes = 123456;
  md.bulk_types = "sensor_msgs::msg::dds_::Image_";
  if (!w.WriteMetadata(magpie::recording::kRecorderMetadataName,
                       magpie::recording::ToMetadata(md), &error) ||
      !w.Close(&error)) {
    return Fail(error);
  }
  return true;
}

// Copies `from` cut in the middle of the Chunk record at `chunk_offset`.
bool WriteCut(const std::string& from, const std::string& to, uint64_t chunk_offset) {
  std::ifstream in(from, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  if (bytes.size() < chunk_offset + 9 || bytes[chunk_offset] != 0x06) {
    return Fail(from + ": no Chunk record at offset " + std::to_string(chunk_offset));
  }
  uint64_t length = 0;
  for (int k = 0; k < 8; ++k) {
    length |= static_cast<uint64_t>(static_cast<uint8_t>(bytes[chunk_offset + 1 + k])) << (8 * k);
  }
  const uint64_t cut = chunk_offset + 9 + length / 2;
  std::ofstream out(to, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(cut));
  out.close();
  if (!out) {
    return Fail("cannot write " + to);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: magpie_mcap_write_sample OUT_DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  std::ostringstream manifest;
  manifest << "{\n  \"messages\": " << kMessages << ",\n  \"truncated_messages\": "
           << kBeforeLastChunk << ",\n  \"t0\": \"" << kT0 << "\",\n  \"files\": [";
  bool first = true;
  for (const auto compression :
       {McapWriterOptions::Compression::kNone, McapWriterOptions::Compression::kZstd,
        McapWriterOptions::Compression::kLz4}) {
    const std::string name = CompressionName(compression);
    const std::string stem = name.empty() ? "none" : name;
    uint64_t last_chunk = 0;
    if (!WriteFile(dir + "/" + stem + ".mcap", compression, &last_chunk) ||
        !WriteCut(dir + "/" + stem + ".mcap", dir + "/" + stem + "_cut.mcap", last_chunk)) {
      return 1;
    }
    manifest << (first ? "" : ",") << "\n    {\"file\": \"" << stem << ".mcap\", \"cut\": \""
             << stem << "_cut.mcap\", \"compression\": \"" << name << "\"}";
    first = false;
  }
  manifest << "\n  ]\n}\n";
  std::ofstream out(dir + "/manifest.json");
  out << manifest.str();
  out.close();
  if (!out) {
    std::cerr << "magpie_mcap_write_sample: cannot write " << dir << "/manifest.json\n";
    return 1;
  }
  std::cout << "wrote " << dir << "/{none,zstd,lz4}{,_cut}.mcap\n";
  return 0;
}
