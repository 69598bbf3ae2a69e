// The gripper MCU protocol's codec: byte-exact frames of every message (the expected bytes were
// computed by an independent implementation of COBS and CRC-16/CCITT-FALSE, Python's struct),
// COBS and CRC reference vectors, every error class of the parser, resynchronisation, and the
// fuzz harness at 10^5 inputs (magpie_fuzz_gripper_mcu runs it at 10^6 and more).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "magpie/gripper_mcu/fuzz.hpp"
#include "magpie/gripper_mcu/protocol.hpp"

namespace magpie::gripper_mcu {
namespace {

using Bytes = std::vector<uint8_t>;

std::vector<Message> FeedAll(Parser& p, const Bytes& b) {
  std::vector<Message> out;
  p.Feed(b.data(), b.size(), [&](const Message& m) { out.push_back(m); });
  return out;
}

// A frame around an arbitrary payload (type + fields), with a correct CRC.
Bytes FrameOf(Bytes payload) {
  const uint16_t crc = Crc16CcittFalse(payload.data(), payload.size());
  payload.push_back(static_cast<uint8_t>(crc));
  payload.push_back(static_cast<uint8_t>(crc >> 8));
  Bytes out(payload.size() + payload.size() / 254 + 2);
  out.resize(CobsEncode(payload.data(), payload.size(), out.data()));
  out.push_back(0);
  return out;
}

struct Golden {
  const char* name;
  Message message;
  Bytes wire;
};

std::vector<Golden> Goldens() {
  State s;
  s.mcu_time_us = 0xFFFFFF00;
  s.magnet = MagnetState::kOn;
  s.hall = {1200, -600, 0, 30000};
  s.pulse_count = 7;
  return {
      {"HELLO", Hello{1}, {0x05, 0x01, 0x01, 0x1F, 0x3E, 0x00}},
      {"PULSE",
       Pulse{0x1234, Direction::kOn, 20},
       {0x06, 0x02, 0x34, 0x12, 0x01, 0x14, 0x03, 0xF0, 0x0E, 0x00}},
      {"CONFIG", Config{50}, {0x03, 0x03, 0x32, 0x03, 0x3B, 0xF6, 0x00}},
      {"HELLO_ACK",
       HelloAck{1, 0x00010002},
       {0x04, 0x81, 0x01, 0x02, 0x02, 0x01, 0x03, 0x98, 0xEB, 0x00}},
      {"PULSE_ACK",
       PulseAck{0x1234, PulseResult::kRejectedTooSoon},
       {0x07, 0x82, 0x34, 0x12, 0x01, 0xC5, 0xD8, 0x00}},
      {"CONFIG_ACK",
       ConfigAck{50, ConfigResult::kOk},
       {0x03, 0x83, 0x32, 0x01, 0x03, 0xE1, 0x69, 0x00}},
      {"STATE", s, {0x02, 0x84, 0x09, 0xFF, 0xFF, 0xFF, 0x02, 0xB0, 0x04, 0xA8, 0xFD,
                    0x01, 0x04, 0x30, 0x75, 0x07, 0x01, 0x01, 0x03, 0x05, 0x31, 0x00}},
      {"BOOT",
       Boot{1, 0x00010002, ResetCause::kWatchdog},
       {0x04, 0x85, 0x01, 0x02, 0x02, 0x01, 0x04, 0x02, 0xC1, 0x35, 0x00}},
  };
}

TEST(GripperMcuProtocol, CrcAndCobsReferenceVectors) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc16CcittFalse(reinterpret_cast<const uint8_t*>(check.data()), check.size()), 0x29B1);
  // Cheshire & Baker's examples (as on Wikipedia's COBS page).
  const std::vector<std::pair<Bytes, Bytes>> cobs = {
      {{0x00}, {0x01, 0x01}},
      {{0x00, 0x00}, {0x01, 0x01, 0x01}},
      {{0x00, 0x11, 0x00}, {0x01, 0x02, 0x11, 0x01}},
      {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
      {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}},
      {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
  };
  for (const auto& [raw, encoded] : cobs) {
    Bytes out(raw.size() + 2);
    out.resize(CobsEncode(raw.data(), raw.size(), out.data()));
    EXPECT_EQ(out, encoded);
    Bytes back(encoded.size());
    size_t n = 0;
    ASSERT_TRUE(CobsDecode(encoded.data(), encoded.size(), back.data(), &n));
    back.resize(n);
    EXPECT_EQ(back, raw);
  }
  Bytes long_run(254);
  for (size_t i = 0; i < long_run.size(); ++i) long_run[i] = static_cast<uint8_t>(i % 255 + 1);
  Bytes out(long_run.size() + 3);
  out.resize(CobsEncode(long_run.data(), long_run.size(), out.data()));
  ASSERT_GE(out.size(), 255u);
  EXPECT_EQ(out[0], 0xFF);
  Bytes back(out.size());
  size_t n = 0;
  ASSERT_TRUE(CobsDecode(out.data(), out.size(), back.data(), &n));
  back.resize(n);
  EXPECT_EQ(back, long_run);
}

TEST(GripperMcuProtocol, EveryMessageIsByteExactBothWays) {
  for (const Golden& g : Goldens()) {
    SCOPED_TRACE(g.name);
    EXPECT_EQ(EncodeFrame(g.message), g.wire) << Describe(g.message);
    EXPECT_EQ(std::string(ToString(TypeOf(g.message))), g.name);
    EXPECT_EQ(g.wire.size(), PayloadSize(static_cast<uint8_t>(TypeOf(g.message))) + 4);
    Parser p;
    const std::vector<Message> got = FeedAll(p, g.wire);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_TRUE(got[0] == g.message) << Describe(got[0]) << " vs " << Describe(g.message);
    EXPECT_EQ(EncodeFrame(got[0]), g.wire);
    EXPECT_EQ(p.counters().frames, 1u);
    EXPECT_EQ(p.counters().ok, 1u);
    EXPECT_EQ(p.counters().errors(), 0u);
  }
  // The largest frame is STATE's: what the parser's buffer is sized for.
  EXPECT_EQ(Goldens()[6].wire.size(), kMaxWireFrame);
}

TEST(GripperMcuProtocol, ExtremeFieldValuesRoundTrip) {
  State s;
  s.mcu_time_us = 0xFFFFFFFF;
  s.magnet = MagnetState::kSwitchingOff;
  s.hall = {-30000, 30000, -1, 1};
  s.pulse_count = 0xFFFFFFFF;
  const std::vector<Message> messages = {
      Hello{255},
      Pulse{0xFFFF, Direction::kOff, kMaxPulseDurationMs},
      Pulse{0, Direction::kOn, kMinPulseDurationMs},
      Config{kMaxRateHz},
      HelloAck{0, 0xFFFFFFFF},
      PulseAck{0, PulseResult::kRejectedInvalid},
      ConfigAck{0xFFFF, ConfigResult::kRejected},
      s,
      Boot{0, 0, ResetCause::kPin},
  };
  Bytes stream;
  for (const Message& m : messages) AppendFrame(m, &stream);
  Parser p;
  const std::vector<Message> got = FeedAll(p, stream);
  ASSERT_EQ(got.size(), messages.size());
  for (size_t i = 0; i < messages.size(); ++i) {
    EXPECT_TRUE(got[i] == messages[i]) << Describe(got[i]) << " vs " << Describe(messages[i]);
  }
}

// CRC-16/CCITT-FALSE detects every single-bit error (and every burst up to 16 bits) in frames
// this short: no flipped bit of payload or CRC goes through.
TEST(GripperMcuProtocol, EverySingleBitErrorIsCaught) {
  int cases = 0;
  for (const Golden& g : Goldens()) {
    uint8_t raw[kMaxDecodedFrame];
    const size_t n = EncodePayload(g.message, raw);
    const uint16_t crc = Crc16CcittFalse(raw, n);
    raw[n] = static_cast<uint8_t>(crc);
    raw[n + 1] = static_cast<uint8_t>(crc >> 8);
    for (size_t byte = 0; byte < n + 2; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        Bytes damaged(raw, raw + n + 2);
        damaged[byte] ^= static_cast<uint8_t>(1u << bit);
        Bytes wire(damaged.size() + 2);
        wire.resize(CobsEncode(damaged.data(), damaged.size(), wire.data()));
        wire.push_back(0);
        Parser p;
        EXPECT_TRUE(FeedAll(p, wire).empty()) << g.name << " byte " << byte << " bit " << bit;
        EXPECT_EQ(p.counters().crc_errors, 1u);
        ++cases;
      }
    }
  }
  EXPECT_EQ(cases, 8 * (2 + 6 + 3 + 6 + 4 + 4 + 18 + 7 + 8 * 2));
}

TEST(GripperMcuProtocol, EveryTruncationIsCaught) {
  for (const Golden& g : Goldens()) {
    for (size_t keep = 0; keep + 1 < g.wire.size(); ++keep) {
      Bytes cut(g.wire.begin(), g.wire.begin() + static_cast<std::ptrdiff_t>(keep));
      cut.push_back(0);
      Parser p;
      EXPECT_TRUE(FeedAll(p, cut).empty()) << g.name << " cut to " << keep;
      const ParserCounters& c = p.counters();
      EXPECT_EQ(c.frames, keep == 0 ? 0u : 1u);  // a lone delimiter is idle fill
      EXPECT_EQ(c.ok, 0u);
      EXPECT_EQ(c.frames, c.errors());
    }
  }
}

TEST(GripperMcuProtocol, EachErrorClassIsCounted) {
  Parser p;
  auto feed = [&](const Bytes& b) { return FeedAll(p, b).size(); };
  // Out of range, each with a correct CRC: magnet 4, a Hall reading of 300.01 mT, result 4,
  // direction 2, reset cause 6, ConfigAck result 2.
  EXPECT_EQ(feed(FrameOf({0x84, 0, 0, 0, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0})), 0u);
  EXPECT_EQ(feed(FrameOf({0x84, 0, 0, 0, 0, 2, 0x31, 0x75, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0})), 0u);
  EXPECT_EQ(feed(FrameOf({0x82, 1, 0, 4})), 0u);
  EXPECT_EQ(feed(FrameOf({0x02, 1, 0, 2, 20, 0})), 0u);
  EXPECT_EQ(feed(FrameOf({0x85, 1, 0, 0, 0, 0, 6})), 0u);
  EXPECT_EQ(feed(FrameOf({0x83, 50, 0, 2})), 0u);
  EXPECT_EQ(p.counters().out_of_range, 6u);
  // -300.00 mT is in range; a duration of 0 ms and a rate of 0 Hz are the MCU's to reject.
  EXPECT_EQ(feed(FrameOf({0x84, 0, 0, 0, 0, 2, 0xD0, 0x8A, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0})), 1u);
  EXPECT_EQ(feed(FrameOf({0x02, 1, 0, 1, 0, 0})), 1u);
  EXPECT_EQ(feed(FrameOf({0x03, 0, 0})), 1u);
  // Unknown type, wrong length (one byte too many), short (one too few, and nothing at all).
  EXPECT_EQ(feed(FrameOf({0x7F, 1, 2, 3})), 0u);
  EXPECT_EQ(p.counters().unknown_types, 1u);
  EXPECT_EQ(feed(FrameOf({0x01, 1, 0})), 0u);
  EXPECT_EQ(p.counters().length_errors, 1u);
  EXPECT_EQ(feed(FrameOf({0x81, 1, 2, 3, 4})), 0u);
  EXPECT_EQ(feed({0x02, 0x01, 0x00}), 0u);  // COBS of {0x01}: shorter than type + CRC
  EXPECT_EQ(p.counters().short_frames, 2u);
  // Malformed COBS: a code running past the end.
  EXPECT_EQ(feed({0x09, 0x01, 0x02, 0x00}), 0u);
  EXPECT_EQ(p.counters().cobs_errors, 1u);
  // Oversize: more non-zero bytes than any frame, then the next frame is fine.
  Bytes junk(3 * kMaxWireFrame, 0x55);
  junk.push_back(0);
  EXPECT_EQ(feed(junk), 0u);
  EXPECT_EQ(p.counters().oversize, 1u);
  // Idle fill is nothing.
  const uint64_t frames = p.counters().frames;
  EXPECT_EQ(feed({0, 0, 0, 0}), 0u);
  EXPECT_EQ(p.counters().frames, frames);
  const ParserCounters& c = p.counters();
  EXPECT_EQ(c.frames, c.ok + c.errors());
  EXPECT_EQ(c.ok, 3u);
  EXPECT_EQ(p.last_error(), DecodeError::kOversize);
}

TEST(GripperMcuProtocol, ParserResynchronisesOnTheNextDelimiter) {
  const Bytes state = Goldens()[6].wire;
  // Line noise glued to the front of a frame costs that frame; noise ended by a zero costs
  // nothing else; half a frame (an MCU reset mid-write) costs only itself.
  Bytes stream = {0x13, 0x37, 0xAB};
  stream.insert(stream.end(), state.begin(), state.end());  // lost: merged with the noise
  stream.insert(stream.end(), {0x42, 0x42, 0x00});          // noise, its own bad frame
  stream.insert(stream.end(), state.begin(), state.end());  // decoded
  stream.insert(stream.end(), state.begin(), state.begin() + 9);
  stream.push_back(0);                                      // half a frame
  stream.insert(stream.end(), state.begin(), state.end());  // decoded
  for (size_t chunk : {stream.size(), size_t{1}, size_t{7}}) {
    Parser p;
    std::vector<Message> got;
    for (size_t at = 0; at < stream.size(); at += chunk) {
      const size_t n = std::min(chunk, stream.size() - at);
      p.Feed(stream.data() + at, n, [&](const Message& m) { got.push_back(m); });
    }
    ASSERT_EQ(got.size(), 2u) << "chunk " << chunk;
    EXPECT_TRUE(got[0] == Goldens()[6].message);
    EXPECT_TRUE(got[1] == Goldens()[6].message);
    EXPECT_EQ(p.counters().frames, 5u);
    EXPECT_EQ(p.counters().ok, 2u);
    EXPECT_EQ(p.counters().errors(), 3u);
    EXPECT_EQ(p.counters().bytes, stream.size());
  }
}

// 10^5 random, truncated and corrupted streams through the parser (one-shot and chunked) and the
// link: no crash, no NaN or out-of-range Hall value, no stamp in the future or going back,
// counters consistent, intact frames exact (fuzz.hpp).
TEST(GripperMcuParserFuzz, HundredThousandInputs) {
  FuzzStats s;
  RunFuzz(17, 100'000, &s);
  EXPECT_EQ(s.inputs, 100'000u);
  EXPECT_EQ(s.violations(), 0u) << "chunking " << s.chunking_mismatches << ", counters "
                                << s.counter_mismatches << ", intact " << s.intact_mismatches
                                << ", bad states " << s.bad_states;
  EXPECT_EQ(s.parser.frames, s.parser.ok + s.parser.errors());
  EXPECT_EQ(s.parser.ok, s.messages);
  // Every error class was exercised.
  EXPECT_GT(s.parser.cobs_errors, 0u);
  EXPECT_GT(s.parser.short_frames, 0u);
  EXPECT_GT(s.parser.crc_errors, 0u);
  EXPECT_GT(s.parser.length_errors + s.parser.unknown_types + s.parser.out_of_range, 0u);
  EXPECT_GT(s.parser.oversize, 0u);
  EXPECT_GT(s.link_states, 10'000u);
  // CRC-16 lets about 1 in 65536 damaged frames through; far fewer here since the length and
  // fields must be valid too.
  EXPECT_LE(s.undetected * 65536, s.damaged_frames * 4)
      << s.undetected << " of " << s.damaged_frames;
  std::printf(
      "fuzz: %llu inputs, %llu bytes, %llu frames seen (%llu ok, %llu errors), %llu "
      "damaged frames put in, %llu undetected, %llu link states\n",
      static_cast<unsigned long long>(s.inputs), static_cast<unsigned long long>(s.bytes),
      static_cast<unsigned long long>(s.parser.frames),
      static_cast<unsigned long long>(s.parser.ok),
      static_cast<unsigned long long>(s.parser.errors()),
      static_cast<unsigned long long>(s.damaged_frames),
      static_cast<unsigned long long>(s.undetected),
      static_cast<unsigned long long>(s.link_states));
}

}  // namespace
}  // namespace magpie::gripper_mcu
