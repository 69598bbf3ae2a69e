// The pure u-blox library: framing and checksum (known answers), byte-exact round trips of every
// message, decoder range checks, the streaming parser's resynchronisation and counters, epoch
// assembly and the NavSatFix mapping (the simulator's conventions).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "magpie/ublox/fix.hpp"
#include "magpie/ublox/messages.hpp"
#include "magpie/ublox/stream.hpp"
#include "magpie/ublox/ubx.hpp"
#include "ublox_emulator.hpp"

namespace magpie::ublox {
namespace {

using Bytes = std::vector<uint8_t>;

// An independent reference: the u-blox checksum written out as the interface description does.
Bytes ReferenceFrame(uint8_t cls, uint8_t id, const Bytes& payload) {
  const size_t n = payload.size();
  Bytes f(n + 8);
  f[0] = 0xB5;
  f[1] = 0x62;
  f[2] = cls;
  f[3] = id;
  f[4] = static_cast<uint8_t>(n % 256);
  f[5] = static_cast<uint8_t>(n / 256);
  for (size_t i = 0; i < n; ++i) f[6 + i] = payload[i];
  unsigned a = 0, b = 0;
  for (size_t i = 2; i < n + 6; ++i) {
    a = (a + f[i]) % 256;
    b = (b + a) % 256;
  }
  f[n + 6] = static_cast<uint8_t>(a);
  f[n + 7] = static_cast<uint8_t>(b);
  return f;
}

void Put(Bytes* p, size_t at, uint64_t v, size_t n) {
  for (size_t i = 0; i < n; ++i) (*p)[at + i] = static_cast<uint8_t>(v >> (8 * i));
}


// Feeds `bytes` in chunks of `chunk` (0: all at once); returns the frames, whole.
std::vector<Bytes> ParseAll(UbxParser* parser, const Bytes& bytes, size_t chunk = 0) {
  std::vector<Bytes> out;
  const size_t step = chunk == 0 ? std::max<size_t>(bytes.size(), 1) : chunk;
  for (size_t pos = 0; pos < bytes.size(); pos += step) {
    parser->Feed(bytes.data() + pos, std::min(step, bytes.size() - pos), [&](const FrameView& f) {
      Bytes whole;
      AppendFrame(f.cls, f.id, f.payload, f.length, &whole);
      out.push_back(whole);
    });
  }
  return out;
}

void ExpectAccounting(const UbxParser& p) {
  const ParserCounters& c = p.counters();
  EXPECT_EQ(c.bytes, c.frame_bytes + c.discarded_bytes + p.pending());
  EXPECT_EQ(c.resyncs == 0, c.discarded_bytes == 0);
}

NavPvt SamplePvt() {
  NavPvt m;
  m.itow_ms = 345'600'100;
  m.year = 2025;
  m.month = 3;
  m.day = 14;
  m.hour = 12;
  m.min = 34;
  m.sec = 56;
  m.valid = 0x37;
  m.t_acc_ns = 21;
  m.nano_ns = -12345;
  m.fix_type = 3;
  m.flags = NavPvt::kGnssFixOk | NavPvt::kDiffSoln | (2 << NavPvt::kCarrSolnShift);
  m.flags2 = 0xE0;
  m.num_sv = 19;
  m.lon_1e7deg = 544'258'123;
  m.lat_1e7deg = -244'439'987;
  m.height_mm = 30'123;
  m.hmsl_mm = -9'877;
  m.h_acc_mm = 14;
  m.v_acc_mm = 21;
  m.vel_n_mmps = -1571;
  m.vel_e_mmps = 300;
  m.vel_d_mmps = -12;
  m.g_speed_mmps = 1600;
  m.head_mot_1e5deg = 9'000'123;
  m.s_acc_mmps = 40;
  m.head_acc_1e5deg = 150'000;
  m.p_dop_001 = 121;
  m.flags3 = 0x0004;
  m.reserved1 = {1, 2, 3, 4};
  m.head_veh_1e5deg = -2'000'000;
  m.mag_dec_1e2deg = -345;
  m.mag_acc_1e2deg = 77;
  return m;
}

NavHpposllh SampleHppos() {
  NavHpposllh m;
  m.version = 0;
  m.reserved0 = {9, 8};
  m.flags = 0;
  m.itow_ms = 345'600'100;
  m.lon_1e7deg = 544'258'123;
  m.lat_1e7deg = -244'439'987;
  m.height_mm = 30'123;
  m.hmsl_mm = -9'877;
  m.lon_hp_1e9deg = 45;
  m.lat_hp_1e9deg = -67;
  m.height_hp_01mm = 4;
  m.hmsl_hp_01mm = -3;
  m.h_acc_01mm = 143;
  m.v_acc_01mm = 212;
  return m;
}

// --- Framing -----------------------------------------------------------------------------------

TEST(UbloxFraming, ChecksumKnownAnswers) {
  // ACK-ACK of CFG-PRT and the CFG-RATE poll, as printed in u-blox's documentation.
  Ack a;
  a.acked_cls = 0x06;
  a.acked_id = 0x00;
  Bytes ack;
  AppendFrame(a, &ack);
  EXPECT_EQ(ack, (Bytes{0xB5, 0x62, 0x05, 0x01, 0x02, 0x00, 0x06, 0x00, 0x0E, 0x37}));
  EXPECT_EQ(EncodeFrame(0x06, 0x08, {}), (Bytes{0xB5, 0x62, 0x06, 0x08, 0x00, 0x00, 0x0E, 0x30}));
  EXPECT_EQ(EncodeFrame(0x01, 0x07, Bytes(92, 0xAB)), ReferenceFrame(0x01, 0x07, Bytes(92, 0xAB)));
}

// --- Messages: byte-exact round trips ----------------------------------------------------------

TEST(UbloxMessages, NavPvtRoundTripIsByteExact) {
  const NavPvt m = SamplePvt();
  // The interface description's layout, written out independently of the encoder.
  Bytes p(92, 0);
  Put(&p, 0, m.itow_ms, 4);
  Put(&p, 4, m.year, 2);
  p[6] = m.month;
  p[7] = m.day;
  p[8] = m.hour;
  p[9] = m.min;
  p[10] = m.sec;
  p[11] = m.valid;
  Put(&p, 12, m.t_acc_ns, 4);
  Put(&p, 16, static_cast<uint32_t>(m.nano_ns), 4);
  p[20] = m.fix_type;
  p[21] = m.flags;
  p[22] = m.flags2;
  p[23] = m.num_sv;
  Put(&p, 24, static_cast<uint32_t>(m.lon_1e7deg), 4);
  Put(&p, 28, static_cast<uint32_t>(m.lat_1e7deg), 4);
  Put(&p, 32, static_cast<uint32_t>(m.height_mm), 4);
  Put(&p, 36, static_cast<uint32_t>(m.hmsl_mm), 4);
  Put(&p, 40, m.h_acc_mm, 4);
  Put(&p, 44, m.v_acc_mm, 4);
  Put(&p, 48, static_cast<uint32_t>(m.vel_n_mmps), 4);
  Put(&p, 52, static_cast<uint32_t>(m.vel_e_mmps), 4);
  Put(&p, 56, static_cast<uint32_t>(m.vel_d_mmps), 4);
  Put(&p, 60, static_cast<uint32_t>(m.g_speed_mmps), 4);
  Put(&p, 64, static_cast<uint32_t>(m.head_mot_1e5deg), 4);
  Put(&p, 68, m.s_acc_mmps, 4);
  Put(&p, 72, m.head_acc_1e5deg, 4);
  Put(&p, 76, m.p_dop_001, 2);
  Put(&p, 78, m.flags3, 2);
  for (int i = 0; i < 4; ++i) p[80 + i] = m.reserved1[i];
  Put(&p, 84, static_cast<uint32_t>(m.head_veh_1e5deg), 4);
  Put(&p, 88, static_cast<uint16_t>(m.mag_dec_1e2deg), 2);
  Put(&p, 90, m.mag_acc_1e2deg, 2);
  Bytes frame;
  AppendFrame(m, &frame);
  ASSERT_EQ(frame, ReferenceFrame(0x01, 0x07, p));

  UbxParser parser;
  NavPvt back;
  int n = 0;
  parser.Feed(frame.data(), frame.size(), [&](const FrameView& f) {
    ++n;
    EXPECT_EQ(Decode(f, &back), DecodeStatus::kOk);
  });
  ASSERT_EQ(n, 1);
  EXPECT_EQ(back, m);
  Bytes again;
  AppendFrame(back, &again);
  EXPECT_EQ(again, frame);
  EXPECT_TRUE(back.gnss_fix_ok());
  EXPECT_TRUE(back.diff_soln());
  EXPECT_EQ(back.carrier(), CarrierSolution::kFixed);
  EXPECT_FALSE(back.invalid_llh());
}

TEST(UbloxMessages, NavHpposllhRoundTripIsByteExact) {
  const NavHpposllh m = SampleHppos();
  Bytes p(36, 0);
  p[0] = m.version;
  p[1] = m.reserved0[0];
  p[2] = m.reserved0[1];
  p[3] = m.flags;
  Put(&p, 4, m.itow_ms, 4);
  Put(&p, 8, static_cast<uint32_t>(m.lon_1e7deg), 4);
  Put(&p, 12, static_cast<uint32_t>(m.lat_1e7deg), 4);
  Put(&p, 16, static_cast<uint32_t>(m.height_mm), 4);
  Put(&p, 20, static_cast<uint32_t>(m.hmsl_mm), 4);
  p[24] = static_cast<uint8_t>(m.lon_hp_1e9deg);
  p[25] = static_cast<uint8_t>(m.lat_hp_1e9deg);
  p[26] = static_cast<uint8_t>(m.height_hp_01mm);
  p[27] = static_cast<uint8_t>(m.hmsl_hp_01mm);
  Put(&p, 28, m.h_acc_01mm, 4);
  Put(&p, 32, m.v_acc_01mm, 4);
  Bytes frame;
  AppendFrame(m, &frame);
  ASSERT_EQ(frame, ReferenceFrame(0x01, 0x14, p));
  UbxParser parser;
  const auto frames = ParseAll(&parser, frame, 1);
  ASSERT_EQ(frames.size(), 1u);
  FrameView f{0x01, 0x14, frames[0].data() + 6, 36};
  NavHpposllh back;
  ASSERT_EQ(Decode(f, &back), DecodeStatus::kOk);
  EXPECT_EQ(back, m);
  Bytes again;
  AppendFrame(back, &again);
  EXPECT_EQ(again, frame);
}

TEST(UbloxMessages, AckAndNakRoundTrip) {
  for (bool ack : {true, false}) {
    Ack a;
    a.ack = ack;
    a.acked_cls = 0x06;
    a.acked_id = 0x8A;
    Bytes frame;
    AppendFrame(a, &frame);
    EXPECT_EQ(frame, ReferenceFrame(0x05, ack ? 0x01 : 0x00, {0x06, 0x8A}));
    UbxParser parser;
    Ack back;
    parser.Feed(frame.data(), frame.size(), [&](const FrameView& f) { ASSERT_EQ(Decode(f, &back), DecodeStatus::kOk); });
    EXPECT_EQ(back, a);
    Bytes again;
    AppendFrame(back, &again);
    EXPECT_EQ(again, frame);
  }
}

TEST(UbloxMessages, ValsetOfTheRatesIsByteExactAndRoundTrips) {
  const Valset v = RateConfiguration(ReceiverPort::kUart1, 100, true, true);
  // version 0, RAM, reserved; RATE-MEAS 100 ms, RATE-NAV 1, UART1OUTPROT-UBX on,
  // MSGOUT NAV-PVT / NAV-HPPOSLLH UART1 1, UART1OUTPROT-NMEA off.
  const Bytes payload = {0x00, 0x01, 0x00, 0x00,                          //
                         0x01, 0x00, 0x21, 0x30, 0x64, 0x00,              // 0x30210001 = 100
                         0x02, 0x00, 0x21, 0x30, 0x01, 0x00,              // 0x30210002 = 1
                         0x01, 0x00, 0x74, 0x10, 0x01,                    // 0x10740001 = 1
                         0x07, 0x00, 0x91, 0x20, 0x01,                    // 0x20910007 = 1
                         0x34, 0x00, 0x91, 0x20, 0x01,                    // 0x20910034 = 1
                         0x02, 0x00, 0x74, 0x10, 0x00};                   // 0x10740002 = 0
  Bytes frame;
  AppendFrame(v, &frame);
  EXPECT_EQ(frame, ReferenceFrame(0x06, 0x8A, payload));
  UbxParser parser;
  Valset back;
  parser.Feed(frame.data(), frame.size(), [&](const FrameView& f) { ASSERT_EQ(Decode(f, &back), DecodeStatus::kOk); });
  EXPECT_EQ(back, v);
  Bytes again;
  AppendFrame(back, &again);
  EXPECT_EQ(again, frame);

  // Other ports use their own keys; NAV-HPPOSLLH off without high precision.
  const Valset usb = RateConfiguration(ReceiverPort::kUsb, 50, false, false);
  ASSERT_EQ(usb.items.size(), 5u);
  EXPECT_EQ(usb.items[0], (ConfigItem{keys::kRateMeas, 50}));
  EXPECT_EQ(usb.items[2], (ConfigItem{keys::kUsbOutprotUbx, 1}));
  EXPECT_EQ(usb.items[3], (ConfigItem{keys::kMsgoutNavPvtUsb, 1}));
  EXPECT_EQ(usb.items[4], (ConfigItem{keys::kMsgoutNavHpposllhUsb, 0}));
  EXPECT_EQ(RateConfiguration(ReceiverPort::kUart2, 50, true, false).items[3].key, keys::kMsgoutNavPvtUart2);
}

TEST(UbloxMessages, ValsetEncoderRefusesWhatTheReceiverWouldNot) {
  auto error_of = [](const Valset& v) {
    try {
      EncodePayload(v);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  Valset v;
  v.items = {{0x00210001, 1}};  // size bits 0: undefined
  EXPECT_NE(error_of(v).find("0x00210001"), std::string::npos) << error_of(v);
  v.items = {{keys::kRateMeas, 70000}};  // U2
  EXPECT_NE(error_of(v).find("does not fit key 0x30210001 (2 bytes)"), std::string::npos) << error_of(v);
  v.items = {{keys::kUart1OutprotNmea, 2}};  // one bit
  EXPECT_NE(error_of(v).find("one bit"), std::string::npos) << error_of(v);
  v.items.assign(65, ConfigItem{keys::kRateNav, 1});
  EXPECT_NE(error_of(v).find("at most 64"), std::string::npos) << error_of(v);
  EXPECT_EQ(ConfigValueSize(0x40520001), 4u);  // CFG-UART1-BAUDRATE, U4
  EXPECT_EQ(ConfigValueSize(0x50000000), 8u);
}

TEST(UbloxMessages, DecodersRejectOutOfRangeValuesAndSayWhich) {
  struct Case {
    const char* what;
    std::function<void(NavPvt*)> change;
    DecodeStatus status;
    const char* names;
  };
  const Case pvt_cases[] = {
      {"latitude", [](NavPvt* m) { m->lat_1e7deg = 900'000'001; }, DecodeStatus::kOutOfRange, "lat"},
      {"longitude", [](NavPvt* m) { m->lon_1e7deg = -1'800'000'001; }, DecodeStatus::kOutOfRange, "lon"},
      {"height", [](NavPvt* m) { m->height_mm = 100'000'001; }, DecodeStatus::kOutOfRange, "height"},
      {"fix type", [](NavPvt* m) { m->fix_type = 6; }, DecodeStatus::kOutOfRange, "fixType"},
      {"carrier", [](NavPvt* m) { m->flags |= 3 << NavPvt::kCarrSolnShift; }, DecodeStatus::kOutOfRange, "carrSoln"},
      {"time of week", [](NavPvt* m) { m->itow_ms = kMsPerWeek; }, DecodeStatus::kOutOfRange, "iTOW"},
  };
  for (const Case& c : pvt_cases) {
    NavPvt m = SamplePvt();
    c.change(&m);
    const Bytes p = EncodePayload(m);
    NavPvt out;
    std::string why;
    EXPECT_EQ(Decode(FrameView{0x01, 0x07, p.data(), p.size()}, &out, &why), c.status) << c.what;
    EXPECT_NE(why.find(c.names), std::string::npos) << c.what << ": " << why;
  }
  // With invalidLlh the position fields are not the receiver's claim: not checked.
  NavPvt m = SamplePvt();
  m.lat_1e7deg = std::numeric_limits<int32_t>::max();
  m.flags3 |= NavPvt::kInvalidLlh;
  Bytes p = EncodePayload(m);
  NavPvt out;
  EXPECT_EQ(Decode(FrameView{0x01, 0x07, p.data(), p.size()}, &out), DecodeStatus::kOk);
  // Wrong length (a u-blox 7's 84-byte NAV-PVT) and wrong message.
  std::string why;
  EXPECT_EQ(Decode(FrameView{0x01, 0x07, p.data(), 84}, &out, &why), DecodeStatus::kBadLength);
  EXPECT_NE(why.find("84 bytes, expected 92"), std::string::npos) << why;
  EXPECT_EQ(Decode(FrameView{0x01, 0x14, p.data(), 36}, &out), DecodeStatus::kWrongMessage);

  const std::pair<std::function<void(NavHpposllh*)>, const char*> hp_cases[] = {
      {[](NavHpposllh* h) { h->lat_hp_1e9deg = 100; }, "latHp"},
      {[](NavHpposllh* h) { h->lon_hp_1e9deg = -100; }, "lonHp"},
      {[](NavHpposllh* h) { h->height_hp_01mm = 10; }, "heightHp"},
      {[](NavHpposllh* h) { h->hmsl_hp_01mm = -10; }, "hMSLHp"},
      {[](NavHpposllh* h) { h->lat_1e7deg = -900'000'001; }, "lat"},
  };
  for (const auto& [change, name] : hp_cases) {
    NavHpposllh h = SampleHppos();
    change(&h);
    const Bytes q = EncodePayload(h);
    NavHpposllh hout;
    std::string text;
    EXPECT_EQ(Decode(FrameView{0x01, 0x14, q.data(), q.size()}, &hout, &text), DecodeStatus::kOutOfRange) << name;
    EXPECT_NE(text.find(name), std::string::npos) << text;
  }
  NavHpposllh h = SampleHppos();
  h.version = 1;
  const Bytes q = EncodePayload(h);
  NavHpposllh hout;
  EXPECT_EQ(Decode(FrameView{0x01, 0x14, q.data(), q.size()}, &hout), DecodeStatus::kUnsupportedVersion);
  Ack a;
  const uint8_t three[3] = {6, 0x8A, 0};
  EXPECT_EQ(Decode(FrameView{0x05, 0x01, three, 3}, &a), DecodeStatus::kBadLength);
}

// --- Parser ------------------------------------------------------------------------------------

Bytes PvtFrame(uint32_t itow) {
  NavPvt m = SamplePvt();
  m.itow_ms = itow;
  Bytes f;
  AppendFrame(m, &f);
  return f;
}
Bytes HpFrame(uint32_t itow) {
  NavHpposllh m = SampleHppos();
  m.itow_ms = itow;
  Bytes f;
  AppendFrame(m, &f);
  return f;
}
Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& b : parts) out.insert(out.end(), b.begin(), b.end());
  return out;
}

TEST(UbloxParser, ByteByByteEqualsAllAtOnce) {
  const Bytes stream = Cat({PvtFrame(100), HpFrame(100), PvtFrame(200), HpFrame(200)});
  for (size_t chunk : {0, 1, 3, 7, 50, 1000}) {
    UbxParser p;
    const auto frames = ParseAll(&p, stream, chunk);
    ASSERT_EQ(frames.size(), 4u) << chunk;
    EXPECT_EQ(frames[0], PvtFrame(100));
    EXPECT_EQ(frames[3], HpFrame(200));
    EXPECT_EQ(p.counters().discarded_bytes, 0u);
    EXPECT_EQ(p.counters().resyncs, 0u);
    EXPECT_EQ(p.pending(), 0u);
    ExpectAccounting(p);
  }
}

TEST(UbloxParser, GarbageIsSkippedAndCountedAsOneResyncPerRun) {
  const Bytes nmea = {'$', 'G', 'N', 'G', 'G', 'A', ',', '*', '4', '7', '\r', '\n'};
  const Bytes stream = Cat({nmea, PvtFrame(100), Bytes{0xB5, 0x00, 0x62, 0xB5}, HpFrame(100), nmea});
  UbxParser p;
  const auto frames = ParseAll(&p, stream, 5);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(p.counters().discarded_bytes, 2 * nmea.size() + 4);
  EXPECT_EQ(p.counters().resyncs, 3u);
  EXPECT_EQ(p.counters().broken(), 0u);
  ExpectAccounting(p);
}

TEST(UbloxParser, ChecksumErrorCostsOnlyItsFrame) {
  Bytes bad = PvtFrame(100);
  bad[50] ^= 0x10;
  const Bytes stream = Cat({bad, HpFrame(100), PvtFrame(200)});
  for (size_t chunk : {0, 1, 13}) {
    UbxParser p;
    const auto frames = ParseAll(&p, stream, chunk);
    ASSERT_EQ(frames.size(), 2u) << chunk;
    EXPECT_EQ(frames[0], HpFrame(100));
    EXPECT_EQ(p.counters().checksum_errors, 1u);
    EXPECT_EQ(p.counters().truncated_frames, 0u);
    EXPECT_EQ(p.counters().discarded_bytes, bad.size());
    EXPECT_EQ(p.counters().resyncs, 1u);
    ExpectAccounting(p);
  }
}

TEST(UbloxParser, TruncatedFrameIsCountedAndTheNextFrameFound) {
  Bytes cut = PvtFrame(100);
  cut.resize(60);
  const Bytes stream = Cat({cut, HpFrame(100), PvtFrame(200), HpFrame(200)});
  for (size_t chunk : {0, 1, 9, 64}) {
    UbxParser p;
    const auto frames = ParseAll(&p, stream, chunk);
    ASSERT_EQ(frames.size(), 3u) << chunk;
    EXPECT_EQ(frames[0], HpFrame(100));
    EXPECT_EQ(p.counters().truncated_frames, 1u) << chunk;
    EXPECT_EQ(p.counters().checksum_errors, 0u) << chunk;
    EXPECT_EQ(p.counters().discarded_bytes, 60u);
    ExpectAccounting(p);
  }
}

TEST(UbloxParser, OversizeLengthIsRefusedAtOnce) {
  const Bytes stream = Cat({Bytes{0xB5, 0x62, 0x01, 0x07, 0xFF, 0xFF}, PvtFrame(100)});
  UbxParser p;
  const auto frames = ParseAll(&p, stream, 1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(p.counters().oversize_frames, 1u);
  EXPECT_EQ(p.counters().discarded_bytes, 6u);
  ExpectAccounting(p);
}

TEST(UbloxParser, NoiseInALengthFieldDoesNotHoldBackTheNextFrames) {
  // A header whose length (0x0701 = 1793 bytes) was made by a cut: the next NAV-PVT must come
  // out as soon as its last byte is in, not 1800 bytes later (it would be stamped late).
  const Bytes pvt = PvtFrame(100);
  const Bytes stream = Cat({Bytes{0xB5, 0x62, 0xB5, 0x62, 0x01, 0x07}, pvt});
  UbxParser p;
  std::vector<size_t> delivered_after;  // bytes fed when each frame came out
  size_t fed = 0;
  for (uint8_t b : stream) {
    ++fed;
    p.Feed(&b, 1, [&](const FrameView&) { delivered_after.push_back(fed); });
  }
  ASSERT_EQ(delivered_after.size(), 1u);
  EXPECT_EQ(delivered_after[0], stream.size());
  EXPECT_EQ(p.counters().truncated_frames, 1u);
  ExpectAccounting(p);
}

TEST(UbloxParser, AValidEmptyFrameInsideAPayloadDoesNotSplitIt) {
  // hAcc = 0x000062B5 and vAcc = 0 put B5 62 00 00 00 00 00 00 (a valid zero-length frame of
  // class 0, id 0) inside the payload: the NAV-PVT is still delivered whole, in any chunking.
  NavPvt m = SamplePvt();
  m.h_acc_mm = 0x000062B5;
  m.v_acc_mm = 0;
  Bytes f;
  AppendFrame(m, &f);
  for (size_t chunk : {0, 1, 2, 5}) {
    UbxParser p;
    const auto frames = ParseAll(&p, Cat({Bytes{'x', 'y'}, f, HpFrame(100)}), chunk);
    ASSERT_EQ(frames.size(), 2u) << chunk;
    EXPECT_EQ(frames[0], f);
  }
}

TEST(UbloxParser, ALoneSyncByteAtTheEndWaits) {
  UbxParser p;
  const Bytes pvt = PvtFrame(100);
  const uint8_t b5 = 0xB5;
  p.Feed(&b5, 1, [](const FrameView&) {});
  EXPECT_EQ(p.pending(), 1u);
  int n = 0;
  p.Feed(pvt.data() + 1, pvt.size() - 1, [&](const FrameView&) { ++n; });
  EXPECT_EQ(n, 1);
  EXPECT_EQ(p.counters().discarded_bytes, 0u);
  p.Feed(pvt.data(), 10, [](const FrameView&) {});
  p.Reset();  // e.g. after the port was flushed
  EXPECT_EQ(p.pending(), 0u);
  EXPECT_EQ(p.counters().discarded_bytes, 10u);
  ExpectAccounting(p);
}

TEST(UbloxParser, EmulatorInjectionsGiveTheSameFramesAndCountsInAnyChunking) {
  testing::UbloxEmulator emulator;
  // The bytes the emulator would send for 12 epochs with each kind of injection.
  Bytes stream;
  uint64_t expected_frames = 0;
  for (int i = 0; i < 12; ++i) {
    Bytes pvt;
    AppendFrame(emulator.Pvt(i), &pvt);
    Bytes hp;
    AppendFrame(emulator.Hppos(i), &hp);
    if (i == 3) pvt[20] ^= 1;        // checksum error
    if (i == 6) pvt.resize(50);      // truncated
    if (i == 9) stream.insert(stream.end(), {'$', 'G', 'P'});  // garbage
    expected_frames += (i == 3 || i == 6) ? 1 : 2;
    stream.insert(stream.end(), pvt.begin(), pvt.end());
    stream.insert(stream.end(), hp.begin(), hp.end());
  }
  std::vector<Bytes> reference;
  for (size_t chunk : {0, 1, 2, 3, 17, 100, 145}) {
    UbxParser p;
    const auto frames = ParseAll(&p, stream, chunk);
    EXPECT_EQ(frames.size(), expected_frames) << chunk;
    if (reference.empty()) reference = frames;
    EXPECT_EQ(frames, reference) << chunk;
    EXPECT_EQ(p.counters().checksum_errors, 1u) << chunk;
    EXPECT_EQ(p.counters().truncated_frames, 1u) << chunk;
    EXPECT_EQ(p.counters().oversize_frames, 0u) << chunk;
    EXPECT_EQ(p.counters().discarded_bytes, 100u + 50u + 3u) << chunk;
    EXPECT_EQ(p.counters().resyncs, 3u) << chunk;
    ExpectAccounting(p);
  }
}

// --- Epochs ------------------------------------------------------------------------------------

TEST(UbloxEpochs, PvtAndHpposOfOneItowMakeOneHighPrecisionEpoch) {
  EpochAssembler a(true, 50'000'000);
  std::vector<GnssFix> out;
  a.Add(SamplePvt(), 1000, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(a.waiting());
  a.Add(SampleHppos(), 1500, &out);
  ASSERT_EQ(out.size(), 1u);
  const GnssFix& f = out[0];
  EXPECT_TRUE(f.high_precision);
  EXPECT_EQ(f.stamp_ns, 1000);  // the epoch's first frame
  EXPECT_EQ(f.complete_ns, 1500);
  EXPECT_NEAR(f.latitude_deg, -24.4439987 - 67e-9, 1e-12);
  EXPECT_NEAR(f.longitude_deg, 54.4258123 + 45e-9, 1e-12);
  EXPECT_NEAR(f.height_m, 30.1234, 1e-9);
  EXPECT_NEAR(f.h_acc_m, 0.0143, 1e-12);
  EXPECT_NEAR(f.v_acc_m, 0.0212, 1e-12);
  EXPECT_EQ(f.carrier, CarrierSolution::kFixed);
  EXPECT_EQ(a.counters().paired, 1u);
  EXPECT_EQ(a.counters().pvt_only, 0u);
}

TEST(UbloxEpochs, ALostHpposLeavesTheEpochToNavPvtAlone) {
  EpochAssembler a(true, 50'000'000);
  std::vector<GnssFix> out;
  NavPvt first = SamplePvt();
  a.Add(first, 1000, &out);
  NavPvt second = SamplePvt();
  second.itow_ms += 100;
  a.Add(second, 100'000'000, &out);  // the next epoch's NAV-PVT: the first goes alone
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].high_precision);
  EXPECT_EQ(out[0].itow_ms, first.itow_ms);
  EXPECT_NEAR(out[0].latitude_deg, -24.4439987, 1e-12);
  EXPECT_NEAR(out[0].h_acc_m, 0.014, 1e-12);
  a.Expire(100'000'000 + 49'999'999, &out);  // not yet
  EXPECT_EQ(out.size(), 1u);
  a.Expire(100'000'000 + 50'000'000, &out);  // epoch_timeout passed
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].itow_ms, second.itow_ms);
  EXPECT_EQ(a.counters().pvt_only, 2u);
  EXPECT_EQ(a.counters().epochs, 2u);
}

TEST(UbloxEpochs, HpposFirstOrphansAndNoHighPrecision) {
  EpochAssembler a(true, 50'000'000);
  std::vector<GnssFix> out;
  a.Add(SampleHppos(), 900, &out);  // before its NAV-PVT
  a.Add(SamplePvt(), 1000, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].high_precision);
  EXPECT_EQ(out[0].stamp_ns, 900);
  NavHpposllh orphan = SampleHppos();
  orphan.itow_ms += 100;
  a.Add(orphan, 2000, &out);
  NavPvt later = SamplePvt();
  later.itow_ms += 200;
  a.Add(later, 3000, &out);  // another epoch: the NAV-HPPOSLLH of +100 ms is dropped
  EXPECT_EQ(a.counters().orphan_hppos, 1u);

  EpochAssembler plain(false, 50'000'000);
  out.clear();
  plain.Add(SamplePvt(), 1000, &out);
  ASSERT_EQ(out.size(), 1u);  // at once
  plain.Add(SampleHppos(), 1100, &out);
  EXPECT_EQ(out.size(), 1u);  // ignored
  EXPECT_FALSE(out[0].high_precision);
}

// --- NavSatFix mapping -------------------------------------------------------------------------

GnssFix Fix(FixType type, CarrierSolution carrier, bool diff, double h_acc, double v_acc) {
  GnssFix f;
  f.fix_type = type;
  f.gnss_fix_ok = true;
  f.diff_soln = diff;
  f.carrier = carrier;
  f.position_valid = true;
  f.latitude_deg = 24.4439;
  f.longitude_deg = 54.4258;
  f.height_m = 30.0;
  f.h_acc_m = h_acc;
  f.v_acc_m = v_acc;
  return f;
}

// state_estimation's reading of a NavSatFix (its OnGnss, rtk_float_sigma_m default 0.1 m).
enum class EstimatorSees { kNoFix, kSingle, kFloat, kFixed };
EstimatorSees Estimator(const NavSatFixFields& m) {
  if (m.status < navsat::kStatusFix) return EstimatorSees::kNoFix;
  if (m.status == navsat::kStatusGbasFix) {
    const double sigma_h = std::sqrt(std::max(m.covariance[0], m.covariance[4]));
    return sigma_h > 0.1 ? EstimatorSees::kFloat : EstimatorSees::kFixed;
  }
  return EstimatorSees::kSingle;
}

TEST(UbloxMapping, RtkStatusAndCovarianceFollowTheSimulatorsConvention) {
  const MappingOptions o;
  NavSatFixFields m;
  // RTK fixed (as the simulator's 0.02 m): GBAS, the receiver's sigma.
  ASSERT_EQ(ToNavSatFix(Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.014, 0.021), o, &m), MapResult::kFix);
  EXPECT_EQ(m.status, navsat::kStatusGbasFix);
  EXPECT_EQ(m.service, navsat::kServiceGps);
  EXPECT_EQ(m.covariance_type, navsat::kCovarianceDiagonalKnown);
  EXPECT_DOUBLE_EQ(m.covariance[0], 0.014 * 0.014);
  EXPECT_DOUBLE_EQ(m.covariance[4], 0.014 * 0.014);
  EXPECT_DOUBLE_EQ(m.covariance[8], 0.021 * 0.021);
  for (int k : {1, 2, 3, 5, 6, 7}) EXPECT_EQ(m.covariance[k], 0.0);
  EXPECT_EQ(m.latitude_deg, 24.4439);
  EXPECT_EQ(m.altitude_m, 30.0);
  EXPECT_EQ(Estimator(m), EstimatorSees::kFixed);
  // RTK float: GBAS too, told apart by sigma; a float reporting 5 cm is floored above 0.1 m.
  ASSERT_EQ(ToNavSatFix(Fix(FixType::k3d, CarrierSolution::kFloat, true, 0.05, 0.08), o, &m), MapResult::kFix);
  EXPECT_EQ(m.status, navsat::kStatusGbasFix);
  EXPECT_DOUBLE_EQ(m.covariance[0], 0.15 * 0.15);
  EXPECT_DOUBLE_EQ(m.covariance[8], 0.08 * 0.08);
  EXPECT_EQ(Estimator(m), EstimatorSees::kFloat);
  ASSERT_EQ(ToNavSatFix(Fix(FixType::k3d, CarrierSolution::kFloat, true, 0.3, 0.6), o, &m), MapResult::kFix);
  EXPECT_DOUBLE_EQ(m.covariance[0], 0.3 * 0.3);
  // Differential without carrier: SBAS (the estimator: single); standalone: FIX.
  ASSERT_EQ(ToNavSatFix(Fix(FixType::k3d, CarrierSolution::kNone, true, 0.8, 1.2), o, &m), MapResult::kFix);
  EXPECT_EQ(m.status, navsat::kStatusSbasFix);
  EXPECT_EQ(Estimator(m), EstimatorSees::kSingle);
  ASSERT_EQ(ToNavSatFix(Fix(FixType::kGnssDeadReckoning, CarrierSolution::kNone, false, 1.5, 3.0), o, &m),
            MapResult::kFix);
  EXPECT_EQ(m.status, navsat::kStatusFix);
  EXPECT_EQ(Estimator(m), EstimatorSees::kSingle);
}

TEST(UbloxMapping, NoFixCasesAndRejectedValues) {
  const MappingOptions o;
  NavSatFixFields m;
  for (FixType t : {FixType::kNoFix, FixType::kDeadReckoningOnly, FixType::k2d, FixType::kTimeOnly}) {
    EXPECT_EQ(ToNavSatFix(Fix(t, CarrierSolution::kNone, false, 1.0, 1.0), o, &m), MapResult::kNoFix);
    EXPECT_EQ(m.status, navsat::kStatusNoFix);
    EXPECT_EQ(m.covariance_type, navsat::kCovarianceUnknown);
    EXPECT_EQ(Estimator(m), EstimatorSees::kNoFix);
  }
  GnssFix f = Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.01, 0.02);
  f.gnss_fix_ok = false;
  EXPECT_EQ(ToNavSatFix(f, o, &m), MapResult::kNoFix);
  f = Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.01, 0.02);
  f.position_valid = false;  // invalidLlh
  EXPECT_EQ(ToNavSatFix(f, o, &m), MapResult::kNoFix);
  EXPECT_EQ(m.latitude_deg, 0.0);

  std::string why;
  EXPECT_EQ(ToNavSatFix(Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.0, 0.02), o, &m, &why), MapResult::kRejected);
  EXPECT_NE(why.find("hAcc"), std::string::npos);
  f = Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.01, 0.02);
  f.latitude_deg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ToNavSatFix(f, o, &m, &why), MapResult::kRejected);
  f = Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.01, std::numeric_limits<double>::infinity());
  EXPECT_EQ(ToNavSatFix(f, o, &m, &why), MapResult::kRejected);
  f = Fix(FixType::k3d, CarrierSolution::kFixed, true, 0.01, 0.02);
  f.longitude_deg = 181.0;
  EXPECT_EQ(ToNavSatFix(f, o, &m, &why), MapResult::kRejected);
}

TEST(UbloxStream, DecodesPairsAndCountsWhatItRejects) {
  UbxStream s(true, 50'000'000);
  NavPvt bad = SamplePvt();
  bad.fix_type = 9;
  Bytes stream = Cat({PvtFrame(100), HpFrame(100)});
  AppendFrame(bad, &stream);
  Ack ack;
  ack.acked_cls = 0x06;
  ack.acked_id = 0x8A;
  AppendFrame(ack, &stream);
  AppendFrame(0x0A, 0x04, nullptr, 0, &stream);  // MON-VER poll: some other message
  std::vector<GnssFix> fixes;
  std::vector<Ack> acks;
  s.Feed(stream.data(), stream.size(), 42, &fixes, &acks);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_EQ(fixes[0].stamp_ns, 42);
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0], ack);
  const StreamCounters c = s.counters();
  EXPECT_EQ(c.nav_pvt, 1u);
  EXPECT_EQ(c.nav_hpposllh, 1u);
  EXPECT_EQ(c.rejected_pvt, 1u);
  EXPECT_EQ(c.acks, 1u);
  EXPECT_EQ(c.other_frames, 1u);
  EXPECT_NE(s.last_rejection().find("fixType 9"), std::string::npos) << s.last_rejection();
}

}  // namespace
}  // namespace magpie::ublox
