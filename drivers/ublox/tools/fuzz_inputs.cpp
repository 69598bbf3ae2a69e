#include "fuzz_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <sstream>

namespace magpie::ublox::fuzz {
namespace {

uint64_t SplitMix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : g_(seed) {}
  uint64_t U(uint64_t n) { return n == 0 ? 0 : g_() % n; }  // [0, n)
  int64_t In(int64_t lo, int64_t hi) { return lo + static_cast<int64_t>(U(static_cast<uint64_t>(hi - lo + 1))); }
  bool P(double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(g_) < p; }
  uint8_t Byte() { return static_cast<uint8_t>(g_()); }
  template <class T>
  T Any() {
    return static_cast<T>(g_());
  }

 private:
  std::mt19937_64 g_;
};

NavPvt RandomPvt(Rng& r, uint32_t itow, bool sane) {
  NavPvt m;
  if (!sane) {
    m.itow_ms = r.Any<uint32_t>();
    m.fix_type = r.Byte();
    m.flags = r.Byte();
    m.lat_1e7deg = r.Any<int32_t>();
    m.lon_1e7deg = r.Any<int32_t>();
    m.height_mm = r.Any<int32_t>();
    m.h_acc_mm = r.Any<uint32_t>();
    m.v_acc_mm = r.Any<uint32_t>();
    m.flags3 = r.Any<uint16_t>();
    m.num_sv = r.Byte();
    return m;
  }
  m.itow_ms = itow;
  m.year = 2025;
  m.month = 6;
  m.day = 1;
  m.valid = 0x07;
  const uint64_t mode = r.U(10);
  m.fix_type = mode == 0 ? static_cast<uint8_t>(r.U(6)) : 3;
  m.flags = static_cast<uint8_t>((r.P(0.9) ? NavPvt::kGnssFixOk : 0) | (r.P(0.5) ? NavPvt::kDiffSoln : 0) |
                                 (r.U(3) << NavPvt::kCarrSolnShift));
  m.num_sv = static_cast<uint8_t>(r.U(40));
  // Mostly plausible, sometimes at or beyond the edges.
  m.lat_1e7deg = static_cast<int32_t>(r.P(0.05) ? r.In(-950'000'000, 950'000'000) : r.In(-900'000'000, 900'000'000));
  m.lon_1e7deg = static_cast<int32_t>(r.P(0.05) ? r.In(-1'900'000'000, 1'900'000'000)
                                                 : r.In(-1'800'000'000, 1'800'000'000));
  m.height_mm = static_cast<int32_t>(r.P(0.05) ? r.Any<int32_t>() : r.In(-500'000, 9'000'000));
  m.hmsl_mm = m.height_mm;
  m.h_acc_mm = r.P(0.05) ? (r.P(0.5) ? 0u : std::numeric_limits<uint32_t>::max()) : static_cast<uint32_t>(r.In(5, 50'000));
  m.v_acc_mm = r.P(0.05) ? (r.P(0.5) ? 0u : std::numeric_limits<uint32_t>::max()) : static_cast<uint32_t>(r.In(5, 80'000));
  m.flags3 = r.P(0.05) ? NavPvt::kInvalidLlh : 0;
  m.p_dop_001 = static_cast<uint16_t>(r.In(50, 400));
  return m;
}

NavHpposllh RandomHp(Rng& r, const NavPvt& pvt, bool sane) {
  NavHpposllh m;
  if (!sane) {
    m.version = r.P(0.5) ? 0 : r.Byte();
    m.flags = r.Byte();
    m.itow_ms = r.Any<uint32_t>();
    m.lat_1e7deg = r.Any<int32_t>();
    m.lon_1e7deg = r.Any<int32_t>();
    m.height_mm = r.Any<int32_t>();
    m.lat_hp_1e9deg = r.Any<int8_t>();
    m.lon_hp_1e9deg = r.Any<int8_t>();
    m.height_hp_01mm = r.Any<int8_t>();
    m.hmsl_hp_01mm = r.Any<int8_t>();
    m.h_acc_01mm = r.Any<uint32_t>();
    m.v_acc_01mm = r.Any<uint32_t>();
    return m;
  }
  m.itow_ms = r.P(0.95) ? pvt.itow_ms : pvt.itow_ms + 100;
  m.flags = r.P(0.05) ? NavHpposllh::kInvalidLlh : 0;
  m.lat_1e7deg = pvt.lat_1e7deg;
  m.lon_1e7deg = pvt.lon_1e7deg;
  m.height_mm = pvt.height_mm;
  m.hmsl_mm = pvt.hmsl_mm;
  m.lat_hp_1e9deg = static_cast<int8_t>(r.P(0.03) ? r.Any<int8_t>() : r.In(-99, 99));
  m.lon_hp_1e9deg = static_cast<int8_t>(r.P(0.03) ? r.Any<int8_t>() : r.In(-99, 99));
  m.height_hp_01mm = static_cast<int8_t>(r.P(0.03) ? r.Any<int8_t>() : r.In(-9, 9));
  m.hmsl_hp_01mm = static_cast<int8_t>(r.In(-9, 9));
  m.h_acc_01mm = pvt.h_acc_mm > 400'000'000u ? pvt.h_acc_mm : pvt.h_acc_mm * 10;
  m.v_acc_01mm = pvt.v_acc_mm > 400'000'000u ? pvt.v_acc_mm : pvt.v_acc_mm * 10;
  return m;
}

std::vector<uint8_t> Nmea(Rng& r) {
  std::string s = "$GNGGA," + std::to_string(r.U(240000)) + ".00,4724." + std::to_string(r.U(100000)) +
                  ",N,00832." + std::to_string(r.U(100000)) + ",E,4,12,0.6,480.2,M,47.4,M,1.0,0000";
  uint8_t x = 0;
  for (size_t i = 1; i < s.size(); ++i) x = static_cast<uint8_t>(x ^ static_cast<uint8_t>(s[i]));
  char tail[8];
  std::snprintf(tail, sizeof(tail), "*%02X\r\n", x);
  s += tail;
  return {s.begin(), s.end()};
}

std::vector<size_t> Chunks(Rng& r, size_t n) {
  std::vector<size_t> c;
  const uint64_t style = r.U(4);
  if (style == 0 || n == 0) {  // all at once
    c.push_back(n);
    return c;
  }
  const size_t max_chunk = style == 1 ? 1 : style == 2 ? 16 : 256;
  for (size_t done = 0; done < n;) {
    const size_t k = std::min(n - done, static_cast<size_t>(1 + r.U(max_chunk)));
    c.push_back(k);
    done += k;
  }
  return c;
}

// Appends one UBX frame, mutated or not; records it as expected when it stays intact.
void AddFrame(Rng& r, const std::vector<uint8_t>& frame, bool required, Input* in) {
  const uint64_t pick = r.U(100);
  std::vector<uint8_t>& out = in->bytes;
  auto expect = [&] {
    in->expected_frames.push_back(frame);
    in->expected_required.push_back(required);
  };
  if (pick < 70) {  // intact
    out.insert(out.end(), frame.begin(), frame.end());
    expect();
  } else if (pick < 78) {  // 1..3 bytes changed anywhere (header, length, payload, checksum)
    std::vector<uint8_t> f = frame;
    while (f == frame) {
      const uint64_t k = 1 + r.U(3);
      for (uint64_t i = 0; i < k; ++i) f[r.U(f.size())] ^= static_cast<uint8_t>(1 + r.U(255));
    }
    out.insert(out.end(), f.begin(), f.end());
  } else if (pick < 86) {  // cut short (the next frame follows at once)
    out.insert(out.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(1 + r.U(frame.size() - 1)));
  } else if (pick < 94) {  // garbage (any bytes) before an intact frame
    const uint64_t k = 1 + r.U(40);
    for (uint64_t i = 0; i < k; ++i) out.push_back(r.P(0.1) ? kSync1 : r.Byte());
    out.insert(out.end(), frame.begin(), frame.end());
    expect();
  } else {  // a cut copy, then the frame (a retransmission)
    out.insert(out.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(1 + r.U(frame.size() - 1)));
    out.insert(out.end(), frame.begin(), frame.end());
    expect();
  }
}

bool Finite(const GnssFix& f) {
  return std::isfinite(f.latitude_deg) && std::isfinite(f.longitude_deg) && std::isfinite(f.height_m) &&
         std::isfinite(f.h_acc_m) && std::isfinite(f.v_acc_m);
}

void AddCounters(const StreamCounters& c, StreamCounters* sum) {
  ParserCounters& p = sum->parser;
  p.bytes += c.parser.bytes;
  p.frames += c.parser.frames;
  p.frame_bytes += c.parser.frame_bytes;
  p.discarded_bytes += c.parser.discarded_bytes;
  p.resyncs += c.parser.resyncs;
  p.checksum_errors += c.parser.checksum_errors;
  p.truncated_frames += c.parser.truncated_frames;
  p.oversize_frames += c.parser.oversize_frames;
  AssemblerCounters& a = sum->assembler;
  a.epochs += c.assembler.epochs;
  a.paired += c.assembler.paired;
  a.pvt_only += c.assembler.pvt_only;
  a.orphan_hppos += c.assembler.orphan_hppos;
  sum->nav_pvt += c.nav_pvt;
  sum->nav_hpposllh += c.nav_hpposllh;
  sum->acks += c.acks;
  sum->naks += c.naks;
  sum->other_frames += c.other_frames;
  sum->rejected_pvt += c.rejected_pvt;
  sum->rejected_hppos += c.rejected_hppos;
  sum->rejected_ack += c.rejected_ack;
}

}  // namespace

const char* ToString(Kind k) {
  switch (k) {
    case Kind::kRandomBytes: return "random bytes";
    case Kind::kMutatedStream: return "mutated streams";
    case Kind::kRandomPayloads: return "random payloads";
  }
  return "?";
}

Input MakeInput(uint64_t seed, uint64_t index) {
  Rng r(SplitMix(seed * 0x100000001B3ull ^ SplitMix(index)));
  Input in;
  in.kind = static_cast<Kind>(index % kKinds);
  in.high_precision = r.P(0.8);
  switch (in.kind) {
    case Kind::kRandomBytes: {
      const uint64_t n = r.U(601);
      in.bytes.resize(n);
      // Sometimes rich in sync bytes, so that false candidates are common.
      const double sync_share = r.P(0.5) ? 0.0 : 0.2;
      for (auto& b : in.bytes) {
        b = r.P(sync_share) ? (r.P(0.5) ? kSync1 : kSync2) : r.Byte();
      }
      break;
    }
    case Kind::kMutatedStream: {
      in.has_expectation = true;
      const uint64_t epochs = 1 + r.U(6);
      uint32_t itow = static_cast<uint32_t>(r.U(kMsPerWeek - 10'000));
      for (uint64_t e = 0; e < epochs; ++e, itow += 100) {
        const NavPvt pvt = RandomPvt(r, itow, true);
        std::vector<uint8_t> f;
        AppendFrame(pvt, &f);
        AddFrame(r, f, true, &in);
        if (r.P(0.9)) {
          f.clear();
          AppendFrame(RandomHp(r, pvt, true), &f);
          AddFrame(r, f, true, &in);
        }
        if (r.P(0.1)) {
          f.clear();
          Ack a;
          a.ack = r.P(0.8);
          a.acked_cls = Valset::kClass;
          a.acked_id = Valset::kId;
          AppendFrame(a, &f);
          AddFrame(r, f, true, &in);
        }
        if (r.P(0.1)) {  // some other UBX message (NAV-STATUS-sized, random payload)
          f.clear();
          std::vector<uint8_t> p(16);
          for (auto& b : p) b = r.Byte();
          AppendFrame(0x01, 0x03, p.data(), p.size(), &f);
          AddFrame(r, f, false, &in);
        }
        if (r.P(0.1)) {  // NMEA on the same port: not UBX, skipped as garbage
          const std::vector<uint8_t> s = Nmea(r);
          in.bytes.insert(in.bytes.end(), s.begin(), s.end());
        }
      }
      break;
    }
    case Kind::kRandomPayloads: {
      const uint64_t frames = 1 + r.U(8);
      uint32_t itow = static_cast<uint32_t>(r.U(kMsPerWeek));
      for (uint64_t i = 0; i < frames; ++i) {
        std::vector<uint8_t> payload;
        uint8_t cls = NavPvt::kClass, id = NavPvt::kId;
        const uint64_t which = r.U(3);
        const bool sane = r.P(0.5);
        const NavPvt pvt = RandomPvt(r, itow, sane);
        if (which == 0) {
          payload = EncodePayload(pvt);
        } else if (which == 1) {
          id = NavHpposllh::kId;
          payload = EncodePayload(RandomHp(r, pvt, sane));
        } else {
          cls = Ack::kClass;
          id = r.P(0.5) ? Ack::kIdAck : Ack::kIdNak;
          payload = {r.Byte(), r.Byte()};
        }
        if (r.P(0.15)) payload.resize(r.U(120), r.Byte());  // wrong length
        if (r.P(0.15)) {
          for (auto& b : payload) b = r.Byte();  // any bytes at all
        }
        AppendFrame(cls, id, payload.data(), payload.size(), &in.bytes);
        if (r.P(0.7)) itow += 100;
      }
      break;
    }
  }
  in.chunks = Chunks(r, in.bytes.size());
  return in;
}

bool Run(const Input& in, uint64_t index, Totals* t) {
  auto violation = [&](const std::string& what) {
    ++t->violations;
    if (t->first_violation.empty()) {
      t->first_violation = "input " + std::to_string(index) + " (" + ToString(in.kind) + "): " + what;
    }
    return false;
  };
  ++t->inputs;
  ++t->per_kind[static_cast<int>(in.kind)];
  t->bytes += in.bytes.size();

  // The frames themselves, from a parser of their own on the same chunks.
  UbxParser parser;
  std::vector<std::vector<uint8_t>> frames;
  UbxStream stream(in.high_precision, 50'000'000);
  std::vector<GnssFix> fixes;
  size_t pos = 0;
  int64_t now = 0;
  for (size_t c : in.chunks) {
    parser.Feed(in.bytes.data() + pos, c, [&](const FrameView& f) {
      std::vector<uint8_t> whole;
      AppendFrame(f.cls, f.id, f.payload, f.length, &whole);
      frames.push_back(std::move(whole));
    });
    now += 1'000'000;
    stream.Feed(in.bytes.data() + pos, c, now, &fixes);
    stream.Expire(now, &fixes);
    pos += c;
  }
  if (pos != in.bytes.size()) return violation("chunks do not add up to the input");

  const ParserCounters& p = parser.counters();
  if (p.bytes != p.frame_bytes + p.discarded_bytes + parser.pending()) {
    return violation("bytes " + std::to_string(p.bytes) + " != frame bytes " + std::to_string(p.frame_bytes) +
                     " + discarded " + std::to_string(p.discarded_bytes) + " + pending " +
                     std::to_string(parser.pending()));
  }
  if ((p.resyncs == 0) != (p.discarded_bytes == 0) || p.resyncs > p.discarded_bytes) {
    return violation("resyncs " + std::to_string(p.resyncs) + " inconsistent with discarded bytes " +
                     std::to_string(p.discarded_bytes));
  }
  if (p.broken() > p.discarded_bytes) return violation("more broken candidates than discarded bytes");
  if (p.resyncs > p.frames + 1) return violation("more resyncs than gaps between frames");
  if (p.frames != frames.size()) return violation("frame count differs from the frames delivered");
  if (parser.pending() > parser.max_payload() + kOverheadBytes) return violation("pending beyond one frame");

  stream.Expire(std::numeric_limits<int64_t>::max() / 2, &fixes);
  const StreamCounters s = stream.counters();
  if (s.parser.frames != p.frames || s.parser.discarded_bytes != p.discarded_bytes) {
    return violation("the stream's parser and a lone parser disagree");
  }
  if (s.parser.frames != s.nav_pvt + s.nav_hpposllh + s.acks + s.naks + s.other_frames + s.rejected()) {
    return violation("a valid frame neither decoded nor rejected");
  }
  if (s.assembler.epochs != s.nav_pvt || fixes.size() != s.assembler.epochs) {
    return violation("epochs " + std::to_string(s.assembler.epochs) + " / fixes " + std::to_string(fixes.size()) +
                     " != NAV-PVT " + std::to_string(s.nav_pvt));
  }
  if (in.high_precision &&
      s.assembler.paired + s.assembler.orphan_hppos + (stream.hp_waiting() ? 1 : 0) != s.nav_hpposllh) {
    return violation("NAV-HPPOSLLH neither paired, orphaned nor waiting");
  }
  if (in.high_precision ? s.assembler.paired + s.assembler.pvt_only != s.assembler.epochs
                        : s.assembler.paired + s.assembler.pvt_only != 0) {
    return violation("paired + NAV-PVT only != epochs");
  }
  AddCounters(s, &t->stream);

  MappingOptions options;
  options.float_min_sigma_m = static_cast<double>(index % 100) * 0.01;
  for (const GnssFix& f : fixes) {
    ++t->fixes;
    if (!Finite(f)) {
      ++t->non_finite;
      return violation("a fix with a non-finite value");
    }
    NavSatFixFields m;
    const MapResult r = ToNavSatFix(f, options, &m);
    bool finite = std::isfinite(m.latitude_deg) && std::isfinite(m.longitude_deg) && std::isfinite(m.altitude_m);
    for (double v : m.covariance) finite = finite && std::isfinite(v);
    if (!finite) {
      ++t->non_finite;
      return violation("a NavSatFix with a non-finite value");
    }
    if (m.status < navsat::kStatusNoFix || m.status > navsat::kStatusGbasFix) return violation("undefined status");
    switch (r) {
      case MapResult::kFix:
        ++t->mapped_fix;
        if (m.covariance_type != navsat::kCovarianceDiagonalKnown || !(m.covariance[0] > 0.0) ||
            !(m.covariance[4] > 0.0) || !(m.covariance[8] > 0.0) || m.status == navsat::kStatusNoFix ||
            std::fabs(m.latitude_deg) > 90.0 || std::fabs(m.longitude_deg) > 180.0) {
          return violation("a fix with a bad covariance, status or position");
        }
        if (f.carrier == CarrierSolution::kFloat && m.covariance[0] < options.float_min_sigma_m * options.float_min_sigma_m) {
          return violation("an RTK float fix below float_min_sigma_m");
        }
        break;
      case MapResult::kNoFix:
        ++t->mapped_no_fix;
        if (m.status != navsat::kStatusNoFix || m.covariance_type != navsat::kCovarianceUnknown) {
          return violation("a no-fix with a status or covariance type");
        }
        break;
      case MapResult::kRejected:
        ++t->mapped_rejected;
        break;
    }
  }

  if (in.has_expectation) {
    t->expected_frames += in.expected_frames.size();
    // The delivered frames are intact ones, in order; only optional ones may be missing.
    size_t k = 0;
    bool bogus = false;
    size_t missing_required = 0;
    for (const auto& f : frames) {
      size_t j = k;
      while (j < in.expected_frames.size() && f != in.expected_frames[j]) ++j;
      if (j == in.expected_frames.size()) {  // not an intact frame at all
        bogus = true;
        continue;
      }
      for (; k < j; ++k) missing_required += in.expected_required[k] ? 1 : 0;
      ++k;
      ++t->recovered_frames;
    }
    for (; k < in.expected_frames.size(); ++k) missing_required += in.expected_required[k] ? 1 : 0;
    if (bogus) {
      ++t->bogus_inputs;
    } else if (missing_required > 0) {
      return violation(std::to_string(missing_required) + " intact NAV-PVT / NAV-HPPOSLLH / ACK frames of " +
                       std::to_string(in.expected_frames.size()) + " expected not delivered");
    }
  }
  return true;
}

std::string Report(const Totals& t) {
  const ParserCounters& p = t.stream.parser;
  std::ostringstream os;
  os << "inputs " << t.inputs << " (" << ToString(Kind::kRandomBytes) << " " << t.per_kind[0] << ", "
     << ToString(Kind::kMutatedStream) << " " << t.per_kind[1] << ", " << ToString(Kind::kRandomPayloads) << " "
     << t.per_kind[2] << "), " << t.bytes << " bytes\n"
     << "parser: frames " << p.frames << ", discarded bytes " << p.discarded_bytes << ", resyncs " << p.resyncs
     << ", checksum errors " << p.checksum_errors << ", truncated " << p.truncated_frames << ", oversize "
     << p.oversize_frames << "\n"
     << "decoders: NAV-PVT " << t.stream.nav_pvt << " (rejected " << t.stream.rejected_pvt << "), NAV-HPPOSLLH "
     << t.stream.nav_hpposllh << " (rejected " << t.stream.rejected_hppos << "), ACK " << t.stream.acks << ", NAK "
     << t.stream.naks << " (rejected " << t.stream.rejected_ack << "), other " << t.stream.other_frames << "\n"
     << "epochs: " << t.fixes << " (paired " << t.stream.assembler.paired << ", NAV-PVT only "
     << t.stream.assembler.pvt_only << ", orphan NAV-HPPOSLLH " << t.stream.assembler.orphan_hppos
     << "); mapped: fix " << t.mapped_fix << ", no fix " << t.mapped_no_fix << ", rejected " << t.mapped_rejected
     << "\n"
     << "mutated streams: intact frames " << t.expected_frames << ", recovered " << t.recovered_frames
     << ", inputs where a broken frame passed the checksum " << t.bogus_inputs << "\n"
     << "non-finite values " << t.non_finite << ", violations " << t.violations;
  if (!t.first_violation.empty()) os << "\nfirst violation: " << t.first_violation;
  return os.str();
}

}  // namespace magpie::ublox::fuzz
