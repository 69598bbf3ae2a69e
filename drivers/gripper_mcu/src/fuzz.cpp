#include "magpie/gripper_mcu/fuzz.hpp"

#include <algorithm>
#include <cmath>

#include "magpie/gripper_mcu/link.hpp"

namespace magpie::gripper_mcu {
namespace {

using Rng = std::mt19937_64;
using Bytes = std::vector<uint8_t>;

uint64_t Uniform(Rng& rng, uint64_t lo, uint64_t hi) {  // inclusive
  return std::uniform_int_distribution<uint64_t>(lo, hi)(rng);
}
bool Chance(Rng& rng, double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; }

// A field value: the extremes often, anything in range otherwise.
uint64_t Field(Rng& rng, uint64_t lo, uint64_t hi) {
  switch (Uniform(rng, 0, 5)) {
    case 0:
      return lo;
    case 1:
      return hi;
    default:
      return Uniform(rng, lo, hi);
  }
}

struct Input {
  std::vector<uint8_t> bytes;
  std::vector<Message> sent;  // the valid frames put in, in order
  bool intact = true;         // nothing damaged: must decode to exactly `sent`
};

void PutFrames(Rng& rng, Input* in, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    const Message m = RandomMessage(rng);
    AppendFrame(m, &in->bytes);
    in->sent.push_back(m);
    if (Chance(rng, 0.1)) in->bytes.push_back(0);  // idle fill between frames
  }
}

// Damages the encoded frames of `in` in place: flips, replacements, insertions, deletions or a
// truncation, about `damages` of them.
void Damage(Rng& rng, Input* in, size_t damages) {
  if (in->bytes.empty()) return;
  in->intact = false;
  for (size_t d = 0; d < damages && !in->bytes.empty(); ++d) {
    const size_t at = static_cast<size_t>(Uniform(rng, 0, in->bytes.size() - 1));
    switch (Uniform(rng, 0, 4)) {
      case 0:
        in->bytes[at] ^= static_cast<uint8_t>(1u << Uniform(rng, 0, 7));
        break;
      case 1:
        in->bytes[at] = static_cast<uint8_t>(Uniform(rng, 0, 255));
        break;
      case 2:
        in->bytes.insert(in->bytes.begin() + static_cast<std::ptrdiff_t>(at),
                         static_cast<uint8_t>(Uniform(rng, 0, 255)));
        break;
      case 3:
        in->bytes.erase(in->bytes.begin() + static_cast<std::ptrdiff_t>(at));
        break;
      case 4: {  // truncate a frame: drop a run of bytes (often through its delimiter)
        const size_t n = std::min<size_t>(in->bytes.size() - at, Uniform(rng, 1, 24));
        in->bytes.erase(in->bytes.begin() + static_cast<std::ptrdiff_t>(at),
                        in->bytes.begin() + static_cast<std::ptrdiff_t>(at + n));
        break;
      }
    }
  }
}

// A frame with a correct CRC around a random payload: a random type byte (known or not), a
// random length, random fields (often out of range). Reaches the checks behind the CRC.
void PutForgedFrame(Rng& rng, Input* in) {
  Bytes payload(static_cast<size_t>(Uniform(rng, 1, kMaxPayloadSize + 2)));
  for (uint8_t& b : payload) b = static_cast<uint8_t>(Uniform(rng, 0, 255));
  if (Chance(rng, 0.7)) {  // a known type, most often with its own length
    static constexpr uint8_t kTypes[] = {0x01, 0x02, 0x03, 0x81, 0x82, 0x83, 0x84, 0x85};
    payload[0] = kTypes[Uniform(rng, 0, 7)];
    if (Chance(rng, 0.6)) payload.resize(PayloadSize(payload[0]));
  }
  const uint16_t crc = Crc16CcittFalse(payload.data(), payload.size());
  payload.push_back(static_cast<uint8_t>(crc));
  payload.push_back(static_cast<uint8_t>(crc >> 8));
  uint8_t encoded[kMaxEncodedFrame + 4];
  const size_t n = CobsEncode(payload.data(), payload.size(), encoded);
  in->bytes.insert(in->bytes.end(), encoded, encoded + n);
  in->bytes.push_back(0);
  // Those that decode are legitimate messages: expected like any frame put in.
  Message m;
  if (DecodeFrame(encoded, n, &m) == DecodeError::kNone) in->sent.push_back(m);
}

Input MakeInput(Rng& rng, FuzzStats* stats) {
  Input in;
  switch (Uniform(rng, 0, 5)) {
    case 0: {  // random bytes, zeros frequent
      const size_t n = static_cast<size_t>(Uniform(rng, 0, 256));
      const double zero_p = std::uniform_real_distribution<double>(0, 0.3)(rng);
      for (size_t i = 0; i < n; ++i) {
        in.bytes.push_back(Chance(rng, zero_p) ? 0 : static_cast<uint8_t>(Uniform(rng, 0, 255)));
      }
      in.intact = in.bytes.empty();
      break;
    }
    case 1:  // intact frames
      PutFrames(rng, &in, static_cast<size_t>(Uniform(rng, 1, 8)));
      break;
    case 2: {  // truncated frames: the stream cut at random points
      PutFrames(rng, &in, static_cast<size_t>(Uniform(rng, 1, 8)));
      in.intact = false;
      const size_t cuts = static_cast<size_t>(Uniform(rng, 1, 3));
      for (size_t c = 0; c < cuts && !in.bytes.empty(); ++c) {
        const size_t at = static_cast<size_t>(Uniform(rng, 0, in.bytes.size() - 1));
        const size_t n = std::min<size_t>(in.bytes.size() - at, Uniform(rng, 1, 30));
        in.bytes.erase(in.bytes.begin() + static_cast<std::ptrdiff_t>(at),
                       in.bytes.begin() + static_cast<std::ptrdiff_t>(at + n));
      }
      break;
    }
    case 3:  // damaged frames
      PutFrames(rng, &in, static_cast<size_t>(Uniform(rng, 1, 8)));
      Damage(rng, &in, static_cast<size_t>(Uniform(rng, 1, 4)));
      break;
    case 4: {  // forged frames (correct CRC, random content) between valid ones
      const size_t n = static_cast<size_t>(Uniform(rng, 1, 8));
      for (size_t i = 0; i < n; ++i) {
        if (Chance(rng, 0.5)) {
          PutForgedFrame(rng, &in);
        } else {
          PutFrames(rng, &in, 1);
        }
      }
      break;
    }
    default: {  // a mix: garbage, frames, damaged frames
      for (int part = 0; part < 4; ++part) {
        Input p;
        if (Chance(rng, 0.3)) {
          const size_t n = static_cast<size_t>(Uniform(rng, 1, 40));
          for (size_t i = 0; i < n; ++i)
            p.bytes.push_back(static_cast<uint8_t>(Uniform(rng, 0, 255)));
          p.intact = false;
        } else {
          PutFrames(rng, &p, static_cast<size_t>(Uniform(rng, 1, 3)));
          if (Chance(rng, 0.5)) Damage(rng, &p, 1);
        }
        in.bytes.insert(in.bytes.end(), p.bytes.begin(), p.bytes.end());
        in.sent.insert(in.sent.end(), p.sent.begin(), p.sent.end());
        in.intact = in.intact && p.intact;
      }
      break;
    }
  }
  stats->frames_in += in.sent.size();
  if (!in.intact) stats->damaged_frames += in.sent.size();
  return in;
}

bool SameCounters(const ParserCounters& a, const ParserCounters& b) {
  return a.bytes == b.bytes && a.frames == b.frames && a.ok == b.ok &&
         a.cobs_errors == b.cobs_errors && a.short_frames == b.short_frames &&
         a.crc_errors == b.crc_errors && a.unknown_types == b.unknown_types &&
         a.length_errors == b.length_errors && a.out_of_range == b.out_of_range &&
         a.oversize == b.oversize;
}

void Add(ParserCounters* sum, const ParserCounters& c) {
  sum->bytes += c.bytes;
  sum->frames += c.frames;
  sum->ok += c.ok;
  sum->cobs_errors += c.cobs_errors;
  sum->short_frames += c.short_frames;
  sum->crc_errors += c.crc_errors;
  sum->unknown_types += c.unknown_types;
  sum->length_errors += c.length_errors;
  sum->out_of_range += c.out_of_range;
  sum->oversize += c.oversize;
}

void CheckLink(Rng& rng, const Input& in, FuzzStats* stats) {
  LinkOptions o;
  GripperLink link(o);
  int64_t now = 1'000'000'000;
  link.Start(now);
  link.OnMessage(HelloAck{kProtocolVersion, 1}, now);
  link.OnMessage(ConfigAck{o.state_rate_hz, ConfigResult::kOk}, now);
  std::vector<StateSample> states;
  int64_t last_stamp = std::numeric_limits<int64_t>::min();
  size_t at = 0;
  while (at < in.bytes.size()) {
    const size_t n = std::min<size_t>(in.bytes.size() - at, Uniform(rng, 1, 64));
    now += static_cast<int64_t>(Uniform(rng, 0, 30'000'000));
    link.OnBytes(in.bytes.data() + at, n, now);
    at += n;
    if (Chance(rng, 0.05)) link.RequestPulse(Direction::kOn, now);
    link.Tick(now);
    states.clear();
    link.TakeStates(&states);
    for (const StateSample& s : states) {
      ++stats->link_states;
      bool bad = s.stamp_ns > s.rx_ns || s.stamp_ns < last_stamp;
      for (float h : s.hall_mT) bad = bad || !std::isfinite(h) || std::fabs(h) > 300.0f + 1e-3f;
      if (bad) ++stats->bad_states;
      last_stamp = s.stamp_ns;
    }
  }
  std::vector<uint8_t> out;
  link.TakeOutput(&out);
  std::vector<LinkEvent> events;
  link.TakeEvents(&events);
}

}  // namespace

Message RandomMessage(Rng& rng) {
  switch (Uniform(rng, 0, 7)) {
    case 0:
      return Hello{static_cast<uint8_t>(Field(rng, 0, 255))};
    case 1:
      return Pulse{static_cast<uint16_t>(Field(rng, 0, 0xFFFF)),
                   static_cast<Direction>(Uniform(rng, 0, 1)),
                   static_cast<uint16_t>(Field(rng, kMinPulseDurationMs, kMaxPulseDurationMs))};
    case 2:
      return Config{static_cast<uint16_t>(Field(rng, kMinRateHz, kMaxRateHz))};
    case 3:
      return HelloAck{static_cast<uint8_t>(Field(rng, 0, 255)),
                      static_cast<uint32_t>(Field(rng, 0, 0xFFFFFFFF))};
    case 4:
      return PulseAck{static_cast<uint16_t>(Field(rng, 0, 0xFFFF)),
                      static_cast<PulseResult>(Uniform(rng, 0, 3))};
    case 5:
      return ConfigAck{static_cast<uint16_t>(Field(rng, 0, 0xFFFF)),
                       static_cast<ConfigResult>(Uniform(rng, 0, 1))};
    case 6: {
      State s;
      s.mcu_time_us = static_cast<uint32_t>(Field(rng, 0, 0xFFFFFFFF));
      s.magnet = static_cast<MagnetState>(Uniform(rng, 0, 3));
      for (int16_t& h : s.hall) {
        h = static_cast<int16_t>(static_cast<int64_t>(Field(rng, 0, 2 * kMaxHallCentiMilliTesla)) -
                                 kMaxHallCentiMilliTesla);
      }
      s.pulse_count = static_cast<uint32_t>(Field(rng, 0, 0xFFFFFFFF));
      return s;
    }
    default:
      return Boot{static_cast<uint8_t>(Field(rng, 0, 255)),
                  static_cast<uint32_t>(Field(rng, 0, 0xFFFFFFFF)),
                  static_cast<ResetCause>(Uniform(rng, 0, 5))};
  }
}

void RunFuzz(uint64_t seed, uint64_t inputs, FuzzStats* stats) {
  Rng rng(seed);
  std::vector<Message> whole;
  std::vector<Message> chunked;
  for (uint64_t i = 0; i < inputs; ++i) {
    Input in = MakeInput(rng, stats);
    // A trailing delimiter flushes a partial last frame, so every byte is accounted for.
    in.bytes.push_back(0);
    ++stats->inputs;
    stats->bytes += in.bytes.size();

    Parser one;
    whole.clear();
    one.Feed(in.bytes.data(), in.bytes.size(), [&](const Message& m) { whole.push_back(m); });
    Parser parts;
    chunked.clear();
    for (size_t at = 0; at < in.bytes.size();) {
      const size_t n = std::min<size_t>(in.bytes.size() - at, Uniform(rng, 1, 17));
      parts.Feed(in.bytes.data() + at, n, [&](const Message& m) { chunked.push_back(m); });
      at += n;
    }
    const ParserCounters& c = one.counters();
    Add(&stats->parser, c);
    stats->messages += whole.size();
    if (whole != chunked || !SameCounters(c, parts.counters())) ++stats->chunking_mismatches;
    if (c.frames != c.ok + c.errors() || c.ok != whole.size() || c.bytes != in.bytes.size()) {
      ++stats->counter_mismatches;
    }
    if (in.intact) {
      bool exact = whole == in.sent;
      std::vector<uint8_t> again;
      for (const Message& m : whole) AppendFrame(m, &again);
      std::vector<uint8_t> original;
      for (const Message& m : in.sent) AppendFrame(m, &original);
      exact = exact && again == original;
      if (!exact) ++stats->intact_mismatches;
    } else {
      // Decoded messages must be a subsequence of what was put in; the rest are collisions.
      size_t k = 0;
      for (const Message& m : whole) {
        size_t j = k;
        while (j < in.sent.size() && !(in.sent[j] == m)) ++j;
        if (j == in.sent.size()) {
          ++stats->undetected;
        } else {
          k = j + 1;
        }
      }
    }
    CheckLink(rng, in, stats);
  }
}

}  // namespace magpie::gripper_mcu
