#include "magpie/gripper_mcu/gripper_mcu_component.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "serial_port.hpp"

namespace magpie::gripper_mcu {
namespace {

using runtime::CallbackReturn;
namespace cmd = magpie_msgs::msg::GripperCommand_Constants;

std::string Us(int64_t ns) { return std::to_string((ns + 500) / 1000) + " us"; }

}  // namespace

GripperMcuComponent::GripperMcuComponent() = default;

GripperMcuComponent::~GripperMcuComponent() { TearDown(); }

GripperMcuCounters GripperMcuComponent::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

LinkState GripperMcuComponent::link_state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return link_state_;
}

CallbackReturn GripperMcuComponent::OnConfigure() {
  device_ = DeclareParameter<std::string>(
      "device", "", {"the MCU's serial device, e.g. /dev/ttyACM0 or a udev link", "", {}, {}, {}});
  baud_ = static_cast<long>(DeclareParameter<int64_t>(
      "baud", 115200, {"serial rate (8N1, no flow control)", "Bd", 9600.0, 3000000.0, {}}));
  const int rate_hz = DeclareParameter<int>(
      "state_rate_hz", 50,
      {"STATE rate asked of the MCU (gripper/raw rate)", "Hz", 1.0, 500.0, {}});
  const int duration_ms = DeclareParameter<int>("pulse_duration_ms", 20,
                                                {"EPM coil pulse length", "ms", 1.0, 1000.0, {}});
  const double interval_s = DeclareParameter<double>(
      "min_pulse_interval_s", 0.2,
      {"host spacing of pulses, from the previous pulse's ACK (the MCU enforces 0.2 s)",
       "s",
       0.2,
       10.0,
       {}});
  const double ack_timeout_s = DeclareParameter<double>(
      "ack_timeout_s", 0.05,
      {"resend HELLO / CONFIG / PULSE when unanswered for", "s", 0.005, 2.0, {}});
  const int max_retries = DeclareParameter<int>(
      "max_retries", 10,
      {"resends before the link counts as lost (then HELLO again)", "", 0.0, 100.0, {}});
  const double busy_retry_s = DeclareParameter<double>(
      "busy_retry_s", 0.05, {"resend after a 'busy' answer", "s", 0.001, 2.0, {}});
  const double link_timeout_s = DeclareParameter<double>(
      "link_timeout_s", 0.5,
      {"no frame from the MCU for this long: link lost (>= 3 STATE periods)", "s", 0.05, 10.0, {}});
  const double expiry_s = DeclareParameter<double>(
      "pulse_expiry_s", 2.0,
      {"a pulse not acknowledged this long after it was asked is given up (> ack_timeout_s)",
       "s",
       0.1,
       60.0,
       {}});
  const int max_queued = DeclareParameter<int>(
      "max_queued_pulses", 8,
      {"pulses that may wait; beyond, the oldest waiting one is dropped and counted",
       "",
       1.0,
       64.0,
       {}});
  const double hello_timeout_s = DeclareParameter<double>(
      "hello_timeout_s", 2.0,
      {"configure fails if the MCU has not answered HELLO and CONFIG by then",
       "s",
       0.05,
       60.0,
       {}});
  const double clock_window_s = DeclareParameter<double>(
      "clock_window_s", 2.0,
      {"window of the MCU clock offset estimate (minimum delay)", "s", 0.1, 60.0, {}});
  const double reopen_s = DeclareParameter<double>(
      "reopen_interval_s", 1.0, {"retry period for a lost device", "s", 0.1, 60.0, {}});

  if (device_.empty()) {
    throw runtime::ParameterError(
        "device: expected the MCU's serial device (e.g. /dev/ttyACM0), got ''");
  }
  if (!IsSupportedBaud(baud_)) {
    throw runtime::ParameterError("baud: expected one of " + SupportedBauds() + " Bd, got " +
                                  std::to_string(baud_));
  }
  // A STATE frame is 22 bytes on the wire, 10 bits each (8N1); leave a fifth for the rest.
  const long needed_baud = static_cast<long>(rate_hz) * 22 * 10 * 5 / 4;
  if (needed_baud > baud_) {
    throw runtime::ParameterError("state_rate_hz: " + std::to_string(rate_hz) +
                                  " Hz needs at least " + std::to_string(needed_baud) +
                                  " Bd, baud is " + std::to_string(baud_));
  }
  if (link_timeout_s < 3.0 / rate_hz) {
    throw runtime::ParameterError("link_timeout_s: expected >= 3 STATE periods (" +
                                  std::to_string(3.0 / rate_hz) + " s at state_rate_hz " +
                                  std::to_string(rate_hz) + "), got " +
                                  std::to_string(link_timeout_s));
  }
  if (expiry_s <= ack_timeout_s) {
    throw runtime::ParameterError("pulse_expiry_s: expected > ack_timeout_s (" +
                                  std::to_string(ack_timeout_s) + " s), got " +
                                  std::to_string(expiry_s));
  }
  options_ = LinkOptions();
  options_.min_pulse_interval_ns = runtime::SToNs(interval_s);
  options_.pulse_duration_ms = static_cast<uint16_t>(duration_ms);
  options_.ack_timeout_ns = runtime::SToNs(ack_timeout_s);
  options_.max_retries = max_retries;
  options_.busy_retry_ns = runtime::SToNs(busy_retry_s);
  options_.link_timeout_ns = runtime::SToNs(link_timeout_s);
  options_.pulse_expiry_ns = runtime::SToNs(expiry_s);
  options_.max_queued_pulses = static_cast<size_t>(max_queued);
  options_.state_rate_hz = static_cast<uint16_t>(rate_hz);
  options_.clock_window_ns = runtime::SToNs(clock_window_s);
  if (std::string e = options_.Validate(); !e.empty()) throw runtime::ParameterError(e);
  hello_timeout_ns_ = runtime::SToNs(hello_timeout_s);
  reopen_interval_ns_ = runtime::SToNs(reopen_s);

  try {
    std::string error;
    fd_ = OpenSerialPort(device_, baud_, &error);
    if (fd_ < 0) throw std::runtime_error(error);
    event_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (event_fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));

    raw_pub_ = CreatePublisher<magpie_msgs::msg::GripperState>(AgentTopic("gripper/raw"), "sensor");
    pulse_sub_ = CreateSubscription<magpie_msgs::msg::GripperCommand>(
        AgentTopic("gripper/pulse"), "command",
        [this](const magpie_msgs::msg::GripperCommand& m) { OnPulse(m); });
    msg_.header().frame_id(agent_id() + "/gripper");
    msg_.contact(false);
    msg_.hall_contacts(0);

    executor_ = &context().executor();
    inbox_ = std::make_unique<runtime::ThreadInbox>([this] { return Drain(); });
    executor_->AddWaitable(inbox_.get());
    inbox_added_ = true;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = false;
      requests_.clear();
      out_states_.clear();
      out_events_.clear();
      counters_ = GripperMcuCounters();
      link_state_ = LinkState::kIdle;
      last_device_error_.clear();
    }
    link_.emplace(options_);
    io_ = std::thread([this] { IoLoop(); });

    // The handshake. Until it ends nothing else can sensibly run, so configure waits for it.
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::nanoseconds(hello_timeout_ns_), [this] {
      return link_state_ == LinkState::kReady || link_state_ == LinkState::kIncompatible;
    });
    if (link_state_ != LinkState::kReady) {
      std::string why;
      if (link_state_ == LinkState::kIncompatible) {
        for (const LinkEvent& e : out_events_) {
          if (e.kind == LinkEvent::Kind::kIncompatible) why = e.detail;
        }
        why = "device '" + device_ + "': " + why;
      } else {
        why = NoAnswerText();
      }
      lock.unlock();
      throw std::runtime_error(why);
    }
  } catch (...) {
    TearDown();
    throw;
  }
  return CallbackReturn::kSuccess;
}

std::string GripperMcuComponent::NoAnswerText() const {
  // mutex_ held by the caller.
  const GripperMcuCounters& c = counters_;
  std::ostringstream s;
  s << "device '" << device_ << "': the MCU did not answer HELLO within "
    << runtime::NsToS(hello_timeout_ns_) << " s at " << baud_ << " Bd (" << c.link.hellos_sent
    << " HELLO sent, " << c.bytes_in << " bytes received, " << c.parser.ok << " good frames, "
    << c.parser.errors() << " bad";
  if (c.link.ignored_frames > 0) s << ", " << c.link.ignored_frames << " unexpected (an echo?)";
  s << ")";
  if (!last_device_error_.empty()) s << "; " << last_device_error_;
  s << ": check power, wiring (MCU TX to host RX) and baud";
  return s.str();
}

CallbackReturn GripperMcuComponent::OnActivate() {
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.latency_samples = 0;
  counters_.latency_sum_ns = 0;
  counters_.latency_max_ns = 0;
  return CallbackReturn::kSuccess;
}

CallbackReturn GripperMcuComponent::OnDeactivate() {
  const GripperMcuCounters c = counters();
  const LinkCounters& l = c.link;
  const ParserCounters& p = c.parser;
  log().Info() << "counters: commands " << c.commands << " (rejected " << c.rejected_commands
               << "); pulses requested " << l.pulses_requested << ", sent " << l.pulses_sent
               << ", done " << l.pulses_done << ", retransmissions " << l.retransmissions
               << ", held " << l.held << ", rejected too soon " << l.rejected_too_soon << " / busy "
               << l.rejected_busy << " / invalid " << l.rejected_invalid << ", expired "
               << l.expired << ", dropped " << l.dropped << ", duplicate ACKs " << l.duplicate_acks
               << "; handshakes " << l.handshakes << ", MCU resets " << l.mcu_resets
               << ", link losses " << l.link_losses << ", time jumps " << l.time_jumps << "; STATE "
               << l.states << ", published " << c.states_published << ", dropped "
               << c.states_dropped << ", arrival->publish mean "
               << Us(c.latency_samples ? c.latency_sum_ns / static_cast<int64_t>(c.latency_samples)
                                       : 0)
               << " max " << Us(c.latency_max_ns) << "; frames " << p.frames << ": ok " << p.ok
               << ", CRC " << p.crc_errors << ", short " << p.short_frames << ", length "
               << p.length_errors << ", unknown type " << p.unknown_types << ", out of range "
               << p.out_of_range << ", COBS " << p.cobs_errors << ", oversize " << p.oversize
               << ", unexpected " << l.ignored_frames << "; bytes in " << c.bytes_in << " out "
               << c.bytes_out << ", device errors " << c.device_errors << ", reopens " << c.reopens;
  return CallbackReturn::kSuccess;
}

CallbackReturn GripperMcuComponent::OnCleanup() {
  TearDown();
  return CallbackReturn::kSuccess;
}

void GripperMcuComponent::TearDown() {
  if (io_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    const uint64_t one = 1;
    if (event_fd_ >= 0) (void)!::write(event_fd_, &one, sizeof(one));
    io_.join();
  }
  if (inbox_added_) {
    executor_->RemoveWaitable(inbox_.get());
    inbox_added_ = false;
  }
  inbox_.reset();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (event_fd_ >= 0) ::close(event_fd_);
  event_fd_ = -1;
  link_.reset();
  pulse_sub_.reset();
  raw_pub_.reset();
}

void GripperMcuComponent::OnPulse(const magpie_msgs::msg::GripperCommand& m) {
  const uint8_t a = m.action();
  Direction d = Direction::kOn;
  if (a == cmd::ACTION_DEMAGNETIZE) {
    d = Direction::kOff;
  } else if (a != cmd::ACTION_MAGNETIZE && a != cmd::ACTION_REMAGNETIZE) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.commands;
      ++counters_.rejected_commands;
    }
    log().Warn() << "gripper/pulse rejected: action " << static_cast<int>(a)
                 << ", expected 1 (magnetize), 2 (demagnetize) or 3 (remagnetize)";
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.commands;
    requests_.push_back(d);
  }
  const uint64_t one = 1;
  (void)!::write(event_fd_, &one, sizeof(one));
}

void GripperMcuComponent::Announce() { inbox_->Announce(*executor_); }

bool GripperMcuComponent::Drain() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (out_states_.empty() && out_events_.empty()) return false;
    states_.swap(out_states_);
    events_.swap(out_events_);
  }
  for (const LinkEvent& e : events_) Log(e);
  events_.clear();
  uint64_t published = 0;
  uint64_t dropped = 0;
  int64_t latency_sum = 0;
  int64_t latency_max = 0;
  for (const StateSample& s : states_) {
    // Publish() refuses (and counts) while the component is not active.
    runtime::SetStampNs(msg_.header().stamp(), s.stamp_ns);
    msg_.magnet(static_cast<uint8_t>(s.magnet));
    for (size_t k = 0; k < 4; ++k) msg_.hall()[k] = s.hall_mT[k];
    if (!raw_pub_->Publish(msg_)) {
      ++dropped;
      continue;
    }
    ++published;
    const int64_t latency = NowNs() - s.rx_ns;
    latency_sum += latency;
    latency_max = std::max(latency_max, latency);
  }
  states_.clear();
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.states_published += published;
  counters_.states_dropped += dropped;
  counters_.latency_samples += published;
  counters_.latency_sum_ns += latency_sum;
  counters_.latency_max_ns = std::max(counters_.latency_max_ns, latency_max);
  return true;
}

void GripperMcuComponent::Log(const LinkEvent& e) {
  const std::string text = Describe(e);
  switch (e.kind) {
    case LinkEvent::Kind::kReady:
      log().Info() << "device '" << device_ << "': " << text;
      break;
    case LinkEvent::Kind::kPulseDone:
      log().Debug() << text;
      break;
    case LinkEvent::Kind::kPulseRejected:
      log().Info() << text;
      break;
    case LinkEvent::Kind::kMcuReset:
    case LinkEvent::Kind::kLinkLost:
    case LinkEvent::Kind::kTimeJump:
    case LinkEvent::Kind::kPulseDropped:
      log().Warn() << "device '" << device_ << "': " << text;
      break;
    case LinkEvent::Kind::kIncompatible:
    case LinkEvent::Kind::kPulseFailed:
      log().Error() << "device '" << device_ << "': " << text;
      break;
  }
}

void GripperMcuComponent::IoLoop() {
  GripperLink& link = *link_;
  std::vector<Direction> requests;
  std::vector<uint8_t> out;
  std::vector<StateSample> states;
  std::vector<LinkEvent> events;
  uint8_t buf[512];
  uint64_t bytes_in = 0;
  uint64_t bytes_out = 0;
  uint64_t device_errors = 0;
  uint64_t reopens = 0;
  std::string device_error;
  int64_t reopen_at = kNever;
  LinkState last_state = LinkState::kIdle;

  auto device_lost = [&](const std::string& why, int64_t now) {
    ++device_errors;
    device_error = "device '" + device_ + "': " + why;
    log().Error() << device_error << "; reopening every " << runtime::NsToS(reopen_interval_ns_)
                  << " s";
    ::close(fd_);
    fd_ = -1;
    out.clear();
    reopen_at = now + reopen_interval_ns_;
  };

  link.Start(NowNs());
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) break;
      requests.swap(requests_);
    }
    int64_t now = NowNs();
    for (Direction d : requests) link.RequestPulse(d, now);
    requests.clear();
    link.Tick(now);

    if (fd_ < 0 && now >= reopen_at) {
      std::string error;
      fd_ = OpenSerialPort(device_, baud_, &error);
      if (fd_ >= 0) {
        ++reopens;
        log().Info() << "device '" << device_ << "': reopened";
        link.Restart(now, "device reopened");
        reopen_at = kNever;
      } else {
        reopen_at = now + reopen_interval_ns_;
      }
    }

    link.TakeOutput(&out);
    if (fd_ < 0) out.clear();
    while (!out.empty()) {
      const ssize_t n = ::write(fd_, out.data(), out.size());
      if (n > 0) {
        bytes_out += static_cast<uint64_t>(n);
        out.erase(out.begin(), out.begin() + n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;  // POLLOUT below
      device_lost(std::string("write failed: ") + std::strerror(errno), now);
      break;
    }

    link.TakeStates(&states);
    link.TakeEvents(&events);
    const LinkState link_state = link.state();
    const bool news = !states.empty() || !events.empty();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      out_states_.insert(out_states_.end(), states.begin(), states.end());
      for (auto& e : events) out_events_.push_back(std::move(e));
      link_state_ = link_state;
      counters_.link = link.counters();
      counters_.parser = link.parser();
      counters_.bytes_in = bytes_in;
      counters_.bytes_out = bytes_out;
      counters_.device_errors = device_errors;
      counters_.reopens = reopens;
      last_device_error_ = device_error;
    }
    states.clear();
    events.clear();
    if (link_state != last_state) {
      last_state = link_state;
      cv_.notify_all();
    }
    if (news) Announce();

    // Wait for the device, a request, or the link's next deadline.
    int64_t deadline = link.NextDeadlineNs();
    if (fd_ < 0) deadline = std::min(deadline, reopen_at);
    now = NowNs();
    const int64_t wait_ns =
        std::clamp<int64_t>(deadline == kNever ? 100'000'000 : deadline - now, 0, 100'000'000);
    timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
                static_cast<long>(wait_ns % 1'000'000'000)};
    pollfd fds[2] = {{event_fd_, POLLIN, 0},
                     {fd_, static_cast<short>(POLLIN | (out.empty() ? 0 : POLLOUT)), 0}};
    const nfds_t nfds = fd_ >= 0 ? 2 : 1;
    if (::ppoll(fds, nfds, &ts, nullptr) < 0) {
      if (errno == EINTR) continue;
      log().Error() << "ppoll: " << std::strerror(errno);
      continue;
    }
    if (fds[0].revents & POLLIN) {
      uint64_t v;
      (void)!::read(event_fd_, &v, sizeof(v));
    }
    if (nfds < 2) continue;
    if (fds[1].revents & POLLIN) {
      for (;;) {
        const ssize_t n = ::read(fd_, buf, sizeof(buf));
        if (n > 0) {
          bytes_in += static_cast<uint64_t>(n);
          link.OnBytes(buf, static_cast<size_t>(n), NowNs());
          if (static_cast<size_t>(n) < sizeof(buf)) break;
          continue;
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        device_lost(n == 0 ? std::string("end of file (device gone?)")
                           : std::string("read failed: ") + std::strerror(errno),
                    NowNs());
        break;
      }
    } else if (fds[1].revents & (POLLERR | POLLHUP | POLLNVAL)) {
      device_lost("hang-up", NowNs());
    }
  }
}

}  // namespace magpie::gripper_mcu
