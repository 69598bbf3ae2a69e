#include "magpie/gripper_mcu/protocol.hpp"

#include <cstdio>
#include <type_traits>

namespace magpie::gripper_mcu {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

// Little-endian writer / reader over a fixed buffer (sizes are checked by the callers).
struct Writer {
  uint8_t* p;
  size_t n = 0;
  void U8(uint8_t v) { p[n++] = v; }
  void U16(uint16_t v) {
    U8(static_cast<uint8_t>(v));
    U8(static_cast<uint8_t>(v >> 8));
  }
  void I16(int16_t v) { U16(static_cast<uint16_t>(v)); }
  void U32(uint32_t v) {
    U16(static_cast<uint16_t>(v));
    U16(static_cast<uint16_t>(v >> 16));
  }
};

struct Reader {
  const uint8_t* p;
  size_t n = 0;
  uint8_t U8() { return p[n++]; }
  uint16_t U16() {
    const uint16_t lo = U8();
    return static_cast<uint16_t>(lo | (static_cast<uint16_t>(U8()) << 8));
  }
  int16_t I16() { return static_cast<int16_t>(U16()); }
  uint32_t U32() {
    const uint32_t lo = U16();
    return lo | (static_cast<uint32_t>(U16()) << 16);
  }
};

constexpr std::array<uint16_t, 256> MakeCrcTable() {
  std::array<uint16_t, 256> t{};
  for (int i = 0; i < 256; ++i) {
    uint16_t c = static_cast<uint16_t>(i << 8);
    for (int k = 0; k < 8; ++k) {
      c = static_cast<uint16_t>((c & 0x8000) ? (c << 1) ^ 0x1021 : c << 1);
    }
    t[static_cast<size_t>(i)] = c;
  }
  return t;
}
constexpr std::array<uint16_t, 256> kCrcTable = MakeCrcTable();

bool ValidHall(int16_t v) { return v >= -kMaxHallCentiMilliTesla && v <= kMaxHallCentiMilliTesla; }

}  // namespace

bool operator==(const Hello& a, const Hello& b) { return a.version == b.version; }
bool operator==(const Pulse& a, const Pulse& b) {
  return a.seq == b.seq && a.direction == b.direction && a.duration_ms == b.duration_ms;
}
bool operator==(const Config& a, const Config& b) { return a.rate_hz == b.rate_hz; }
bool operator==(const HelloAck& a, const HelloAck& b) {
  return a.version == b.version && a.firmware_id == b.firmware_id;
}
bool operator==(const PulseAck& a, const PulseAck& b) {
  return a.seq == b.seq && a.result == b.result;
}
bool operator==(const ConfigAck& a, const ConfigAck& b) {
  return a.rate_hz == b.rate_hz && a.result == b.result;
}
bool operator==(const State& a, const State& b) {
  return a.mcu_time_us == b.mcu_time_us && a.magnet == b.magnet && a.hall == b.hall &&
         a.pulse_count == b.pulse_count;
}
bool operator==(const Boot& a, const Boot& b) {
  return a.version == b.version && a.firmware_id == b.firmware_id && a.cause == b.cause;
}

MsgType TypeOf(const Message& m) {
  return std::visit(Overloaded{
                        [](const Hello&) { return MsgType::kHello; },
                        [](const Pulse&) { return MsgType::kPulse; },
                        [](const Config&) { return MsgType::kConfig; },
                        [](const HelloAck&) { return MsgType::kHelloAck; },
                        [](const PulseAck&) { return MsgType::kPulseAck; },
                        [](const ConfigAck&) { return MsgType::kConfigAck; },
                        [](const State&) { return MsgType::kState; },
                        [](const Boot&) { return MsgType::kBoot; },
                    },
                    m);
}

const char* ToString(MsgType type) {
  switch (type) {
    case MsgType::kHello:
      return "HELLO";
    case MsgType::kPulse:
      return "PULSE";
    case MsgType::kConfig:
      return "CONFIG";
    case MsgType::kHelloAck:
      return "HELLO_ACK";
    case MsgType::kPulseAck:
      return "PULSE_ACK";
    case MsgType::kConfigAck:
      return "CONFIG_ACK";
    case MsgType::kState:
      return "STATE";
    case MsgType::kBoot:
      return "BOOT";
  }
  return "?";
}

const char* ToString(PulseResult result) {
  switch (result) {
    case PulseResult::kDone:
      return "done";
    case PulseResult::kRejectedTooSoon:
      return "rejected (too soon)";
    case PulseResult::kRejectedBusy:
      return "rejected (busy)";
    case PulseResult::kRejectedInvalid:
      return "rejected (invalid)";
  }
  return "?";
}

const char* ToString(MagnetState state) {
  switch (state) {
    case MagnetState::kOff:
      return "off";
    case MagnetState::kSwitchingOn:
      return "switching on";
    case MagnetState::kOn:
      return "on";
    case MagnetState::kSwitchingOff:
      return "switching off";
  }
  return "?";
}

const char* ToString(ResetCause cause) {
  switch (cause) {
    case ResetCause::kUnknown:
      return "unknown";
    case ResetCause::kPowerOn:
      return "power-on";
    case ResetCause::kWatchdog:
      return "watchdog";
    case ResetCause::kBrownOut:
      return "brown-out";
    case ResetCause::kSoftware:
      return "software";
    case ResetCause::kPin:
      return "reset pin";
  }
  return "?";
}

const char* ToString(DecodeError e) {
  switch (e) {
    case DecodeError::kNone:
      return "ok";
    case DecodeError::kCobs:
      return "malformed COBS";
    case DecodeError::kShort:
      return "short frame";
    case DecodeError::kCrc:
      return "CRC mismatch";
    case DecodeError::kUnknownType:
      return "unknown type";
    case DecodeError::kLength:
      return "wrong length";
    case DecodeError::kOutOfRange:
      return "value out of range";
    case DecodeError::kOversize:
      return "oversize frame";
  }
  return "?";
}

std::string Describe(const Message& m) {
  char buf[160];
  std::visit(
      Overloaded{
          [&](const Hello& x) { std::snprintf(buf, sizeof(buf), "HELLO{v%u}", x.version); },
          [&](const Pulse& x) {
            std::snprintf(buf, sizeof(buf), "PULSE{seq=%u, %s, %u ms}", x.seq,
                          x.direction == Direction::kOn ? "on" : "off", x.duration_ms);
          },
          [&](const Config& x) { std::snprintf(buf, sizeof(buf), "CONFIG{%u Hz}", x.rate_hz); },
          [&](const HelloAck& x) {
            std::snprintf(buf, sizeof(buf), "HELLO_ACK{v%u, firmware 0x%08x}", x.version,
                          static_cast<unsigned>(x.firmware_id));
          },
          [&](const PulseAck& x) {
            std::snprintf(buf, sizeof(buf), "PULSE_ACK{seq=%u, %s}", x.seq, ToString(x.result));
          },
          [&](const ConfigAck& x) {
            std::snprintf(buf, sizeof(buf), "CONFIG_ACK{%u Hz, %s}", x.rate_hz,
                          x.result == ConfigResult::kOk ? "ok" : "rejected");
          },
          [&](const State& x) {
            std::snprintf(buf, sizeof(buf),
                          "STATE{t=%u us, %s, hall=[%d %d %d %d] x0.01 mT, pulses=%u}",
                          static_cast<unsigned>(x.mcu_time_us), ToString(x.magnet), x.hall[0],
                          x.hall[1], x.hall[2], x.hall[3], static_cast<unsigned>(x.pulse_count));
          },
          [&](const Boot& x) {
            std::snprintf(buf, sizeof(buf), "BOOT{v%u, firmware 0x%08x, %s}", x.version,
                          static_cast<unsigned>(x.firmware_id), ToString(x.cause));
          },
      },
      m);
  return buf;
}

size_t PayloadSize(uint8_t type) {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello:
      return 2;
    case MsgType::kPulse:
      return 6;
    case MsgType::kConfig:
      return 3;
    case MsgType::kHelloAck:
      return 6;
    case MsgType::kPulseAck:
      return 4;
    case MsgType::kConfigAck:
      return 4;
    case MsgType::kState:
      return 18;
    case MsgType::kBoot:
      return 7;
  }
  return 0;
}

uint16_t Crc16CcittFalse(const uint8_t* data, size_t size, uint16_t crc) {
  for (size_t i = 0; i < size; ++i) {
    crc = static_cast<uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ data[i]) & 0xFF]);
  }
  return crc;
}

size_t CobsEncode(const uint8_t* in, size_t size, uint8_t* out) {
  size_t code_at = 0;  // where the current block's code byte goes
  size_t o = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < size; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
      continue;
    }
    out[o++] = in[i];
    if (++code == 0xFF) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    }
  }
  out[code_at] = code;
  return o;
}

bool CobsDecode(const uint8_t* in, size_t size, uint8_t* out, size_t* out_size) {
  size_t i = 0;
  size_t o = 0;
  while (i < size) {
    const uint8_t code = in[i++];
    if (code == 0) return false;
    const size_t run = static_cast<size_t>(code) - 1;
    if (run > size - i) return false;
    for (size_t k = 0; k < run; ++k) {
      if (in[i] == 0) return false;
      out[o++] = in[i++];
    }
    // A block shorter than 254 data bytes stands for a zero, except at the very end.
    if (code != 0xFF && i < size) out[o++] = 0;
  }
  *out_size = o;
  return true;
}

size_t EncodePayload(const Message& m, uint8_t* out) {
  Writer w{out};
  w.U8(static_cast<uint8_t>(TypeOf(m)));
  std::visit(Overloaded{
                 [&](const Hello& x) { w.U8(x.version); },
                 [&](const Pulse& x) {
                   w.U16(x.seq);
                   w.U8(static_cast<uint8_t>(x.direction));
                   w.U16(x.duration_ms);
                 },
                 [&](const Config& x) { w.U16(x.rate_hz); },
                 [&](const HelloAck& x) {
                   w.U8(x.version);
                   w.U32(x.firmware_id);
                 },
                 [&](const PulseAck& x) {
                   w.U16(x.seq);
                   w.U8(static_cast<uint8_t>(x.result));
                 },
                 [&](const ConfigAck& x) {
                   w.U16(x.rate_hz);
                   w.U8(static_cast<uint8_t>(x.result));
                 },
                 [&](const State& x) {
                   w.U32(x.mcu_time_us);
                   w.U8(static_cast<uint8_t>(x.magnet));
                   for (int16_t h : x.hall) w.I16(h);
                   w.U32(x.pulse_count);
                 },
                 [&](const Boot& x) {
                   w.U8(x.version);
                   w.U32(x.firmware_id);
                   w.U8(static_cast<uint8_t>(x.cause));
                 },
             },
             m);
  return w.n;
}

void AppendFrame(const Message& m, std::vector<uint8_t>* out) {
  uint8_t raw[kMaxDecodedFrame];
  const size_t n = EncodePayload(m, raw);
  const uint16_t crc = Crc16CcittFalse(raw, n);
  raw[n] = static_cast<uint8_t>(crc);
  raw[n + 1] = static_cast<uint8_t>(crc >> 8);
  uint8_t encoded[kMaxEncodedFrame];
  const size_t e = CobsEncode(raw, n + 2, encoded);
  out->insert(out->end(), encoded, encoded + e);
  out->push_back(0);
}

std::vector<uint8_t> EncodeFrame(const Message& m) {
  std::vector<uint8_t> out;
  out.reserve(kMaxWireFrame);
  AppendFrame(m, &out);
  return out;
}

DecodeError DecodePayload(const uint8_t* payload, size_t size, Message* m) {
  if (size < 1) return DecodeError::kShort;
  const size_t expected = PayloadSize(payload[0]);
  if (expected == 0) return DecodeError::kUnknownType;
  if (size < expected) return DecodeError::kShort;
  if (size > expected) return DecodeError::kLength;
  Reader r{payload, 1};
  switch (static_cast<MsgType>(payload[0])) {
    case MsgType::kHello: {
      Hello x;
      x.version = r.U8();
      *m = x;
      break;
    }
    case MsgType::kPulse: {
      Pulse x;
      x.seq = r.U16();
      const uint8_t d = r.U8();
      x.duration_ms = r.U16();
      // The duration is the MCU's to judge (PULSE_ACK "rejected (invalid)"), like CONFIG's rate.
      if (d > 1) return DecodeError::kOutOfRange;
      x.direction = static_cast<Direction>(d);
      *m = x;
      break;
    }
    case MsgType::kConfig: {
      Config x;
      x.rate_hz = r.U16();
      // Not range-checked here: a rate the MCU cannot do is answered CONFIG_ACK "rejected".
      *m = x;
      break;
    }
    case MsgType::kHelloAck: {
      HelloAck x;
      x.version = r.U8();
      x.firmware_id = r.U32();
      *m = x;
      break;
    }
    case MsgType::kPulseAck: {
      PulseAck x;
      x.seq = r.U16();
      const uint8_t res = r.U8();
      if (res > 3) return DecodeError::kOutOfRange;
      x.result = static_cast<PulseResult>(res);
      *m = x;
      break;
    }
    case MsgType::kConfigAck: {
      ConfigAck x;
      x.rate_hz = r.U16();
      const uint8_t res = r.U8();
      if (res > 1) return DecodeError::kOutOfRange;
      x.result = static_cast<ConfigResult>(res);
      *m = x;
      break;
    }
    case MsgType::kState: {
      State x;
      x.mcu_time_us = r.U32();
      const uint8_t magnet = r.U8();
      for (int16_t& h : x.hall) h = r.I16();
      x.pulse_count = r.U32();
      if (magnet > 3) return DecodeError::kOutOfRange;
      for (int16_t h : x.hall) {
        if (!ValidHall(h)) return DecodeError::kOutOfRange;
      }
      x.magnet = static_cast<MagnetState>(magnet);
      *m = x;
      break;
    }
    case MsgType::kBoot: {
      Boot x;
      x.version = r.U8();
      x.firmware_id = r.U32();
      const uint8_t cause = r.U8();
      if (cause > 5) return DecodeError::kOutOfRange;
      x.cause = static_cast<ResetCause>(cause);
      *m = x;
      break;
    }
  }
  return DecodeError::kNone;
}

DecodeError DecodeFrame(const uint8_t* frame, size_t size, Message* m) {
  if (size > kMaxEncodedFrame) return DecodeError::kOversize;
  uint8_t raw[kMaxEncodedFrame];
  size_t n = 0;
  if (!CobsDecode(frame, size, raw, &n)) return DecodeError::kCobs;
  if (n < 3) return DecodeError::kShort;  // type + CRC at least
  const uint16_t crc = static_cast<uint16_t>(raw[n - 2] | (raw[n - 1] << 8));
  if (Crc16CcittFalse(raw, n - 2) != crc) return DecodeError::kCrc;
  return DecodePayload(raw, n - 2, m);
}

bool Parser::Finish(Message* m) {
  ++counters_.frames;
  DecodeError e = DecodeError::kOversize;
  if (!oversize_) e = DecodeFrame(buffer_.data(), size_, m);
  size_ = 0;
  oversize_ = false;
  switch (e) {
    case DecodeError::kNone:
      ++counters_.ok;
      return true;
    case DecodeError::kCobs:
      ++counters_.cobs_errors;
      break;
    case DecodeError::kShort:
      ++counters_.short_frames;
      break;
    case DecodeError::kCrc:
      ++counters_.crc_errors;
      break;
    case DecodeError::kUnknownType:
      ++counters_.unknown_types;
      break;
    case DecodeError::kLength:
      ++counters_.length_errors;
      break;
    case DecodeError::kOutOfRange:
      ++counters_.out_of_range;
      break;
    case DecodeError::kOversize:
      ++counters_.oversize;
      break;
  }
  last_error_ = e;
  return false;
}

}  // namespace magpie::gripper_mcu
