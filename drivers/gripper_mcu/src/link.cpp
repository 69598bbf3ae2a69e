#include "magpie/gripper_mcu/link.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace magpie::gripper_mcu {
namespace {

constexpr int64_t kWrapUs = int64_t{1} << 32;

std::string Seconds(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g s", static_cast<double>(ns) * 1e-9);
  return buf;
}

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace

// --- McuClock -------------------------------------------------------------------------------

int64_t McuClock::Map(uint32_t mcu_time_us, int64_t rx_ns) {
  const int64_t raw = mcu_time_us;
  if (have_) {
    // The unwrapped time congruent to `raw` closest to the host's prediction.
    const int64_t expected = unwrapped_us_ + (rx_ns - last_rx_ns_) / 1000;
    const int64_t num = expected - raw + kWrapUs / 2;  // floor(num / 2^32): round to nearest
    const int64_t k = num >= 0 ? num / kWrapUs : -((-num + kWrapUs - 1) / kWrapUs);
    const int64_t candidate = raw + k * kWrapUs;
    // Frames arrive late, never early: an MCU time ahead of the host's prediction by more than
    // drift and jitter allow, or behind the last one, is a restarted MCU clock.
    const int64_t tolerance_us = 1'000'000 + (rx_ns - last_rx_ns_) / 1000 / 50;
    if (candidate < unwrapped_us_ || candidate - expected > tolerance_us) {
      ++jumps_;
      have_ = false;
      window_.clear();
    } else {
      wraps_ += static_cast<uint64_t>(candidate / kWrapUs - unwrapped_us_ / kWrapUs);
      unwrapped_us_ = candidate;
    }
  }
  if (!have_) {
    have_ = true;
    unwrapped_us_ = raw;
    last_stamp_ns_ = std::numeric_limits<int64_t>::min();
  }
  last_rx_ns_ = rx_ns;
  const int64_t mcu_ns = unwrapped_us_ * 1000;
  const int64_t offset = rx_ns - mcu_ns;
  while (!window_.empty() && window_.back().offset_ns >= offset) window_.pop_back();
  window_.push_back({rx_ns, offset});
  while (window_.front().rx_ns < rx_ns - window_ns_) window_.pop_front();
  int64_t stamp = mcu_ns + window_.front().offset_ns;
  if (last_stamp_ns_ != std::numeric_limits<int64_t>::min() && stamp <= last_stamp_ns_) {
    stamp = std::min(last_stamp_ns_ + 1, rx_ns);
  }
  last_stamp_ns_ = stamp;
  return stamp;
}

void McuClock::Reset() {
  have_ = false;
  window_.clear();
}

// --- Options, names ---------------------------------------------------------------------------

std::string LinkOptions::Validate() const {
  std::ostringstream s;
  if (min_pulse_interval_ns < 0) {
    s << "min_pulse_interval: expected >= 0 s, got " << Seconds(min_pulse_interval_ns);
  } else if (pulse_duration_ms < kMinPulseDurationMs || pulse_duration_ms > kMaxPulseDurationMs) {
    s << "pulse_duration_ms: expected [" << kMinPulseDurationMs << ", " << kMaxPulseDurationMs
      << "] ms, got " << pulse_duration_ms;
  } else if (ack_timeout_ns <= 0) {
    s << "ack_timeout: expected > 0 s, got " << Seconds(ack_timeout_ns);
  } else if (max_retries < 0) {
    s << "max_retries: expected >= 0, got " << max_retries;
  } else if (busy_retry_ns <= 0) {
    s << "busy_retry: expected > 0 s, got " << Seconds(busy_retry_ns);
  } else if (state_rate_hz < kMinRateHz || state_rate_hz > kMaxRateHz) {
    s << "state_rate_hz: expected [" << kMinRateHz << ", " << kMaxRateHz << "] Hz, got "
      << state_rate_hz;
  } else if (link_timeout_ns < 3 * (1'000'000'000 / state_rate_hz)) {
    s << "link_timeout: expected >= 3 STATE periods ("
      << Seconds(3 * (1'000'000'000 / state_rate_hz)) << " at " << state_rate_hz << " Hz), got "
      << Seconds(link_timeout_ns);
  } else if (pulse_expiry_ns <= ack_timeout_ns) {
    s << "pulse_expiry: expected > ack_timeout (" << Seconds(ack_timeout_ns) << "), got "
      << Seconds(pulse_expiry_ns);
  } else if (max_queued_pulses < 1) {
    s << "max_queued_pulses: expected >= 1, got " << max_queued_pulses;
  } else if (clock_window_ns <= 0) {
    s << "clock_window: expected > 0 s, got " << Seconds(clock_window_ns);
  }
  return s.str();
}

const char* ToString(LinkState s) {
  switch (s) {
    case LinkState::kIdle:
      return "idle";
    case LinkState::kHello:
      return "hello";
    case LinkState::kConfig:
      return "config";
    case LinkState::kReady:
      return "ready";
    case LinkState::kIncompatible:
      return "incompatible";
  }
  return "?";
}

const char* ToString(LinkEvent::Kind k) {
  switch (k) {
    case LinkEvent::Kind::kReady:
      return "ready";
    case LinkEvent::Kind::kIncompatible:
      return "incompatible";
    case LinkEvent::Kind::kMcuReset:
      return "MCU reset";
    case LinkEvent::Kind::kLinkLost:
      return "link lost";
    case LinkEvent::Kind::kTimeJump:
      return "MCU time jump";
    case LinkEvent::Kind::kPulseDone:
      return "pulse done";
    case LinkEvent::Kind::kPulseRejected:
      return "pulse rejected";
    case LinkEvent::Kind::kPulseFailed:
      return "pulse failed";
    case LinkEvent::Kind::kPulseDropped:
      return "pulse dropped";
  }
  return "?";
}

std::string Describe(const LinkEvent& e) {
  std::ostringstream s;
  const char* dir = e.direction == Direction::kOn ? "on" : "off";
  switch (e.kind) {
    case LinkEvent::Kind::kReady: {
      char fw[16];
      std::snprintf(fw, sizeof(fw), "0x%08x", static_cast<unsigned>(e.firmware_id));
      s << "MCU ready: protocol version " << int{e.version} << ", firmware " << fw;
      break;
    }
    case LinkEvent::Kind::kMcuReset: {
      char fw[16];
      std::snprintf(fw, sizeof(fw), "0x%08x", static_cast<unsigned>(e.firmware_id));
      s << "MCU reset (" << ToString(e.cause) << ", firmware " << fw << ")";
      break;
    }
    case LinkEvent::Kind::kPulseDone:
      s << "pulse " << e.seq << " (" << dir << ") done after " << e.attempts << " transmission"
        << (e.attempts == 1 ? "" : "s") << ", " << Seconds(e.latency_ns) << " after it was asked";
      break;
    case LinkEvent::Kind::kPulseRejected:
      s << "pulse " << e.seq << " (" << dir << ") " << ToString(e.result) << ": held, resent later";
      break;
    case LinkEvent::Kind::kPulseFailed:
      s << "pulse " << e.seq << " (" << dir << ") given up: " << e.detail;
      break;
    case LinkEvent::Kind::kPulseDropped:
      s << "pulse " << e.seq << " (" << dir << ") dropped: " << e.detail;
      break;
    default:
      s << ToString(e.kind);
      if (!e.detail.empty()) s << ": " << e.detail;
  }
  return s.str();
}

// --- GripperLink ------------------------------------------------------------------------------

GripperLink::GripperLink(LinkOptions options)
    : options_(options), clock_(options.clock_window_ns), next_seq_(options.first_seq) {}

void GripperLink::Start(int64_t now_ns) {
  last_rx_ns_ = now_ns;
  BackToHello(now_ns);
  Service(now_ns);
}

void GripperLink::Restart(int64_t now_ns, const std::string& reason) {
  parser_.Reset();
  LinkLost(now_ns, reason);
  last_rx_ns_ = now_ns;
  Service(now_ns);
}

void GripperLink::OnBytes(const uint8_t* data, size_t size, int64_t now_ns) {
  parser_.Feed(data, size, [&](const Message& m) { Handle(m, now_ns); });
  Service(now_ns);
}

void GripperLink::OnMessage(const Message& m, int64_t now_ns) {
  Handle(m, now_ns);
  Service(now_ns);
}

void GripperLink::Tick(int64_t now_ns) { Service(now_ns); }

uint16_t GripperLink::RequestPulse(Direction direction, int64_t now_ns) {
  const uint16_t seq = next_seq_++;
  ++counters_.pulses_requested;
  if (queue_.size() >= options_.max_queued_pulses) {
    // The oldest one not yet transmitted (a pulse in flight may already have fired).
    auto victim = std::find_if(queue_.begin(), queue_.end(),
                               [](const Pending& p) { return p.transmissions == 0; });
    if (victim == queue_.end()) victim = queue_.begin();
    ++counters_.dropped;
    LinkEvent e = PulseEvent(LinkEvent::Kind::kPulseDropped, *victim, now_ns);
    e.detail = "more than " + std::to_string(options_.max_queued_pulses) + " pulses waiting";
    Emit(std::move(e));
    queue_.erase(victim);
  }
  Pending p;
  p.seq = seq;
  p.direction = direction;
  p.asked_ns = now_ns;
  queue_.push_back(p);
  Service(now_ns);
  if (!queue_.empty() && queue_.back().seq == seq && queue_.back().transmissions == 0) {
    ++counters_.held;
  }
  return seq;
}

int64_t GripperLink::NextDeadlineNs() const {
  int64_t t = kNever;
  for (const Pending& p : queue_) t = std::min(t, p.asked_ns + options_.pulse_expiry_ns);
  switch (state_) {
    case LinkState::kHello:
    case LinkState::kConfig:
      t = std::min(t, next_send_ns_);
      break;
    case LinkState::kReady:
      t = std::min(t, last_rx_ns_ + options_.link_timeout_ns);
      if (!queue_.empty()) {
        const Pending& p = queue_.front();
        t = std::min(t, p.in_flight ? p.deadline_ns : std::max(p.not_before_ns, next_allowed_ns_));
      }
      break;
    default:
      break;
  }
  return t;
}

void GripperLink::TakeOutput(std::vector<uint8_t>* out) {
  out->insert(out->end(), out_.begin(), out_.end());
  out_.clear();
}

void GripperLink::TakeStates(std::vector<StateSample>* out) {
  if (out->empty()) {
    out->swap(states_);
  } else {
    out->insert(out->end(), states_.begin(), states_.end());
  }
  states_.clear();
}

void GripperLink::TakeEvents(std::vector<LinkEvent>* out) {
  for (auto& e : events_) out->push_back(std::move(e));
  events_.clear();
}

LinkEvent GripperLink::PulseEvent(LinkEvent::Kind kind, const Pending& p, int64_t now) const {
  LinkEvent e;
  e.kind = kind;
  e.t_ns = now;
  e.seq = p.seq;
  e.direction = p.direction;
  e.attempts = p.transmissions;
  e.latency_ns = now - p.asked_ns;
  return e;
}

void GripperLink::Handle(const Message& m, int64_t now) {
  last_rx_ns_ = now;
  std::visit(
      Overloaded{
          [&](const Hello&) { ++counters_.ignored_frames; },
          [&](const Pulse&) { ++counters_.ignored_frames; },
          [&](const Config&) { ++counters_.ignored_frames; },
          [&](const HelloAck& a) {
            if (state_ != LinkState::kHello) {
              ++counters_.ignored_frames;  // a repeat
              return;
            }
            mcu_version_ = a.version;
            firmware_id_ = a.firmware_id;
            boot_since_ack_ = false;
            if (a.version != kProtocolVersion) {
              state_ = LinkState::kIncompatible;
              LinkEvent e;
              e.kind = LinkEvent::Kind::kIncompatible;
              e.t_ns = now;
              e.version = a.version;
              e.firmware_id = a.firmware_id;
              char fw[16];
              std::snprintf(fw, sizeof(fw), "0x%08x", static_cast<unsigned>(a.firmware_id));
              e.detail = "the MCU speaks protocol version " + std::to_string(a.version) +
                         " (firmware " + fw + "), this driver version " +
                         std::to_string(kProtocolVersion);
              Emit(std::move(e));
              return;
            }
            state_ = LinkState::kConfig;
            attempts_ = 0;
            next_send_ns_ = now;
          },
          [&](const ConfigAck& a) {
            if (state_ != LinkState::kConfig || a.rate_hz != options_.state_rate_hz) {
              ++counters_.ignored_frames;
              return;
            }
            LinkEvent e;
            e.t_ns = now;
            e.version = mcu_version_;
            e.firmware_id = firmware_id_;
            if (a.result != ConfigResult::kOk) {
              state_ = LinkState::kIncompatible;
              e.kind = LinkEvent::Kind::kIncompatible;
              e.detail = "the MCU rejected a STATE rate of " + std::to_string(a.rate_hz) + " Hz";
            } else {
              state_ = LinkState::kReady;
              ++counters_.handshakes;
              e.kind = LinkEvent::Kind::kReady;
            }
            Emit(std::move(e));
          },
          [&](const PulseAck& a) { HandlePulseAck(a, now); },
          [&](const State& s) {
            if (state_ != LinkState::kConfig && state_ != LinkState::kReady) {
              ++counters_.ignored_frames;
              return;
            }
            const uint64_t jumps = clock_.jumps();
            StateSample out;
            out.stamp_ns = clock_.Map(s.mcu_time_us, now);
            if (clock_.jumps() != jumps) {
              ++counters_.time_jumps;
              LinkEvent e;
              e.kind = LinkEvent::Kind::kTimeJump;
              e.t_ns = now;
              e.detail = "MCU time went back to " + std::to_string(s.mcu_time_us) +
                         " us without a BOOT: clock mapping restarted";
              Emit(std::move(e));
            }
            out.rx_ns = now;
            out.mcu_time_us = clock_.unwrapped_us();
            out.magnet = s.magnet;
            for (size_t i = 0; i < 4; ++i) {
              out.hall_mT[i] = static_cast<float>(s.hall[i] * kMilliTeslaPerHallUnit);
            }
            out.pulse_count = s.pulse_count;
            states_.push_back(out);
            ++counters_.states;
          },
          [&](const Boot& b) {
            clock_.Reset();
            // The MCU charges its pulse capacitor after booting: no pulse for an interval.
            next_allowed_ns_ = std::max(next_allowed_ns_, now + options_.min_pulse_interval_ns);
            if (!boot_since_ack_) {
              boot_since_ack_ = true;
              ++counters_.mcu_resets;
              LinkEvent e;
              e.kind = LinkEvent::Kind::kMcuReset;
              e.t_ns = now;
              e.version = b.version;
              e.firmware_id = b.firmware_id;
              e.cause = b.cause;
              Emit(std::move(e));
            }
            // While waiting for HELLO_ACK already, HELLO goes out on its schedule.
            if (state_ != LinkState::kHello) BackToHello(now);
          },
      },
      m);
}

void GripperLink::HandlePulseAck(const PulseAck& a, int64_t now) {
  // Only the pulse at the head can be answered; a "done" for it counts even if the link was
  // lost and re-established meanwhile (its sequence number is unique, so it did fire).
  if (queue_.empty() || queue_.front().seq != a.seq || queue_.front().transmissions == 0 ||
      (!queue_.front().in_flight && a.result != PulseResult::kDone)) {
    ++counters_.duplicate_acks;
    return;
  }
  Pending& p = queue_.front();
  switch (a.result) {
    case PulseResult::kDone: {
      ++counters_.pulses_done;
      Emit(PulseEvent(LinkEvent::Kind::kPulseDone, p, now));
      next_allowed_ns_ = now + options_.min_pulse_interval_ns;
      queue_.pop_front();
      return;
    }
    case PulseResult::kRejectedTooSoon:
    case PulseResult::kRejectedBusy: {
      const bool busy = a.result == PulseResult::kRejectedBusy;
      ++(busy ? counters_.rejected_busy : counters_.rejected_too_soon);
      p.in_flight = false;
      p.attempts = 0;
      p.not_before_ns = now + (busy ? options_.busy_retry_ns : options_.min_pulse_interval_ns);
      LinkEvent e = PulseEvent(LinkEvent::Kind::kPulseRejected, p, now);
      e.result = a.result;
      Emit(std::move(e));
      return;
    }
    case PulseResult::kRejectedInvalid: {
      ++counters_.rejected_invalid;
      LinkEvent e = PulseEvent(LinkEvent::Kind::kPulseFailed, p, now);
      e.result = a.result;
      e.detail = "the MCU rejected it as invalid (duration " +
                 std::to_string(options_.pulse_duration_ms) + " ms)";
      Emit(std::move(e));
      queue_.pop_front();
      return;
    }
  }
}

void GripperLink::BackToHello(int64_t now) {
  state_ = LinkState::kHello;
  next_send_ns_ = now;
  attempts_ = 0;
  if (!queue_.empty() && queue_.front().in_flight) {
    queue_.front().in_flight = false;
    queue_.front().attempts = 0;
  }
}

void GripperLink::LinkLost(int64_t now, const std::string& reason) {
  if (state_ == LinkState::kReady || state_ == LinkState::kConfig) {
    ++counters_.link_losses;
    LinkEvent e;
    e.kind = LinkEvent::Kind::kLinkLost;
    e.t_ns = now;
    e.detail = reason;
    Emit(std::move(e));
  }
  BackToHello(now);
}

void GripperLink::ExpirePulses(int64_t now) {
  for (auto it = queue_.begin(); it != queue_.end();) {
    if (now - it->asked_ns < options_.pulse_expiry_ns) {
      ++it;
      continue;
    }
    ++counters_.expired;
    LinkEvent e = PulseEvent(LinkEvent::Kind::kPulseFailed, *it, now);
    e.detail = "not acknowledged within " + Seconds(options_.pulse_expiry_ns) + " (" +
               std::to_string(it->transmissions) + " transmissions, link " + ToString(state_) + ")";
    // It may have fired: keep the spacing from now on.
    if (it->transmissions > 0) {
      next_allowed_ns_ = std::max(next_allowed_ns_, now + options_.min_pulse_interval_ns);
    }
    Emit(std::move(e));
    it = queue_.erase(it);
  }
}

void GripperLink::Transmit(Pending& p, int64_t now) {
  Pulse m;
  m.seq = p.seq;
  m.direction = p.direction;
  m.duration_ms = options_.pulse_duration_ms;
  Send(m);
  if (p.transmissions == 0) {
    ++counters_.pulses_sent;
  } else {
    ++counters_.retransmissions;
  }
  ++p.transmissions;
  ++p.attempts;
  p.in_flight = true;
  p.deadline_ns = now + options_.ack_timeout_ns;
}

void GripperLink::Service(int64_t now) {
  ExpirePulses(now);
  if (state_ == LinkState::kReady) {
    if (now - last_rx_ns_ >= options_.link_timeout_ns) {
      LinkLost(now, "no frame from the MCU for " + Seconds(now - last_rx_ns_));
    } else if (!queue_.empty()) {
      Pending& p = queue_.front();
      if (p.in_flight) {
        if (now >= p.deadline_ns) {
          if (p.attempts > options_.max_retries) {
            LinkLost(now, "no PULSE_ACK for pulse " + std::to_string(p.seq) + " after " +
                              std::to_string(p.attempts) + " transmissions");
          } else {
            Transmit(p, now);
          }
        }
      } else if (now >= std::max(p.not_before_ns, next_allowed_ns_)) {
        Transmit(p, now);
      }
    }
  }
  if (state_ == LinkState::kConfig && now >= next_send_ns_) {
    if (attempts_ > options_.max_retries) {
      LinkLost(now, "no CONFIG_ACK after " + std::to_string(attempts_) + " transmissions");
    } else {
      Config c;
      c.rate_hz = options_.state_rate_hz;
      Send(c);
      ++attempts_;
      ++counters_.configs_sent;
      next_send_ns_ = now + options_.ack_timeout_ns;
    }
  }
  if (state_ == LinkState::kHello && now >= next_send_ns_) {
    Send(Hello{});
    ++counters_.hellos_sent;
    next_send_ns_ = now + options_.ack_timeout_ns;
  }
}

}  // namespace magpie::gripper_mcu
