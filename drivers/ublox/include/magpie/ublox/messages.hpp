// The UBX messages the driver uses: NAV-PVT, NAV-HPPOSLLH, ACK-ACK/ACK-NAK, CFG-VALSET.
// Layouts from the u-blox F9 HPG interface description (protocol 27+); all fields little-endian.
// Every struct keeps each byte of its payload (reserved ones too), so Encode(Decode(bytes)) ==
// bytes. Decoders reject (and say why) wrong lengths and values outside the documented ranges;
// every field is an integer, so nothing a decoder returns can be NaN.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "magpie/ublox/ubx.hpp"

namespace magpie::ublox {

enum class DecodeStatus {
  kOk,
  kWrongMessage,        // another class/id
  kBadLength,           // payload length not the message's
  kOutOfRange,          // a field outside its documented range
  kUnsupportedVersion,  // a message version this decoder does not know
};
const char* ToString(DecodeStatus s);

constexpr uint32_t kMsPerWeek = 604'800'000;

// --- UBX-NAV-PVT (0x01 0x07), 92 bytes: navigation position velocity time solution ----------
enum class FixType : uint8_t {
  kNoFix = 0,
  kDeadReckoningOnly = 1,
  k2d = 2,
  k3d = 3,
  kGnssDeadReckoning = 4,
  kTimeOnly = 5,
};
enum class CarrierSolution : uint8_t { kNone = 0, kFloat = 1, kFixed = 2 };

struct NavPvt {
  static constexpr uint8_t kClass = 0x01;
  static constexpr uint8_t kId = 0x07;
  static constexpr size_t kLength = 92;
  // flags
  static constexpr uint8_t kGnssFixOk = 0x01;
  static constexpr uint8_t kDiffSoln = 0x02;
  static constexpr int kCarrSolnShift = 6;  // bits 6..7: 0 none, 1 float, 2 fixed
  // flags3
  static constexpr uint16_t kInvalidLlh = 0x0001;

  uint32_t itow_ms = 0;  // GPS time of week of the epoch, [0, 604800000)
  uint16_t year = 0;
  uint8_t month = 0, day = 0, hour = 0, min = 0, sec = 0;
  uint8_t valid = 0;
  uint32_t t_acc_ns = 0;
  int32_t nano_ns = 0;
  uint8_t fix_type = 0;  // FixType, [0, 5]
  uint8_t flags = 0;     // gnssFixOK, diffSoln, psmState, headVehValid, carrSoln (!= 3)
  uint8_t flags2 = 0;
  uint8_t num_sv = 0;
  int32_t lon_1e7deg = 0;  // [-180, 180] deg
  int32_t lat_1e7deg = 0;  // [-90, 90] deg
  int32_t height_mm = 0;   // above the ellipsoid
  int32_t hmsl_mm = 0;     // above mean sea level
  uint32_t h_acc_mm = 0;
  uint32_t v_acc_mm = 0;
  int32_t vel_n_mmps = 0, vel_e_mmps = 0, vel_d_mmps = 0;
  int32_t g_speed_mmps = 0;
  int32_t head_mot_1e5deg = 0;
  uint32_t s_acc_mmps = 0;
  uint32_t head_acc_1e5deg = 0;
  uint16_t p_dop_001 = 0;
  uint16_t flags3 = 0;  // invalidLlh, lastCorrectionAge
  std::array<uint8_t, 4> reserved1{};
  int32_t head_veh_1e5deg = 0;
  int16_t mag_dec_1e2deg = 0;
  uint16_t mag_acc_1e2deg = 0;

  bool gnss_fix_ok() const { return (flags & kGnssFixOk) != 0; }
  bool diff_soln() const { return (flags & kDiffSoln) != 0; }
  CarrierSolution carrier() const { return static_cast<CarrierSolution>((flags >> kCarrSolnShift) & 3); }
  bool invalid_llh() const { return (flags3 & kInvalidLlh) != 0; }
  bool operator==(const NavPvt& o) const;
};

// --- UBX-NAV-HPPOSLLH (0x01 0x14), 36 bytes: high-precision geodetic position -----------------
struct NavHpposllh {
  static constexpr uint8_t kClass = 0x01;
  static constexpr uint8_t kId = 0x14;
  static constexpr size_t kLength = 36;
  static constexpr uint8_t kInvalidLlh = 0x01;

  uint8_t version = 0;  // 0
  std::array<uint8_t, 2> reserved0{};
  uint8_t flags = 0;  // invalidLlh
  uint32_t itow_ms = 0;
  int32_t lon_1e7deg = 0;
  int32_t lat_1e7deg = 0;
  int32_t height_mm = 0;
  int32_t hmsl_mm = 0;
  int8_t lon_hp_1e9deg = 0;   // [-99, 99]: lon = lon_1e7deg * 1e-7 + lon_hp_1e9deg * 1e-9
  int8_t lat_hp_1e9deg = 0;   // [-99, 99]
  int8_t height_hp_01mm = 0;  // [-9, 9]: height = height_mm + 0.1 * height_hp_01mm
  int8_t hmsl_hp_01mm = 0;    // [-9, 9]
  uint32_t h_acc_01mm = 0;
  uint32_t v_acc_01mm = 0;

  bool invalid_llh() const { return (flags & kInvalidLlh) != 0; }
  bool operator==(const NavHpposllh& o) const;
};

// --- UBX-ACK-ACK (0x05 0x01) / UBX-ACK-NAK (0x05 0x00), 2 bytes ------------------------------
struct Ack {
  static constexpr uint8_t kClass = 0x05;
  static constexpr uint8_t kIdAck = 0x01;
  static constexpr uint8_t kIdNak = 0x00;
  static constexpr size_t kLength = 2;
  bool ack = true;        // false: NAK
  uint8_t acked_cls = 0;  // the message acknowledged
  uint8_t acked_id = 0;
  bool operator==(const Ack& o) const {
    return ack == o.ack && acked_cls == o.acked_cls && acked_id == o.acked_id;
  }
};

// --- UBX-CFG-VALSET (0x06 0x8A): set configuration items -------------------------------------
// Item sizes come from the key: bits 28..30 = 1 (one bit, sent as one byte), 2 (1 byte),
// 3 (2 bytes), 4 (4 bytes), 5 (8 bytes).
namespace keys {
constexpr uint32_t kRateMeas = 0x30210001;  // U2, ms: time between measurements
constexpr uint32_t kRateNav = 0x30210002;   // U2: measurements per navigation solution
constexpr uint32_t kMsgoutNavPvtUart1 = 0x20910007;       // U1: NAV-PVT per navigation solution
constexpr uint32_t kMsgoutNavPvtUart2 = 0x20910008;
constexpr uint32_t kMsgoutNavPvtUsb = 0x20910009;
constexpr uint32_t kMsgoutNavHpposllhUart1 = 0x20910034;  // U1: NAV-HPPOSLLH per solution
constexpr uint32_t kMsgoutNavHpposllhUart2 = 0x20910035;
constexpr uint32_t kMsgoutNavHpposllhUsb = 0x20910036;
constexpr uint32_t kUart1OutprotUbx = 0x10740001;  // L: UBX output on the port
constexpr uint32_t kUart1OutprotNmea = 0x10740002;  // L: NMEA output on the port
constexpr uint32_t kUart2OutprotUbx = 0x10760001;
constexpr uint32_t kUart2OutprotNmea = 0x10760002;
constexpr uint32_t kUsbOutprotUbx = 0x10780001;
constexpr uint32_t kUsbOutprotNmea = 0x10780002;
}  // namespace keys

// Bytes of a key's value, 0 for a key whose size bits are not a defined size.
size_t ConfigValueSize(uint32_t key);

struct ConfigItem {
  uint32_t key = 0;
  uint64_t value = 0;
  bool operator==(const ConfigItem& o) const { return key == o.key && value == o.value; }
};

struct Valset {
  static constexpr uint8_t kClass = 0x06;
  static constexpr uint8_t kId = 0x8A;
  static constexpr size_t kMaxItems = 64;
  // layers
  static constexpr uint8_t kRam = 0x01;
  static constexpr uint8_t kBbr = 0x02;
  static constexpr uint8_t kFlash = 0x04;

  uint8_t version = 0;  // 0: no transaction
  uint8_t layers = kRam;
  std::array<uint8_t, 2> reserved0{};
  std::vector<ConfigItem> items;
  bool operator==(const Valset& o) const {
    return version == o.version && layers == o.layers && reserved0 == o.reserved0 && items == o.items;
  }
};

// The receiver port whose output the driver configures.
enum class ReceiverPort { kUart1, kUart2, kUsb };
const char* ToString(ReceiverPort p);

// CFG-RATE-MEAS = meas_period_ms, CFG-RATE-NAV = 1, NAV-PVT (and NAV-HPPOSLLH when
// high_precision, else 0) once per solution on `port`, UBX output on, NMEA output off when
// disable_nmea. Into RAM only (a power cycle restores the receiver's saved configuration).
Valset RateConfiguration(ReceiverPort port, uint16_t meas_period_ms, bool high_precision,
                         bool disable_nmea);

// --- Payload encoders and decoders ------------------------------------------------------------
std::vector<uint8_t> EncodePayload(const NavPvt& m);
std::vector<uint8_t> EncodePayload(const NavHpposllh& m);
std::vector<uint8_t> EncodePayload(const Ack& m);
// Throws std::invalid_argument (naming the key) for an undefined key size, a value that does not
// fit its size, or more than kMaxItems items.
std::vector<uint8_t> EncodePayload(const Valset& m);

// Whole frames (sync .. checksum) appended to `out`.
void AppendFrame(const NavPvt& m, std::vector<uint8_t>* out);
void AppendFrame(const NavHpposllh& m, std::vector<uint8_t>* out);
void AppendFrame(const Ack& m, std::vector<uint8_t>* out);
void AppendFrame(const Valset& m, std::vector<uint8_t>* out);

// `why` (optional) gets one line naming the field and its range when the status is not kOk.
DecodeStatus Decode(const FrameView& f, NavPvt* out, std::string* why = nullptr);
DecodeStatus Decode(const FrameView& f, NavHpposllh* out, std::string* why = nullptr);
DecodeStatus Decode(const FrameView& f, Ack* out, std::string* why = nullptr);
DecodeStatus Decode(const FrameView& f, Valset* out, std::string* why = nullptr);

}  // namespace magpie::ublox
