#include "magpie/ublox/messages.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <type_traits>

namespace magpie::ublox {
namespace {

// Little-endian writer / reader over a byte buffer.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>* out) : out_(out) {}
  template <class T>
  void Put(T v) {
    using U = std::make_unsigned_t<T>;
    U u = static_cast<U>(v);
    for (size_t i = 0; i < sizeof(T); ++i) {
      out_->push_back(static_cast<uint8_t>(u & 0xFF));
      if constexpr (sizeof(T) > 1) u = static_cast<U>(u >> 8);
    }
  }
  template <size_t N>
  void Put(const std::array<uint8_t, N>& a) {
    out_->insert(out_->end(), a.begin(), a.end());
  }

 private:
  std::vector<uint8_t>* out_;
};

class Reader {
 public:
  explicit Reader(const uint8_t* p) : p_(p) {}
  template <class T>
  void Get(T* v) {
    using U = std::make_unsigned_t<T>;
    U u = 0;
    for (size_t i = 0; i < sizeof(T); ++i) u = static_cast<U>(u | static_cast<U>(static_cast<U>(p_[i]) << (8 * i)));
    *v = static_cast<T>(u);
    p_ += sizeof(T);
  }
  template <size_t N>
  void Get(std::array<uint8_t, N>* a) {
    std::memcpy(a->data(), p_, N);
    p_ += N;
  }

 private:
  const uint8_t* p_;
};

DecodeStatus Fail(DecodeStatus s, std::string* why, const std::string& text) {
  if (why) *why = text;
  return s;
}

DecodeStatus CheckFrame(const FrameView& f, uint8_t cls, uint8_t id, size_t length,
                        const char* name, std::string* why) {
  if (f.cls != cls || f.id != id) return Fail(DecodeStatus::kWrongMessage, why, std::string("not ") + name);
  if (f.length != length) {
    return Fail(DecodeStatus::kBadLength, why,
                std::string(name) + ": payload of " + std::to_string(f.length) + " bytes, expected " +
                    std::to_string(length));
  }
  return DecodeStatus::kOk;
}

// Range checks shared by NAV-PVT and NAV-HPPOSLLH.
constexpr int32_t kMaxLat = 900'000'000;
constexpr int32_t kMaxLon = 1'800'000'000;
constexpr int32_t kMinHeightMm = -10'000'000;   // -10 km
constexpr int32_t kMaxHeightMm = 100'000'000;   // 100 km

DecodeStatus CheckPosition(const char* name, int32_t lat, int32_t lon, int32_t height_mm,
                           std::string* why) {
  if (lat < -kMaxLat || lat > kMaxLat) {
    return Fail(DecodeStatus::kOutOfRange, why,
                std::string(name) + ": lat " + std::to_string(lat) + " x 1e-7 deg outside [-90, 90] deg");
  }
  if (lon < -kMaxLon || lon > kMaxLon) {
    return Fail(DecodeStatus::kOutOfRange, why,
                std::string(name) + ": lon " + std::to_string(lon) + " x 1e-7 deg outside [-180, 180] deg");
  }
  if (height_mm < kMinHeightMm || height_mm > kMaxHeightMm) {
    return Fail(DecodeStatus::kOutOfRange, why,
                std::string(name) + ": height " + std::to_string(height_mm) +
                    " mm outside [-10, 100] km");
  }
  return DecodeStatus::kOk;
}

DecodeStatus CheckItow(const char* name, uint32_t itow, std::string* why) {
  if (itow >= kMsPerWeek) {
    return Fail(DecodeStatus::kOutOfRange, why,
                std::string(name) + ": iTOW " + std::to_string(itow) + " ms, expected < 604800000");
  }
  return DecodeStatus::kOk;
}

bool FitsSize(uint64_t value, size_t size) {
  return size >= 8 || value < (uint64_t{1} << (8 * size));
}

}  // namespace

const char* ToString(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kWrongMessage: return "wrong message";
    case DecodeStatus::kBadLength: return "bad length";
    case DecodeStatus::kOutOfRange: return "out of range";
    case DecodeStatus::kUnsupportedVersion: return "unsupported version";
  }
  return "?";
}

const char* ToString(ReceiverPort p) {
  switch (p) {
    case ReceiverPort::kUart1: return "uart1";
    case ReceiverPort::kUart2: return "uart2";
    case ReceiverPort::kUsb: return "usb";
  }
  return "?";
}

bool NavPvt::operator==(const NavPvt& o) const {
  return EncodePayload(*this) == EncodePayload(o);
}
bool NavHpposllh::operator==(const NavHpposllh& o) const {
  return EncodePayload(*this) == EncodePayload(o);
}

size_t ConfigValueSize(uint32_t key) {
  switch ((key >> 28) & 0x7) {
    case 1: return 1;  // one bit, sent as a byte
    case 2: return 1;
    case 3: return 2;
    case 4: return 4;
    case 5: return 8;
    default: return 0;
  }
}

Valset RateConfiguration(ReceiverPort port, uint16_t meas_period_ms, bool high_precision,
                         bool disable_nmea) {
  uint32_t pvt = keys::kMsgoutNavPvtUart1, hp = keys::kMsgoutNavHpposllhUart1;
  uint32_t ubx = keys::kUart1OutprotUbx, nmea = keys::kUart1OutprotNmea;
  if (port == ReceiverPort::kUart2) {
    pvt = keys::kMsgoutNavPvtUart2;
    hp = keys::kMsgoutNavHpposllhUart2;
    ubx = keys::kUart2OutprotUbx;
    nmea = keys::kUart2OutprotNmea;
  } else if (port == ReceiverPort::kUsb) {
    pvt = keys::kMsgoutNavPvtUsb;
    hp = keys::kMsgoutNavHpposllhUsb;
    ubx = keys::kUsbOutprotUbx;
    nmea = keys::kUsbOutprotNmea;
  }
  Valset v;
  v.layers = Valset::kRam;
  v.items = {{keys::kRateMeas, meas_period_ms},
             {keys::kRateNav, 1},
             {ubx, 1},
             {pvt, 1},
             {hp, high_precision ? 1u : 0u}};
  if (disable_nmea) v.items.push_back({nmea, 0});
  return v;
}

// --- NAV-PVT ------------------------------------------------------------------------------------

std::vector<uint8_t> EncodePayload(const NavPvt& m) {
  std::vector<uint8_t> out;
  out.reserve(NavPvt::kLength);
  Writer w(&out);
  w.Put(m.itow_ms);
  w.Put(m.year);
  w.Put(m.month);
  w.Put(m.day);
  w.Put(m.hour);
  w.Put(m.min);
  w.Put(m.sec);
  w.Put(m.valid);
  w.Put(m.t_acc_ns);
  w.Put(m.nano_ns);
  w.Put(m.fix_type);
  w.Put(m.flags);
  w.Put(m.flags2);
  w.Put(m.num_sv);
  w.Put(m.lon_1e7deg);
  w.Put(m.lat_1e7deg);
  w.Put(m.height_mm);
  w.Put(m.hmsl_mm);
  w.Put(m.h_acc_mm);
  w.Put(m.v_acc_mm);
  w.Put(m.vel_n_mmps);
  w.Put(m.vel_e_mmps);
  w.Put(m.vel_d_mmps);
  w.Put(m.g_speed_mmps);
  w.Put(m.head_mot_1e5deg);
  w.Put(m.s_acc_mmps);
  w.Put(m.head_acc_1e5deg);
  w.Put(m.p_dop_001);
  w.Put(m.flags3);
  w.Put(m.reserved1);
  w.Put(m.head_veh_1e5deg);
  w.Put(m.mag_dec_1e2deg);
  w.Put(m.mag_acc_1e2deg);
  return out;
}

DecodeStatus Decode(const FrameView& f, NavPvt* out, std::string* why) {
  if (DecodeStatus s = CheckFrame(f, NavPvt::kClass, NavPvt::kId, NavPvt::kLength, "NAV-PVT", why);
      s != DecodeStatus::kOk) {
    return s;
  }
  NavPvt m;
  Reader r(f.payload);
  r.Get(&m.itow_ms);
  r.Get(&m.year);
  r.Get(&m.month);
  r.Get(&m.day);
  r.Get(&m.hour);
  r.Get(&m.min);
  r.Get(&m.sec);
  r.Get(&m.valid);
  r.Get(&m.t_acc_ns);
  r.Get(&m.nano_ns);
  r.Get(&m.fix_type);
  r.Get(&m.flags);
  r.Get(&m.flags2);
  r.Get(&m.num_sv);
  r.Get(&m.lon_1e7deg);
  r.Get(&m.lat_1e7deg);
  r.Get(&m.height_mm);
  r.Get(&m.hmsl_mm);
  r.Get(&m.h_acc_mm);
  r.Get(&m.v_acc_mm);
  r.Get(&m.vel_n_mmps);
  r.Get(&m.vel_e_mmps);
  r.Get(&m.vel_d_mmps);
  r.Get(&m.g_speed_mmps);
  r.Get(&m.head_mot_1e5deg);
  r.Get(&m.s_acc_mmps);
  r.Get(&m.head_acc_1e5deg);
  r.Get(&m.p_dop_001);
  r.Get(&m.flags3);
  r.Get(&m.reserved1);
  r.Get(&m.head_veh_1e5deg);
  r.Get(&m.mag_dec_1e2deg);
  r.Get(&m.mag_acc_1e2deg);
  if (DecodeStatus s = CheckItow("NAV-PVT", m.itow_ms, why); s != DecodeStatus::kOk) return s;
  if (m.fix_type > static_cast<uint8_t>(FixType::kTimeOnly)) {
    return Fail(DecodeStatus::kOutOfRange, why,
                "NAV-PVT: fixType " + std::to_string(m.fix_type) + ", expected 0..5");
  }
  if (((m.flags >> NavPvt::kCarrSolnShift) & 3) == 3) {
    return Fail(DecodeStatus::kOutOfRange, why, "NAV-PVT: carrSoln 3, expected 0 (none), 1 (float) or 2 (fixed)");
  }
  if (!m.invalid_llh()) {
    if (DecodeStatus s = CheckPosition("NAV-PVT", m.lat_1e7deg, m.lon_1e7deg, m.height_mm, why);
        s != DecodeStatus::kOk) {
      return s;
    }
  }
  *out = m;
  return DecodeStatus::kOk;
}

void AppendFrame(const NavPvt& m, std::vector<uint8_t>* out) {
  const std::vector<uint8_t> p = EncodePayload(m);
  AppendFrame(NavPvt::kClass, NavPvt::kId, p.data(), p.size(), out);
}

// --- NAV-HPPOSLLH -----------------------------------------------------------------------------

std::vector<uint8_t> EncodePayload(const NavHpposllh& m) {
  std::vector<uint8_t> out;
  out.reserve(NavHpposllh::kLength);
  Writer w(&out);
  w.Put(m.version);
  w.Put(m.reserved0);
  w.Put(m.flags);
  w.Put(m.itow_ms);
  w.Put(m.lon_1e7deg);
  w.Put(m.lat_1e7deg);
  w.Put(m.height_mm);
  w.Put(m.hmsl_mm);
  w.Put(m.lon_hp_1e9deg);
  w.Put(m.lat_hp_1e9deg);
  w.Put(m.height_hp_01mm);
  w.Put(m.hmsl_hp_01mm);
  w.Put(m.h_acc_01mm);
  w.Put(m.v_acc_01mm);
  return out;
}

DecodeStatus Decode(const FrameView& f, NavHpposllh* out, std::string* why) {
  if (DecodeStatus s = CheckFrame(f, NavHpposllh::kClass, NavHpposllh::kId, NavHpposllh::kLength,
                                  "NAV-HPPOSLLH", why);
      s != DecodeStatus::kOk) {
    return s;
  }
  NavHpposllh m;
  Reader r(f.payload);
  r.Get(&m.version);
  r.Get(&m.reserved0);
  r.Get(&m.flags);
  r.Get(&m.itow_ms);
  r.Get(&m.lon_1e7deg);
  r.Get(&m.lat_1e7deg);
  r.Get(&m.height_mm);
  r.Get(&m.hmsl_mm);
  r.Get(&m.lon_hp_1e9deg);
  r.Get(&m.lat_hp_1e9deg);
  r.Get(&m.height_hp_01mm);
  r.Get(&m.hmsl_hp_01mm);
  r.Get(&m.h_acc_01mm);
  r.Get(&m.v_acc_01mm);
  if (m.version != 0) {
    return Fail(DecodeStatus::kUnsupportedVersion, why,
                "NAV-HPPOSLLH: version " + std::to_string(m.version) + ", expected 0");
  }
  if (DecodeStatus s = CheckItow("NAV-HPPOSLLH", m.itow_ms, why); s != DecodeStatus::kOk) return s;
  auto hp = [&](const char* field, int v, int limit, const char* unit) {
    return Fail(DecodeStatus::kOutOfRange, why,
                std::string("NAV-HPPOSLLH: ") + field + " " + std::to_string(v) + " " + unit +
                    " outside [-" + std::to_string(limit) + ", " + std::to_string(limit) + "]");
  };
  if (m.lon_hp_1e9deg < -99 || m.lon_hp_1e9deg > 99) return hp("lonHp", m.lon_hp_1e9deg, 99, "x 1e-9 deg");
  if (m.lat_hp_1e9deg < -99 || m.lat_hp_1e9deg > 99) return hp("latHp", m.lat_hp_1e9deg, 99, "x 1e-9 deg");
  if (m.height_hp_01mm < -9 || m.height_hp_01mm > 9) return hp("heightHp", m.height_hp_01mm, 9, "x 0.1 mm");
  if (m.hmsl_hp_01mm < -9 || m.hmsl_hp_01mm > 9) return hp("hMSLHp", m.hmsl_hp_01mm, 9, "x 0.1 mm");
  if (!m.invalid_llh()) {
    if (DecodeStatus s = CheckPosition("NAV-HPPOSLLH", m.lat_1e7deg, m.lon_1e7deg, m.height_mm, why);
        s != DecodeStatus::kOk) {
      return s;
    }
  }
  *out = m;
  return DecodeStatus::kOk;
}

void AppendFrame(const NavHpposllh& m, std::vector<uint8_t>* out) {
  const std::vector<uint8_t> p = EncodePayload(m);
  AppendFrame(NavHpposllh::kClass, NavHpposllh::kId, p.data(), p.size(), out);
}

// --- ACK ----------------------------------------------------------------------------------------

std::vector<uint8_t> EncodePayload(const Ack& m) { return {m.acked_cls, m.acked_id}; }

DecodeStatus Decode(const FrameView& f, Ack* out, std::string* why) {
  if (f.cls != Ack::kClass || (f.id != Ack::kIdAck && f.id != Ack::kIdNak)) {
    return Fail(DecodeStatus::kWrongMessage, why, "not ACK-ACK/ACK-NAK");
  }
  if (f.length != Ack::kLength) {
    return Fail(DecodeStatus::kBadLength, why,
                std::string(f.id == Ack::kIdAck ? "ACK-ACK" : "ACK-NAK") + ": payload of " +
                    std::to_string(f.length) + " bytes, expected 2");
  }
  out->ack = f.id == Ack::kIdAck;
  out->acked_cls = f.payload[0];
  out->acked_id = f.payload[1];
  return DecodeStatus::kOk;
}

void AppendFrame(const Ack& m, std::vector<uint8_t>* out) {
  const std::vector<uint8_t> p = EncodePayload(m);
  AppendFrame(Ack::kClass, m.ack ? Ack::kIdAck : Ack::kIdNak, p.data(), p.size(), out);
}

// --- CFG-VALSET ---------------------------------------------------------------------------------

std::vector<uint8_t> EncodePayload(const Valset& m) {
  if (m.items.size() > Valset::kMaxItems) {
    throw std::invalid_argument("CFG-VALSET: " + std::to_string(m.items.size()) +
                                " items, at most 64");
  }
  std::vector<uint8_t> out;
  Writer w(&out);
  w.Put(m.version);
  w.Put(m.layers);
  w.Put(m.reserved0);
  for (const ConfigItem& item : m.items) {
    const size_t size = ConfigValueSize(item.key);
    char key[16];
    std::snprintf(key, sizeof(key), "0x%08x", item.key);
    if (size == 0) {
      throw std::invalid_argument(std::string("CFG-VALSET: key ") + key + " has no defined value size");
    }
    const bool one_bit = ((item.key >> 28) & 0x7) == 1;
    if (!FitsSize(item.value, size) || (one_bit && item.value > 1)) {
      throw std::invalid_argument(std::string("CFG-VALSET: value ") + std::to_string(item.value) +
                                  " does not fit key " + key + " (" + std::to_string(size) + " byte" +
                                  (size > 1 ? "s" : "") + (one_bit ? ", one bit" : "") + ")");
    }
    w.Put(item.key);
    uint64_t v = item.value;
    for (size_t i = 0; i < size; ++i, v >>= 8) out.push_back(static_cast<uint8_t>(v & 0xFF));
  }
  return out;
}

DecodeStatus Decode(const FrameView& f, Valset* out, std::string* why) {
  if (f.cls != Valset::kClass || f.id != Valset::kId) {
    return Fail(DecodeStatus::kWrongMessage, why, "not CFG-VALSET");
  }
  if (f.length < 4) {
    return Fail(DecodeStatus::kBadLength, why,
                "CFG-VALSET: payload of " + std::to_string(f.length) + " bytes, expected >= 4");
  }
  Valset m;
  Reader r(f.payload);
  r.Get(&m.version);
  r.Get(&m.layers);
  r.Get(&m.reserved0);
  if (m.version != 0 && m.version != 1) {
    return Fail(DecodeStatus::kUnsupportedVersion, why,
                "CFG-VALSET: version " + std::to_string(m.version) + ", expected 0 or 1");
  }
  size_t pos = 4;
  while (pos < f.length) {
    if (f.length - pos < 4) {
      return Fail(DecodeStatus::kBadLength, why, "CFG-VALSET: key cut short at byte " + std::to_string(pos));
    }
    ConfigItem item;
    Reader k(f.payload + pos);
    k.Get(&item.key);
    pos += 4;
    const size_t size = ConfigValueSize(item.key);
    if (size == 0) {
      return Fail(DecodeStatus::kOutOfRange, why,
                  "CFG-VALSET: key " + std::to_string(item.key) + " has no defined value size");
    }
    if (f.length - pos < size) {
      return Fail(DecodeStatus::kBadLength, why, "CFG-VALSET: value cut short at byte " + std::to_string(pos));
    }
    for (size_t i = 0; i < size; ++i) item.value |= static_cast<uint64_t>(f.payload[pos + i]) << (8 * i);
    pos += size;
    m.items.push_back(item);
  }
  if (m.items.size() > Valset::kMaxItems) {
    return Fail(DecodeStatus::kOutOfRange, why,
                "CFG-VALSET: " + std::to_string(m.items.size()) + " items, at most 64");
  }
  *out = std::move(m);
  return DecodeStatus::kOk;
}

void AppendFrame(const Valset& m, std::vector<uint8_t>* out) {
  const std::vector<uint8_t> p = EncodePayload(m);
  AppendFrame(Valset::kClass, Valset::kId, p.data(), p.size(), out);
}

}  // namespace magpie::ublox
