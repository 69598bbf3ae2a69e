#include "magpie/ublox/ublox_gnss_component.hpp"

#include <poll.h>
#include <pthread.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/msg_convert.hpp"

namespace magpie::ublox {
namespace {

using runtime::CallbackReturn;
namespace status = sensor_msgs::msg::NavSatStatus_Constants;
namespace fixc = sensor_msgs::msg::NavSatFix_Constants;

// The pure library's copies of the IDL constants (it includes no generated header).
static_assert(navsat::kStatusNoFix == status::STATUS_NO_FIX);
static_assert(navsat::kStatusFix == status::STATUS_FIX);
static_assert(navsat::kStatusSbasFix == status::STATUS_SBAS_FIX);
static_assert(navsat::kStatusGbasFix == status::STATUS_GBAS_FIX);
static_assert(navsat::kServiceGps == status::SERVICE_GPS);
static_assert(navsat::kCovarianceUnknown == fixc::COVARIANCE_TYPE_UNKNOWN);
static_assert(navsat::kCovarianceDiagonalKnown == fixc::COVARIANCE_TYPE_DIAGONAL_KNOWN);

const char* ModeName(const NavSatFixFields& f, const GnssFix& fix) {
  if (f.status == navsat::kStatusNoFix) return "no fix";
  if (fix.carrier == CarrierSolution::kFixed) return "RTK fixed";
  if (fix.carrier == CarrierSolution::kFloat) return "RTK float";
  if (f.status == navsat::kStatusSbasFix) return "differential (SBAS/DGNSS)";
  return "single point";
}

// NAV-HPPOSLLH is 44 bytes of 10 bits on the wire after NAV-PVT's last byte.
double AutoEpochTimeout(int64_t baud, double rate_hz) {
  const double wire_s = 44.0 * 10.0 / static_cast<double>(baud);
  return std::min(2.0 * wire_s + 0.01, 0.5 / rate_hz);
}

int64_t SteadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

UbloxGnssComponent::~UbloxGnssComponent() {
  StopReader();
  Unregister();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

UbloxGnssCounters UbloxGnssComponent::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

void UbloxGnssComponent::DeclareParameters() {
  UbloxGnssOptions o;
  o.device = DeclareParameter<std::string>(
      "device", o.device,
      {"serial device of the receiver (USB: /dev/ttyACM0; UART: /dev/ttyAMA0, /dev/ttyS0, "
       "/dev/ttyUSB0)",
       "", {}, {}, {}});
  if (o.device.empty()) {
    throw runtime::ParameterError("device: expected the receiver's serial device, e.g. /dev/ttyACM0, got ''");
  }
  o.baud_rate = DeclareParameter<int64_t>(
      "baud_rate", o.baud_rate,
      {"baud rate of the receiver's UART (ignored by USB CDC-ACM devices)", "Bd", 4800.0, 921600.0, {}});
  if (!BaudSupported(o.baud_rate)) {
    throw runtime::ParameterError("baud_rate: expected one of " + std::string(SupportedBauds()) +
                                  " Bd, got " + std::to_string(o.baud_rate));
  }
  const std::string port = DeclareParameter<std::string>(
      "receiver_port", "uart1",
      {"the receiver's port the device is wired to, whose output is configured", "", {}, {},
       {"uart1", "uart2", "usb"}});
  o.receiver_port = port == "usb" ? ReceiverPort::kUsb : port == "uart2" ? ReceiverPort::kUart2 : ReceiverPort::kUart1;
  o.rate_hz = DeclareParameter<double>(
      "rate_hz", o.rate_hz,
      {"navigation rate set on the receiver (CFG-RATE-MEAS = 1000 / rate_hz ms)", "Hz", 0.5, 25.0, {}});
  o.high_precision = DeclareParameter<bool>(
      "high_precision", o.high_precision,
      {"configure and use NAV-HPPOSLLH (1e-9 deg, 0.1 mm) with NAV-PVT; false: NAV-PVT only", "", {}, {}, {}});
  o.configure_receiver = DeclareParameter<bool>(
      "configure_receiver", o.configure_receiver,
      {"send CFG-VALSET (rates, outputs) at configure and after a reconnect and wait for its ACK; "
       "false: use the receiver's saved configuration",
       "", {}, {}, {}});
  o.disable_nmea = DeclareParameter<bool>(
      "disable_nmea", o.disable_nmea,
      {"turn NMEA output off on receiver_port (less traffic on the link)", "", {}, {}, {}});
  o.ack_timeout_s = DeclareParameter<double>(
      "ack_timeout_s", o.ack_timeout_s,
      {"wait this long for the ACK of CFG-VALSET, per attempt", "s", 0.05, 10.0, {}});
  o.config_attempts = DeclareParameter<int>(
      "config_attempts", o.config_attempts, {"CFG-VALSET attempts before configure fails", "", 1, 10, {}});
  o.epoch_timeout_s = DeclareParameter<double>(
      "epoch_timeout_s", 0.0,
      {"a NAV-PVT waits this long for the NAV-HPPOSLLH of its epoch, then is published alone; 0: "
       "twice NAV-HPPOSLLH's time on the wire at baud_rate + 10 ms, at most half an epoch",
       "s", 0.0, 1.0, {}});
  if (o.epoch_timeout_s == 0.0) o.epoch_timeout_s = AutoEpochTimeout(o.baud_rate, o.rate_hz);
  o.receiver_latency_s = DeclareParameter<double>(
      "receiver_latency_s", o.receiver_latency_s,
      {"subtracted from the arrival time to stamp a fix (0: stamp = arrival)", "s", 0.0, 1.0, {}});
  o.reopen_interval_s = DeclareParameter<double>(
      "reopen_interval_s", o.reopen_interval_s,
      {"after a device failure, try to reopen it this often", "s", 0.05, 60.0, {}});
  o.publish_no_fix = DeclareParameter<bool>(
      "publish_no_fix", o.publish_no_fix,
      {"also publish epochs without a fix (status NO_FIX, covariance unknown); false: nothing, as "
       "the simulator during an outage",
       "", {}, {}, {}});
  o.mapping.float_min_sigma_m = DeclareParameter<double>(
      "float_min_sigma_m", o.mapping.float_min_sigma_m,
      {"RTK float fixes report at least this horizontal sigma (above state_estimation's "
       "rtk_float_sigma_m, so float is never taken for fixed)",
       "m", 0.0, 10.0, {}});
  options_ = o;
}

bool UbloxGnssComponent::ConfigureReceiver(int wake_fd, std::string* error) {
  const uint16_t period_ms = static_cast<uint16_t>(std::lround(1000.0 / options_.rate_hz));
  std::vector<uint8_t> frame;
  AppendFrame(RateConfiguration(options_.receiver_port, period_ms, options_.high_precision,
                                options_.disable_nmea),
              &frame);
  const int timeout_ms = static_cast<int>(std::lround(options_.ack_timeout_s * 1000.0));
  std::vector<uint8_t> buf(4096);
  std::vector<GnssFix> ignored;
  std::vector<Ack> acks;
  // A stream of its own: what arrives before activation is not counted as the driver's output.
  UbxStream stream(false, 0);
  uint64_t bytes = 0;
  for (int attempt = 1; attempt <= options_.config_attempts; ++attempt) {
    port_.FlushInput();
    if (!port_.WriteAll(frame.data(), frame.size(), timeout_ms, error)) return false;
    const int64_t deadline = SteadyMs() + timeout_ms;
    for (int64_t left = timeout_ms; left > 0; left = deadline - SteadyMs()) {
      size_t n = 0;
      std::string e;
      const auto r = port_.Read(buf.data(), buf.size(), &n, static_cast<int>(left), wake_fd, &e);
      if (r == SerialPort::ReadResult::kError) {
        *error = e;
        return false;
      }
      if (r == SerialPort::ReadResult::kWoken) {
        *error = "stopped while configuring the receiver";
        return false;
      }
      if (r != SerialPort::ReadResult::kData) continue;
      bytes += n;
      acks.clear();
      stream.Feed(buf.data(), n, NowNs(), &ignored, &acks);
      ignored.clear();
      for (const Ack& a : acks) {
        if (a.acked_cls != Valset::kClass || a.acked_id != Valset::kId) continue;
        if (a.ack) return true;
        *error = "receiver on '" + options_.device +
                 "' rejected CFG-VALSET (ACK-NAK): the configuration keys need UBX protocol 27+ "
                 "(u-blox F9 or later); for an older or preconfigured receiver set "
                 "configure_receiver: false";
        return false;
      }
    }
  }
  const StreamCounters c = stream.counters();
  std::ostringstream os;
  os << "no ACK for CFG-VALSET from '" << options_.device << "' in " << options_.config_attempts
     << " attempt(s) of " << options_.ack_timeout_s << " s at " << options_.baud_rate << " Bd (received "
     << bytes << " bytes, " << c.parser.frames << " valid UBX frames";
  if (bytes > 0 && c.parser.frames == 0) os << ": wrong baud_rate?";
  os << "); check baud_rate, receiver_port (" << ToString(options_.receiver_port)
     << ") and the wiring (receiver TX to host RX)";
  *error = os.str();
  return false;
}

bool UbloxGnssComponent::OpenDevice(int wake_fd, std::string* error) {
  std::string e;
  if (!port_.Open(options_.device, options_.baud_rate, &e)) {
    *error = "device: " + e + " (expected the receiver's serial device, e.g. /dev/ttyACM0)";
    return false;
  }
  if (options_.configure_receiver && !ConfigureReceiver(wake_fd, error)) {
    port_.Close();
    return false;
  }
  return true;
}

CallbackReturn UbloxGnssComponent::OnConfigure() {
  DeclareParameters();
  frame_id_ = agent_id() + "/gnss";
  if (options_.device.find("ttyACM") != std::string::npos && options_.receiver_port != ReceiverPort::kUsb) {
    log().Warn() << "device " << options_.device << " looks like the receiver's USB port but "
                 << "receiver_port is " << ToString(options_.receiver_port)
                 << ": its USB output is configured with receiver_port: usb";
  }
  std::string error;
  if (!OpenDevice(-1, &error)) throw std::runtime_error(error);
  if (wake_fd_ < 0) wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    port_.Close();
    throw std::runtime_error("cannot create an eventfd for the reader thread");
  }
  fix_pub_ = CreatePublisher<sensor_msgs::msg::NavSatFix>(AgentTopic("gnss/fix"), "sensor");
  message_ = sensor_msgs::msg::NavSatFix();
  message_.header().frame_id(frame_id_);
  context().executor().AddWaitable(&outbox_);
  registered_ = true;
  log().Info() << "receiver on " << options_.device << " (" << options_.baud_rate << " Bd, "
               << ToString(options_.receiver_port) << ")"
               << (options_.configure_receiver ? " configured: " : " not configured (configure_receiver false): ")
               << options_.rate_hz << " Hz, NAV-PVT" << (options_.high_precision ? " + NAV-HPPOSLLH" : "");
  return CallbackReturn::kSuccess;
}

CallbackReturn UbloxGnssComponent::OnActivate() {
  // What the kernel buffered since configure would be stamped now: drop it.
  port_.FlushInput();
  stream_ = std::make_unique<UbxStream>(options_.high_precision, runtime::SToNs(options_.epoch_timeout_s));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.clear();
    counters_ = UbloxGnssCounters();
  }
  logged_ = StreamCounters();
  last_problem_log_ns_ = NowNs();
  uint64_t drain = 0;
  while (::read(wake_fd_, &drain, sizeof(drain)) > 0) {
  }
  stop_.store(false);
  running_.store(true);
  reader_ = std::thread([this] { ReaderLoop(); });
  pthread_setname_np(reader_.native_handle(), "ublox_gnss");  // as ps / top show it
  return CallbackReturn::kSuccess;
}

CallbackReturn UbloxGnssComponent::OnDeactivate() {
  running_.store(false);
  StopReader();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.clear();
  }
  log().Info() << CountersLine();
  return CallbackReturn::kSuccess;
}

CallbackReturn UbloxGnssComponent::OnCleanup() {
  Unregister();
  port_.Close();
  fix_pub_.reset();
  stream_.reset();
  return CallbackReturn::kSuccess;
}

void UbloxGnssComponent::StopReader() {
  if (!reader_.joinable()) return;
  stop_.store(true);
  const uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof(one)) < 0) {
    // The eventfd cannot be full here; the thread also checks stop_ at least every 200 ms.
  }
  reader_.join();
}

void UbloxGnssComponent::Unregister() {
  if (!registered_) return;
  context().executor().RemoveWaitable(&outbox_);
  registered_ = false;
}

void UbloxGnssComponent::ReaderLoop() {
  std::vector<uint8_t> buf(4096);
  std::vector<GnssFix> fixes;
  int64_t next_reopen_log_ms = 0;
  while (!stop_.load()) {
    if (!port_.is_open()) {
      // Sleep reopen_interval_s (or until stopped), then try again.
      pollfd p{wake_fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(std::lround(options_.reopen_interval_s * 1000.0))) > 0) break;
      std::string e;
      if (OpenDevice(wake_fd_, &e)) {
        stream_->Reset();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          ++counters_.reconnects;
        }
        log().Info() << "device " << options_.device << " reopened"
                     << (options_.configure_receiver ? " and reconfigured" : "");
      } else if (SteadyMs() >= next_reopen_log_ms) {
        log().Warn() << "cannot reopen: " << e << "; retrying every " << options_.reopen_interval_s << " s";
        next_reopen_log_ms = SteadyMs() + 10'000;
      }
      continue;
    }
    // Waiting for a NAV-HPPOSLLH: wake up in time to publish its NAV-PVT alone.
    const int timeout_ms =
        stream_->waiting() ? std::max(1, static_cast<int>(std::ceil(options_.epoch_timeout_s * 1000.0)))
                           : 200;
    size_t n = 0;
    std::string e;
    const auto r = port_.Read(buf.data(), buf.size(), &n, timeout_ms, wake_fd_, &e);
    const int64_t now = NowNs();
    if (r == SerialPort::ReadResult::kWoken) break;
    if (r == SerialPort::ReadResult::kError) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++counters_.device_errors;
      }
      log().Error() << e << "; reopening every " << options_.reopen_interval_s << " s";
      port_.Close();
      stream_->Reset();
      continue;
    }
    fixes.clear();
    if (r == SerialPort::ReadResult::kData) stream_->Feed(buf.data(), n, now, &fixes);
    stream_->Expire(now, &fixes);
    Enqueue(fixes);
    LogStreamProblems(now);
  }
}

void UbloxGnssComponent::Enqueue(const std::vector<GnssFix>& fixes) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.stream = stream_->counters();
    for (const GnssFix& f : fixes) {
      if (queue_.size() >= kQueueSize) {
        queue_.pop_front();
        ++counters_.queue_overflows;
      }
      queue_.push_back({f});
    }
  }
  if (!fixes.empty()) WakeExecutor();
}

void UbloxGnssComponent::WakeExecutor() {
  outbox_.Announce(context().executor());  // as a DDS listener announces a sample
}

bool UbloxGnssComponent::PublishOne() {
  Queued q;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.empty()) return false;
    q = queue_.front();
    queue_.pop_front();
  }
  if (!running_.load()) return true;
  NavSatFixFields f;
  std::string why;
  const MapResult r = ToNavSatFix(q.fix, options_.mapping, &f, &why);
  if (r == MapResult::kRejected) {
    uint64_t n = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      n = ++counters_.rejected_fixes;
    }
    if ((n & (n - 1)) == 0) {  // 1st, 2nd, 4th, 8th, ...
      log().Warn() << "epoch iTOW " << q.fix.itow_ms << " ms rejected: " << why << " (" << n << " so far)";
    }
    return true;
  }
  const char* mode = ModeName(f, q.fix);
  if (mode != last_mode_) {
    log().Info() << (last_mode_ ? last_mode_ : "start") << " -> " << mode << " (hAcc " << q.fix.h_acc_m
                 << " m, vAcc " << q.fix.v_acc_m << " m, " << static_cast<int>(q.fix.num_sv) << " SV)";
    last_mode_ = mode;
  }
  if (r == MapResult::kNoFix) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.no_fix;
    if (!options_.publish_no_fix) return true;
  }
  runtime::SetStampNs(message_.header().stamp(),
                      q.fix.stamp_ns - runtime::SToNs(options_.receiver_latency_s));
  message_.status().status(f.status);
  message_.status().service(f.service);
  message_.latitude(f.latitude_deg);
  message_.longitude(f.longitude_deg);
  message_.altitude(f.altitude_m);
  message_.position_covariance(f.covariance);
  message_.position_covariance_type(f.covariance_type);
  const bool sent = fix_pub_->Publish(message_);
  const int64_t latency = NowNs() - q.fix.complete_ns;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!sent) return true;
  ++counters_.published;
  ++counters_.latency_count;
  counters_.latency_sum_ns += latency;
  counters_.latency_max_ns = std::max(counters_.latency_max_ns, latency);
  if (latency > 1'000'000) ++counters_.latency_over_1ms;
  return true;
}

void UbloxGnssComponent::LogStreamProblems(int64_t now_ns) {
  if (now_ns - last_problem_log_ns_ < runtime::kNsPerS) return;
  const StreamCounters c = stream_->counters();
  const uint64_t broken = c.parser.broken() - logged_.parser.broken();
  const uint64_t discarded = c.parser.discarded_bytes - logged_.parser.discarded_bytes;
  const uint64_t rejected = c.rejected() - logged_.rejected();
  if (broken == 0 && discarded == 0 && rejected == 0) return;
  log().Warn() << "UBX stream from " << options_.device << ": +"
               << c.parser.checksum_errors - logged_.parser.checksum_errors << " checksum errors, +"
               << c.parser.truncated_frames - logged_.parser.truncated_frames << " truncated, +"
               << c.parser.oversize_frames - logged_.parser.oversize_frames << " oversize, +" << discarded
               << " bytes discarded, +" << rejected << " messages rejected"
               << (rejected > 0 ? " (last: " + stream_->last_rejection() + ")" : std::string());
  logged_ = c;
  last_problem_log_ns_ = now_ns;
}

std::string UbloxGnssComponent::CountersLine() const {
  const UbloxGnssCounters c = counters();
  const StreamCounters& s = c.stream;
  std::ostringstream os;
  os << "counters for " << options_.device << ": bytes=" << s.parser.bytes << " frames=" << s.parser.frames
     << " nav_pvt=" << s.nav_pvt << " nav_hpposllh=" << s.nav_hpposllh << " epochs=" << s.assembler.epochs
     << " published=" << c.published << " no_fix=" << c.no_fix << " pvt_only=" << s.assembler.pvt_only
     << " orphan_hpposllh=" << s.assembler.orphan_hppos << " checksum_errors=" << s.parser.checksum_errors
     << " truncated_frames=" << s.parser.truncated_frames << " oversize_frames=" << s.parser.oversize_frames
     << " resyncs=" << s.parser.resyncs << " discarded_bytes=" << s.parser.discarded_bytes
     << " rejected_messages=" << s.rejected() << " rejected_fixes=" << c.rejected_fixes
     << " queue_overflows=" << c.queue_overflows << " device_errors=" << c.device_errors
     << " reconnects=" << c.reconnects << " latency_mean_us="
     << (c.latency_count > 0 ? static_cast<double>(c.latency_sum_ns) / c.latency_count * 1e-3 : 0.0)
     << " latency_max_us=" << static_cast<double>(c.latency_max_ns) * 1e-3;
  return os.str();
}

}  // namespace magpie::ublox
