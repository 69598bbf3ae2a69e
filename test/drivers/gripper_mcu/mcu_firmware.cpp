#include "mcu_firmware.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace magpie::gripper_mcu::testing {

McuFirmware::McuFirmware(FirmwareOptions options) : options_(options), rng_(options.seed) {}

uint32_t McuFirmware::McuTimeUs(int64_t now_us) const {
  return static_cast<uint32_t>(static_cast<uint64_t>(options_.time_at_boot_us) +
                               static_cast<uint64_t>(now_us - boot_us_));
}

void McuFirmware::PowerOn(int64_t now_us, ResetCause cause) {
  ++counters_.boots;
  // A pulse being fired completes (the coil current was already switched).
  if (magnet_ == MagnetState::kSwitchingOn) magnet_ = MagnetState::kOn;
  if (magnet_ == MagnetState::kSwitchingOff) magnet_ = MagnetState::kOff;
  boot_us_ = now_us;
  booting_ = true;
  next_boot_us_ = now_us + options_.boot_repeat_us;
  streaming_ = false;
  rate_hz_ = options_.boot_rate_hz;
  have_last_seq_ = false;
  last_pulse_us_ = now_us;  // the capacitor charges first
  pulse_count_ = 0;
  out_.clear();  // what was not sent yet is lost with the reset
  boot_cause_ = cause;
  out_.push_back(Boot{options_.version, options_.firmware_id, cause});
}

void McuFirmware::OnMessage(const Message& m, int64_t now_us) {
  Tick(now_us);
  if (const auto* hello = std::get_if<Hello>(&m)) {
    (void)hello;
    ++counters_.hellos;
    booting_ = false;
    have_last_seq_ = false;
    if (!streaming_) {
      streaming_ = true;
      next_state_us_ = now_us;
    }
    out_.push_back(HelloAck{options_.version, options_.firmware_id});
    return;
  }
  if (const auto* config = std::get_if<Config>(&m)) {
    ++counters_.configs;
    if (config->rate_hz < kMinRateHz || config->rate_hz > kMaxRateHz) {
      out_.push_back(ConfigAck{config->rate_hz, ConfigResult::kRejected});
      return;
    }
    rate_hz_ = config->rate_hz;
    next_state_us_ = now_us;
    out_.push_back(ConfigAck{config->rate_hz, ConfigResult::kOk});
    return;
  }
  const auto* pulse = std::get_if<Pulse>(&m);
  if (pulse == nullptr) {
    ++counters_.ignored;
    return;
  }
  ++counters_.pulses;
  if (have_last_seq_ && pulse->seq == last_seq_) {
    ++counters_.repeated_pulses;
    out_.push_back(PulseAck{pulse->seq, PulseResult::kDone});
    return;
  }
  PulseResult result = PulseResult::kDone;
  if (pulse->duration_ms < kMinPulseDurationMs || pulse->duration_ms > kMaxPulseDurationMs) {
    result = PulseResult::kRejectedInvalid;
    ++counters_.rejected_invalid;
  } else if (now_us < switch_end_us_) {
    result = PulseResult::kRejectedBusy;
    ++counters_.rejected_busy;
  } else if (now_us - last_pulse_us_ < options_.min_interval_us) {
    result = PulseResult::kRejectedTooSoon;
    ++counters_.rejected_too_soon;
  }
  if (result != PulseResult::kDone) {
    out_.push_back(PulseAck{pulse->seq, result});
    return;
  }
  // Fire.
  have_last_seq_ = true;
  last_seq_ = pulse->seq;
  last_pulse_us_ = now_us;
  ++pulse_count_;
  fired_.push_back({now_us, pulse->seq, pulse->direction, pulse->duration_ms});
  magnet_ =
      pulse->direction == Direction::kOn ? MagnetState::kSwitchingOn : MagnetState::kSwitchingOff;
  switch_start_us_ = now_us;
  switch_end_us_ = now_us + int64_t{pulse->duration_ms} * 1000;
  if (reset_after_next_pulse_) {
    reset_after_next_pulse_ = false;
    PowerOn(now_us, ResetCause::kWatchdog);  // the ACK never leaves
    return;
  }
  out_.push_back(PulseAck{pulse->seq, PulseResult::kDone});
}

void McuFirmware::Tick(int64_t now_us) {
  if ((magnet_ == MagnetState::kSwitchingOn || magnet_ == MagnetState::kSwitchingOff) &&
      now_us >= switch_end_us_) {
    magnet_ = magnet_ == MagnetState::kSwitchingOn ? MagnetState::kOn : MagnetState::kOff;
  }
  if (booting_ && now_us >= next_boot_us_) {
    out_.push_back(Boot{options_.version, options_.firmware_id, boot_cause_});
    next_boot_us_ += options_.boot_repeat_us;
  }
  if (streaming_ && options_.stream && now_us >= next_state_us_) {
    SendState(now_us);
    const int64_t period = 1'000'000 / rate_hz_;
    next_state_us_ += period;
    if (next_state_us_ <= now_us) next_state_us_ = now_us + period;  // fell behind: no burst
  }
}

int64_t McuFirmware::NextDeadlineUs() const {
  int64_t t = std::numeric_limits<int64_t>::max();
  if (magnet_ == MagnetState::kSwitchingOn || magnet_ == MagnetState::kSwitchingOff) {
    t = std::min(t, switch_end_us_);
  }
  if (booting_) t = std::min(t, next_boot_us_);
  if (streaming_ && options_.stream) t = std::min(t, next_state_us_);
  return t;
}

void McuFirmware::TakeOutput(std::vector<Message>* out) {
  out->insert(out->end(), out_.begin(), out_.end());
  out_.clear();
}

float McuFirmware::Reading(int64_t now_us) {
  const float off = options_.baseline_off_mT + (contact_ ? options_.change_off_mT : 0.0f);
  const float on = options_.baseline_on_mT + (contact_ ? options_.change_on_mT : 0.0f);
  float v = off;
  switch (magnet_) {
    case MagnetState::kOff:
      v = off;
      break;
    case MagnetState::kOn:
      v = on;
      break;
    case MagnetState::kSwitchingOn:
    case MagnetState::kSwitchingOff: {
      const double span =
          static_cast<double>(std::max<int64_t>(switch_end_us_ - switch_start_us_, 1));
      const float f = static_cast<float>(std::clamp((now_us - switch_start_us_) / span, 0.0, 1.0));
      v = magnet_ == MagnetState::kSwitchingOn ? off + (on - off) * f : on + (off - on) * f;
      break;
    }
  }
  if (options_.noise_mT > 0) v += std::normal_distribution<float>(0.0f, options_.noise_mT)(rng_);
  return v;
}

void McuFirmware::SendState(int64_t now_us) {
  State s;
  s.mcu_time_us = McuTimeUs(now_us);
  s.magnet = magnet_;
  for (int16_t& h : s.hall) {
    const long units = std::lround(Reading(now_us) / kMilliTeslaPerHallUnit);
    h = static_cast<int16_t>(
        std::clamp<long>(units, -kMaxHallCentiMilliTesla, kMaxHallCentiMilliTesla));
  }
  s.pulse_count = pulse_count_;
  out_.push_back(s);
  ++counters_.states;
}

}  // namespace magpie::gripper_mcu::testing
