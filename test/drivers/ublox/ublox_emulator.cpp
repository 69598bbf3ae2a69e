#include "ublox_emulator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/eventfd.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace magpie::ublox::testing {
namespace {

constexpr double kEarthRadiusM = 6378137.0;
constexpr double kPi = 3.14159265358979323846;

bool HasSyncInside(const std::vector<uint8_t>& frame) {
  for (size_t p = 2; p + 1 < frame.size(); ++p) {
    if (frame[p] == kSync1 && frame[p + 1] == kSync2) return true;
  }
  return false;
}

// Splits a value in 1e-9 (or 0.1 mm) units into the standard part and the high-precision
// remainder, as the receiver does (remainder with the value's sign, |remainder| < divisor).
void Split(int64_t fine, int64_t divisor, int32_t* coarse, int8_t* rest) {
  *coarse = static_cast<int32_t>(fine / divisor);
  *rest = static_cast<int8_t>(fine % divisor);
}

}  // namespace

const char* ToString(RtkMode m) {
  switch (m) {
    case RtkMode::kNoFix: return "no fix";
    case RtkMode::kSingle: return "single";
    case RtkMode::kFloat: return "RTK float";
    case RtkMode::kFixed: return "RTK fixed";
  }
  return "?";
}

ModeAccuracy AccuracyOf(RtkMode m) {
  switch (m) {
    case RtkMode::kNoFix: return {4'294'967u, 3'750'000u};
    case RtkMode::kSingle: return {1500, 3000};
    case RtkMode::kFloat: return {250, 500};
    case RtkMode::kFixed: return {14, 21};
  }
  return {0, 0};
}

UbloxEmulator::UbloxEmulator(EmulatorOptions options) : options_(std::move(options)) {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
    throw std::runtime_error(std::string("posix_openpt/grantpt/unlockpt: ") + std::strerror(errno));
  }
  char name[128];
  if (::ptsname_r(master_, name, sizeof(name)) != 0) {
    throw std::runtime_error(std::string("ptsname: ") + std::strerror(errno));
  }
  device_ = name;
  slave_keep_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave_keep_ < 0) throw std::runtime_error("open " + device_ + ": " + std::strerror(errno));
  termios t{};
  ::tcgetattr(slave_keep_, &t);
  ::cfmakeraw(&t);  // no echo, no CR/LF translation, from the first byte on
  ::tcsetattr(slave_keep_, TCSANOW, &t);
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  wake_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  reader_ = std::thread([this] { ReadLoop(); });
}

UbloxEmulator::~UbloxEmulator() {
  stop_.store(true);
  const uint64_t one = 1;
  if (::write(wake_, &one, sizeof(one)) < 0) {
  }
  cv_.notify_all();
  if (streamer_.joinable()) streamer_.join();
  if (reader_.joinable()) reader_.join();
  if (master_ >= 0) ::close(master_);
  if (slave_keep_ >= 0) ::close(slave_keep_);
  ::close(wake_);
}

void UbloxEmulator::Close() {
  stop_.store(true);
  const uint64_t one = 1;
  if (::write(wake_, &one, sizeof(one)) < 0) {
  }
  cv_.notify_all();
  if (streamer_.joinable()) streamer_.join();
  if (reader_.joinable()) reader_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (slave_keep_ >= 0) ::close(slave_keep_);
  slave_keep_ = -1;
  if (master_ >= 0) ::close(master_);
  master_ = -1;
}

RtkMode UbloxEmulator::ModeOf(int index) const {
  RtkMode m = RtkMode::kFixed;
  for (const auto& [from, mode] : options_.script) {
    if (index >= from) m = mode;
  }
  return m;
}

void UbloxEmulator::MakeEpoch(int index, NavPvt* pvt, NavHpposllh* hppos) const {
  const double t = index / options_.rate_hz;
  const double w = 2.0 * kPi / 20.0;  // one turn in 20 s
  const double east = options_.radius_m * std::cos(w * t);
  const double north = options_.radius_m * std::sin(w * t);
  const double lat = options_.origin_lat_deg + north / kEarthRadiusM * 180.0 / kPi;
  const double lon = options_.origin_lon_deg +
                     east / (kEarthRadiusM * std::cos(options_.origin_lat_deg * kPi / 180.0)) * 180.0 / kPi;
  const double height = options_.origin_height_m + options_.altitude_m;
  const RtkMode mode = ModeOf(index);
  const ModeAccuracy acc = AccuracyOf(mode);
  const uint8_t carr = mode == RtkMode::kFloat ? 1 : mode == RtkMode::kFixed ? 2 : 0;

  NavHpposllh h;
  h.itow_ms = options_.first_itow_ms + static_cast<uint32_t>(std::lround(index * 1000.0 / options_.rate_hz));
  h.h_acc_01mm = acc.h_acc_mm * 10 + 3;
  h.v_acc_01mm = acc.v_acc_mm * 10 + 7;
  h.flags = mode == RtkMode::kNoFix ? NavHpposllh::kInvalidLlh : 0;

  NavPvt m;
  m.itow_ms = h.itow_ms;
  m.year = 2025;
  m.month = 3;
  m.day = 14;
  m.hour = static_cast<uint8_t>((h.itow_ms / 3'600'000) % 24);
  m.min = static_cast<uint8_t>((h.itow_ms / 60'000) % 60);
  m.sec = static_cast<uint8_t>((h.itow_ms / 1000) % 60);
  m.valid = 0x37;
  m.t_acc_ns = 20;
  m.fix_type = mode == RtkMode::kNoFix ? 0 : 3;
  m.flags = static_cast<uint8_t>((mode == RtkMode::kNoFix ? 0 : NavPvt::kGnssFixOk) |
                                 (carr != 0 ? NavPvt::kDiffSoln : 0) | (carr << NavPvt::kCarrSolnShift));
  m.flags2 = 0xE0;
  m.num_sv = mode == RtkMode::kNoFix ? 2 : 18;
  m.h_acc_mm = acc.h_acc_mm;
  m.v_acc_mm = acc.v_acc_mm;
  m.vel_n_mmps = 1571;
  m.vel_e_mmps = -300;
  m.g_speed_mmps = 1600;
  m.head_mot_1e5deg = 9'000'000;
  m.s_acc_mmps = 40;
  m.head_acc_1e5deg = 150'000;
  m.p_dop_001 = 120;
  m.flags3 = static_cast<uint16_t>((mode == RtkMode::kNoFix ? NavPvt::kInvalidLlh : 0) | (carr != 0 ? 2 << 1 : 0));

  int64_t lat_1e9 = std::llround(lat * 1e9);
  const int64_t lon_1e9 = std::llround(lon * 1e9);
  const int64_t height_01mm = std::llround(height * 1e4);
  // A frame with a sync word inside would make the expected error counts ambiguous (its
  // corrupted copy would count as truncated): nudge the latitude by 1e-9 deg until neither has.
  for (int nudge = 0; nudge < 1000; ++nudge, ++lat_1e9) {
    Split(lat_1e9, 100, &h.lat_1e7deg, &h.lat_hp_1e9deg);
    Split(lon_1e9, 100, &h.lon_1e7deg, &h.lon_hp_1e9deg);
    Split(height_01mm, 10, &h.height_mm, &h.height_hp_01mm);
    Split(height_01mm - 400'000, 10, &h.hmsl_mm, &h.hmsl_hp_01mm);  // geoid 40 m below
    // NAV-PVT: the same position rounded to 1e-7 deg / mm.
    m.lat_1e7deg = static_cast<int32_t>(std::llround(static_cast<double>(lat_1e9) / 100.0));
    m.lon_1e7deg = static_cast<int32_t>(std::llround(static_cast<double>(lon_1e9) / 100.0));
    m.height_mm = static_cast<int32_t>(std::llround(static_cast<double>(height_01mm) / 10.0));
    m.hmsl_mm = m.height_mm - 40'000;
    if (!HasSyncInside(Frame(h)) && !HasSyncInside(Frame(m))) break;
  }
  *pvt = m;
  *hppos = h;
}

NavPvt UbloxEmulator::Pvt(int index) const {
  NavPvt m;
  NavHpposllh h;
  MakeEpoch(index, &m, &h);
  return m;
}

NavHpposllh UbloxEmulator::Hppos(int index) const {
  NavPvt m;
  NavHpposllh h;
  MakeEpoch(index, &m, &h);
  return h;
}

double UbloxEmulator::LatitudeDeg(int index) const {
  const NavHpposllh h = Hppos(index);
  return (static_cast<int64_t>(h.lat_1e7deg) * 100 + h.lat_hp_1e9deg) * 1e-9;
}
double UbloxEmulator::LongitudeDeg(int index) const {
  const NavHpposllh h = Hppos(index);
  return (static_cast<int64_t>(h.lon_1e7deg) * 100 + h.lon_hp_1e9deg) * 1e-9;
}
double UbloxEmulator::HeightM(int index) const {
  const NavHpposllh h = Hppos(index);
  return (static_cast<int64_t>(h.height_mm) * 10 + h.height_hp_01mm) * 1e-4;
}

std::vector<uint8_t> UbloxEmulator::Frame(const NavPvt& m) const {
  std::vector<uint8_t> f;
  AppendFrame(m, &f);
  return f;
}
std::vector<uint8_t> UbloxEmulator::Frame(const NavHpposllh& m) const {
  std::vector<uint8_t> f;
  AppendFrame(m, &f);
  return f;
}

std::vector<uint8_t> UbloxEmulator::EpochBytes(int index) const {
  std::vector<uint8_t> out = Frame(Pvt(index));
  if (options_.high_precision) {
    const std::vector<uint8_t> hp = Frame(Hppos(index));
    out.insert(out.end(), hp.begin(), hp.end());
  }
  return out;
}

void UbloxEmulator::Write(const std::vector<uint8_t>& bytes) {
  size_t done = 0;
  while (done < bytes.size() && master_ >= 0) {
    const ssize_t w = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (w > 0) {
      done += static_cast<size_t>(w);
    } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
      break;
    } else {
      pollfd p{master_, POLLOUT, 0};
      ::poll(&p, 1, 100);
    }
  }
  counters_.bytes += done;
}

void UbloxEmulator::SendRaw(const std::vector<uint8_t>& bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  Write(bytes);
}

void UbloxEmulator::SendEpoch(int index, Injection injection) {
  std::vector<uint8_t> pvt = Frame(Pvt(index));
  std::vector<uint8_t> hp = options_.high_precision ? Frame(Hppos(index)) : std::vector<uint8_t>();
  // A payload byte changed so that no sync word appears: a checksum error, nothing else.
  auto corrupt = [](std::vector<uint8_t>* f) {
    for (size_t pos = 10;; ++pos) {
      std::vector<uint8_t> g = *f;
      g[pos] ^= 0x01;
      if (!HasSyncInside(g)) {
        *f = g;
        return;
      }
    }
  };
  std::lock_guard<std::mutex> lock(mutex_);
  EmulatorCounters& c = counters_;
  std::vector<uint8_t> out;
  switch (injection.kind) {
    case Injection::kNone:
      break;
    case Injection::kCorruptPvt:
      corrupt(&pvt);
      ++c.checksum_errors;
      c.discarded_bytes += pvt.size();
      ++c.resyncs;
      ++c.lost_pvt;
      break;
    case Injection::kCorruptHppos:
      if (hp.empty()) break;
      corrupt(&hp);
      ++c.checksum_errors;
      c.discarded_bytes += hp.size();
      ++c.resyncs;
      ++c.lost_hppos;
      break;
    case Injection::kTruncatePvt:
      pvt.resize(50);  // header intact: a trusted candidate, superseded by NAV-HPPOSLLH
      ++c.truncated_frames;
      c.discarded_bytes += pvt.size();
      ++c.resyncs;
      ++c.lost_pvt;
      break;
    case Injection::kGarbage:
      for (int i = 0; i < injection.garbage_bytes; ++i) {
        out.push_back(static_cast<uint8_t>(i % 2 == 0 ? 0x24 : (0x30 + i % 10)));  // "$0$2..."
      }
      if (injection.garbage_bytes > 0) ++c.resyncs;
      c.discarded_bytes += static_cast<uint64_t>(injection.garbage_bytes);
      break;
  }
  out.insert(out.end(), pvt.begin(), pvt.end());
  out.insert(out.end(), hp.begin(), hp.end());
  Write(out);
  ++c.epochs;
}

void UbloxEmulator::StartStream(int first, int count, std::map<int, Injection> injections) {
  if (streamer_.joinable()) streamer_.join();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stream_done_ = false;
  }
  streamer_ = std::thread([this, first, count, inj = std::move(injections)] { StreamLoop(first, count, inj); });
}

void UbloxEmulator::StreamLoop(int first, int count, std::map<int, Injection> injections) {
  const auto period = std::chrono::duration<double>(1.0 / options_.rate_hz);
  auto next = std::chrono::steady_clock::now();
  for (int i = first; i < first + count && !stop_.load(); ++i) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // The pace of a receiver: the emulator's own clock, not a wait for the driver.
      cv_.wait_until(lock, next, [this] { return stop_.load(); });
    }
    auto it = injections.find(i);
    SendEpoch(i, it == injections.end() ? Injection{} : it->second);
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  stream_done_ = true;
  cv_.notify_all();
}

bool UbloxEmulator::WaitStreamDone(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] { return stream_done_; });
}

bool UbloxEmulator::WaitValsets(uint64_t n, double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return counters_.valsets >= n; });
}

EmulatorCounters UbloxEmulator::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

void UbloxEmulator::ReadLoop() {
  UbxParser parser(UbxParser::kDefaultMaxPayload, {});
  std::vector<uint8_t> buf(4096);
  while (!stop_.load()) {
    pollfd p[2] = {{master_, POLLIN, 0}, {wake_, POLLIN, 0}};
    if (::poll(p, 2, 1000) <= 0) continue;
    if ((p[1].revents & POLLIN) != 0) break;
    if ((p[0].revents & POLLIN) == 0) continue;
    const ssize_t n = ::read(master_, buf.data(), buf.size());
    if (n <= 0) continue;
    parser.Feed(buf.data(), static_cast<size_t>(n), [this](const FrameView& f) {
      Valset v;
      if (Decode(f, &v) != DecodeStatus::kOk) return;
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.valsets;
      counters_.last_valset = v;
      cv_.notify_all();
      if (!options_.answer_valset) return;
      Ack a;
      a.ack = !options_.nak;
      a.acked_cls = Valset::kClass;
      a.acked_id = Valset::kId;
      std::vector<uint8_t> out;
      AppendFrame(a, &out);
      Write(out);
      ++(a.ack ? counters_.acks : counters_.naks);
    });
  }
}

}  // namespace magpie::ublox::testing
