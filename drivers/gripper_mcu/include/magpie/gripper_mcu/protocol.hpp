// The gripper MCU's serial protocol, version 1 (docs/hardware.md, "Gripper MCU protocol").
//
// A frame on the wire is COBS(payload || CRC-16/CCITT-FALSE(payload), little-endian) followed by
// one 0x00 delimiter; the payload is one type byte and that type's fixed fields, all multi-byte
// fields little-endian. Host -> MCU types have the high bit clear, MCU -> host types set.
//
// Pure: no DDS, no termios. The same codec serves the driver (host side) and the firmware
// emulator of the tests (MCU side).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace magpie::gripper_mcu {

constexpr uint8_t kProtocolVersion = 1;

enum class MsgType : uint8_t {
  // host -> MCU
  kHello = 0x01,
  kPulse = 0x02,
  kConfig = 0x03,
  // MCU -> host
  kHelloAck = 0x81,
  kPulseAck = 0x82,
  kConfigAck = 0x83,
  kState = 0x84,
  kBoot = 0x85,
};

enum class Direction : uint8_t { kOff = 0, kOn = 1 };  // demagnetise / magnetise
enum class PulseResult : uint8_t {
  kDone = 0,             // the pulse was fired (the magnet is switching)
  kRejectedTooSoon = 1,  // less than the MCU's minimum interval since its last pulse
  kRejectedBusy = 2,     // a pulse is still being fired
  kRejectedInvalid = 3,  // a field out of range (never sent by a correct host)
};
// The same numbers as magpie_msgs/GripperState MAGNET_*.
enum class MagnetState : uint8_t { kOff = 0, kSwitchingOn = 1, kOn = 2, kSwitchingOff = 3 };
enum class ConfigResult : uint8_t { kOk = 0, kRejected = 1 };
enum class ResetCause : uint8_t {
  kUnknown = 0,
  kPowerOn = 1,
  kWatchdog = 2,
  kBrownOut = 3,
  kSoftware = 4,
  kPin = 5,
};

// Field ranges. The decoder counts a frame with a direction, magnet state, result, reset cause or
// Hall reading outside its range as out of range and does not deliver it; a PULSE duration or a
// CONFIG rate outside its range is delivered and answered "rejected" by the MCU.
constexpr uint16_t kMinPulseDurationMs = 1;
constexpr uint16_t kMaxPulseDurationMs = 1000;
constexpr uint16_t kMinRateHz = 1;
constexpr uint16_t kMaxRateHz = 1000;
constexpr int16_t kMaxHallCentiMilliTesla = 30000;  // +-300.00 mT
constexpr double kMilliTeslaPerHallUnit = 0.01;

// --- Messages -------------------------------------------------------------------------------
struct Hello {
  uint8_t version = kProtocolVersion;
};
struct Pulse {
  uint16_t seq = 0;
  Direction direction = Direction::kOff;
  uint16_t duration_ms = 0;
};
struct Config {
  uint16_t rate_hz = 0;  // STATE rate
};
struct HelloAck {
  uint8_t version = kProtocolVersion;
  uint32_t firmware_id = 0;
};
struct PulseAck {
  uint16_t seq = 0;
  PulseResult result = PulseResult::kDone;
};
struct ConfigAck {
  uint16_t rate_hz = 0;
  ConfigResult result = ConfigResult::kOk;
};
struct State {
  uint32_t mcu_time_us = 0;  // MCU clock, wraps every 2^32 us (71.6 min)
  MagnetState magnet = MagnetState::kOff;
  std::array<int16_t, 4> hall{};  // 0.01 mT, sensors at +x, +y, -x, -y
  uint32_t pulse_count = 0;       // pulses fired since the MCU booted
};
struct Boot {
  uint8_t version = kProtocolVersion;
  uint32_t firmware_id = 0;
  ResetCause cause = ResetCause::kUnknown;
};

using Message = std::variant<Hello, Pulse, Config, HelloAck, PulseAck, ConfigAck, State, Boot>;

bool operator==(const Hello& a, const Hello& b);
bool operator==(const Pulse& a, const Pulse& b);
bool operator==(const Config& a, const Config& b);
bool operator==(const HelloAck& a, const HelloAck& b);
bool operator==(const PulseAck& a, const PulseAck& b);
bool operator==(const ConfigAck& a, const ConfigAck& b);
bool operator==(const State& a, const State& b);
bool operator==(const Boot& a, const Boot& b);

MsgType TypeOf(const Message& m);
const char* ToString(MsgType type);
const char* ToString(PulseResult result);
const char* ToString(MagnetState state);
const char* ToString(ResetCause cause);
// One line for logs and test failures, e.g. "PULSE{seq=3, on, 20 ms}".
std::string Describe(const Message& m);

// --- Wire format ----------------------------------------------------------------------------
// Payload length (type byte + fields) of each type; 0 for an unknown type.
size_t PayloadSize(uint8_t type);
constexpr size_t kMaxPayloadSize = 18;                     // STATE
constexpr size_t kMaxDecodedFrame = kMaxPayloadSize + 2;   // + CRC
constexpr size_t kMaxEncodedFrame = kMaxDecodedFrame + 1;  // COBS adds 1 below 254 bytes
constexpr size_t kMaxWireFrame = kMaxEncodedFrame + 1;     // + delimiter

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0 ("123456789" -> 0x29B1).
uint16_t Crc16CcittFalse(const uint8_t* data, size_t size, uint16_t crc = 0xFFFF);

// COBS (Cheshire & Baker 1999): `out` needs size + size / 254 + 1 bytes. Returns bytes written.
size_t CobsEncode(const uint8_t* in, size_t size, uint8_t* out);
// Decodes one frame without its delimiter. `out` needs `size` bytes. False if malformed (a zero
// byte inside, or a code running past the end).
bool CobsDecode(const uint8_t* in, size_t size, uint8_t* out, size_t* out_size);

// Type byte and fields; returns the payload size (<= kMaxPayloadSize).
size_t EncodePayload(const Message& m, uint8_t* out);
// The complete wire frame: COBS(payload || CRC) and the 0x00 delimiter, appended to `out`.
void AppendFrame(const Message& m, std::vector<uint8_t>* out);
std::vector<uint8_t> EncodeFrame(const Message& m);

enum class DecodeError {
  kNone,
  kCobs,         // malformed COBS
  kShort,        // shorter than type + CRC, or than its type's fields
  kCrc,          // CRC mismatch
  kUnknownType,  // type byte not in MsgType
  kLength,       // longer than its type's fields
  kOutOfRange,   // a field outside its range (direction, magnet, result, duration, rate, Hall)
  kOversize,     // more bytes than any frame before the delimiter (discarded up to it)
};
const char* ToString(DecodeError e);

// Decodes a payload (type + fields, CRC already checked and removed).
DecodeError DecodePayload(const uint8_t* payload, size_t size, Message* m);
// Decodes one COBS frame without its delimiter (CRC checked).
DecodeError DecodeFrame(const uint8_t* frame, size_t size, Message* m);

// Every non-empty frame (bytes up to a delimiter) lands in exactly one of ok / the error
// counters: frames == ok + errors().
struct ParserCounters {
  uint64_t bytes = 0;
  uint64_t frames = 0;
  uint64_t ok = 0;
  uint64_t cobs_errors = 0;
  uint64_t short_frames = 0;
  uint64_t crc_errors = 0;
  uint64_t unknown_types = 0;
  uint64_t length_errors = 0;
  uint64_t out_of_range = 0;
  uint64_t oversize = 0;
  uint64_t errors() const {
    return cobs_errors + short_frames + crc_errors + unknown_types + length_errors + out_of_range +
           oversize;
  }
};

// Streaming decoder: bytes in any chunking; resynchronises on every 0x00 (a frame cut by noise
// costs that frame only). Empty frames (0x00 0x00) are idle fill and not counted.
class Parser {
public:
  // Calls on_message(const Message&) for every good frame, in order.
  template <class F>
  void Feed(const uint8_t* data, size_t size, F&& on_message) {
    counters_.bytes += size;
    for (size_t i = 0; i < size; ++i) {
      const uint8_t b = data[i];
      if (b != 0) {
        if (size_ < buffer_.size()) {
          buffer_[size_++] = b;
        } else {
          oversize_ = true;
        }
        continue;
      }
      if (size_ == 0 && !oversize_) continue;  // idle fill
      Message m;
      if (Finish(&m)) on_message(static_cast<const Message&>(m));
    }
  }
  // Drops a partial frame (e.g. after the device was reopened).
  void Reset() {
    size_ = 0;
    oversize_ = false;
  }
  const ParserCounters& counters() const { return counters_; }
  // The last error seen (kNone if none yet).
  DecodeError last_error() const { return last_error_; }

private:
  bool Finish(Message* m);
  std::array<uint8_t, kMaxEncodedFrame> buffer_{};
  size_t size_ = 0;
  bool oversize_ = false;
  ParserCounters counters_;
  DecodeError last_error_ = DecodeError::kNone;
};

}  // namespace magpie::gripper_mcu
