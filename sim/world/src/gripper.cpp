#include "magpie/sim/gripper.hpp"

#include <algorithm>
#include <cmath>

#include "check.hpp"

namespace magpie::sim {

const char* MagnetStateName(MagnetState state) {
  switch (state) {
    case MagnetState::kOff:
      return "off";
    case MagnetState::kTurningOn:
      return "turning_on";
    case MagnetState::kOn:
      return "on";
    case MagnetState::kTurningOff:
      return "turning_off";
  }
  return "off";
}

std::string GripperOptions::Validate() const {
  internal::Checker c;
  c.Finite("p_BG_m", p_BG_m);
  c.Range("shaft_travel_m", shaft_travel_m, 0.0, 1.0);
  c.Range("transition_time_s", transition_time_s, 0.0, 5.0);
  c.Range("contact_tolerance_m", contact_tolerance_m, 0.0, 0.1);
  c.Range("attach_offset_fraction", attach_offset_fraction, 1e-3, 1.0);
  c.Range("max_attach_speed_mps", max_attach_speed_mps, 1e-3, 10.0);
  c.Range("paint_failure_probability", paint_failure_probability, 0.0, 1.0);
  c.Range("hall_radius_m", hall_radius_m, 1e-3, 0.2);
  c.Range("hall_baseline_off_t", hall_baseline_off_t, -0.1, 0.1);
  c.Range("hall_baseline_on_t", hall_baseline_on_t, -0.1, 0.1);
  c.Range("hall_delta_off_t", hall_delta_off_t, -0.1, 0.1);
  c.Range("hall_delta_on_t", hall_delta_on_t, -0.1, 0.1);
  c.Range("hall_decay_m", hall_decay_m, 1e-4, 0.1);
  c.Range("hall_noise_std_t", hall_noise_std_t, 0.0, 0.01);
  c.Range("hall_dead_probability", hall_dead_probability, 0.0, 1.0);
  c.Range("rate_hz", rate_hz, 1.0, 1000.0);
  c.Range("latency_s", latency_s, 0.0, 1.0);
  return c.str();
}

Gripper::Gripper(const GripperOptions& options, uint64_t seed)
    : options_(options.Validate().empty() ? options : GripperOptions()),
      schedule_(options_.rate_hz, 0.0),
      rng_(seed),
      attempt_rng_(common::Mix64(seed)) {
  common::Rng failures(common::Mix64(seed ^ 0x48414C4CULL));  // "HALL"
  for (bool& dead : hall_dead_) dead = failures.Bernoulli(options_.hall_dead_probability);
}

void Gripper::Step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  const bool want_on = command_.magnet_on;
  switch (magnet_) {
    case MagnetState::kOff:
      if (want_on) {
        magnet_ = MagnetState::kTurningOn;
        transition_left_s_ = options_.transition_time_s;
      }
      break;
    case MagnetState::kOn:
      if (!want_on) {
        magnet_ = MagnetState::kTurningOff;
        transition_left_s_ = options_.transition_time_s;
      }
      break;
    case MagnetState::kTurningOn:
      if (!want_on) {  // reversed mid-way: switch back, taking as long as it took so far
        magnet_ = MagnetState::kTurningOff;
        transition_left_s_ = options_.transition_time_s - transition_left_s_;
      }
      break;
    case MagnetState::kTurningOff:
      if (want_on) {
        magnet_ = MagnetState::kTurningOn;
        transition_left_s_ = options_.transition_time_s - transition_left_s_;
      }
      break;
  }
  if (magnet_ == MagnetState::kTurningOn || magnet_ == MagnetState::kTurningOff) {
    transition_left_s_ -= dt_s;
    if (transition_left_s_ <= 1e-12) {
      transition_left_s_ = 0.0;
      magnet_ = magnet_ == MagnetState::kTurningOn ? MagnetState::kOn : MagnetState::kOff;
    }
  }
}

double Gripper::magnetization() const {
  const double t = options_.transition_time_s;
  switch (magnet_) {
    case MagnetState::kOff:
      return 0.0;
    case MagnetState::kOn:
      return 1.0;
    case MagnetState::kTurningOn:
      return t > 0.0 ? 1.0 - transition_left_s_ / t : 1.0;
    case MagnetState::kTurningOff:
      return t > 0.0 ? transition_left_s_ / t : 0.0;
  }
  return 0.0;
}

std::array<double, 4> Gripper::HallReadings(const FerrousContact& contact) const {
  const double m = magnetization();
  const double baseline =
      (1.0 - m) * options_.hall_baseline_off_t + m * options_.hall_baseline_on_t;
  const double delta = (1.0 - m) * options_.hall_delta_off_t + m * options_.hall_delta_on_t;
  std::array<double, 4> out;
  const Eigen::Vector2d sensors[4] = {{options_.hall_radius_m, 0.0},
                                      {0.0, options_.hall_radius_m},
                                      {-options_.hall_radius_m, 0.0},
                                      {0.0, -options_.hall_radius_m}};
  for (int i = 0; i < 4; ++i) {
    double effect = 0.0;
    if (contact.present) {
      // Coverage: 1 well inside the disc rim, 0 well outside, linear over +-5 mm.
      const double d = (sensors[i] - contact.offset_B_m).norm();
      const double coverage = std::clamp((contact.radius_m - d) / 0.01 + 0.5, 0.0, 1.0);
      effect = coverage * std::exp(-std::max(0.0, contact.gap_m) / options_.hall_decay_m);
    }
    out[i] = baseline + delta * effect;
  }
  return out;
}

void Gripper::UpdateSensor(int64_t stamp_ns, const FerrousContact& contact) {
  if (!schedule_.Due(stamp_ns)) return;
  GripperSample s;
  s.stamp_ns = stamp_ns;
  s.deliver_ns = stamp_ns + static_cast<int64_t>(std::llround(options_.latency_s * 1e9));
  s.magnet = magnet_;
  s.hall_t = HallReadings(contact);
  for (int i = 0; i < 4; ++i) {
    if (hall_dead_[i]) s.hall_t[i] = 0.0;
    s.hall_t[i] += rng_.Gaussian(options_.hall_noise_std_t);
  }
  line_.Push(s);
}

}  // namespace magpie::sim
