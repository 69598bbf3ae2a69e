#include "magpie/sim/fcu_failsafe.hpp"

#include <algorithm>

#include "check.hpp"

namespace magpie::sim {

std::string FcuFailsafeOptions::Validate() const {
  internal::Checker c;
  c.Range("command_timeout_s", command_timeout_s, 0.01, 10.0);
  c.Range("hold_s", hold_s, 0.0, 60.0);
  c.Range("land_speed_mps", land_speed_mps, 0.1, 3.0);
  c.Range("resume_s", resume_s, 0.0, 60.0);
  c.Range("min_resume_height_m", min_resume_height_m, 0.0, 100.0);
  const std::string p = position.Validate();
  return c.str().empty() && !p.empty() ? "position." + p : c.str();
}

const char* ToString(FcuMode mode) {
  switch (mode) {
    case FcuMode::kOffboard: return "offboard";
    case FcuMode::kHold: return "hold";
    case FcuMode::kLand: return "land";
    case FcuMode::kDisarmed: return "disarmed";
  }
  return "unknown";
}

FcuFailsafe::FcuFailsafe(const FcuFailsafeOptions& options)
    : options_(options.Validate().empty() ? options : FcuFailsafeOptions()),
      position_(options_.position) {}

bool FcuFailsafe::Step(int64_t now_ns, int64_t last_command_ns, const MulticopterState& estimate,
                       double mass_kg, double ground_z_m, AttitudeThrustInput* out) {
  const double dt_s = last_step_ns_ < 0 ? 0.0 : 1e-9 * static_cast<double>(now_ns - last_step_ns_);
  last_step_ns_ = now_ns;
  if (last_command_ns < 0) return false;  // never commanded: not armed by the stack
  const auto ns = [](double s) { return static_cast<int64_t>(s * 1e9); };
  const bool fresh = now_ns - last_command_ns <= ns(options_.command_timeout_s);
  const double height_m = estimate.p_WB.z() - ground_z_m;
  if (mode_ == FcuMode::kOffboard) {
    if (fresh) return false;
    // On the ground (a landed vehicle whose stack stopped): disarm, never spin up to "hold".
    mode_ = estimate.on_ground ? FcuMode::kDisarmed : FcuMode::kHold;
    mode_since_ns_ = now_ns;
    hold_W_ = estimate.p_WB;
    hold_yaw_rad_ = RollPitchYawOf(estimate.q_WB).z();
    position_.Reset();
    back_since_ns_ = -1;
    ++activations_;
  }
  // Failsafe modes: is the stack back, steadily, in a safe state?
  if (!fresh) {
    back_since_ns_ = -1;
  } else if (back_since_ns_ < 0) {
    back_since_ns_ = last_command_ns;
  }
  const bool steady = back_since_ns_ >= 0 && now_ns - back_since_ns_ >= ns(options_.resume_s);
  const bool safe = mode_ == FcuMode::kDisarmed ? estimate.on_ground
                                                : height_m >= options_.min_resume_height_m;
  if (steady && safe) {
    mode_ = FcuMode::kOffboard;
    ++resumptions_;
    return false;
  }
  if (mode_ == FcuMode::kHold && now_ns - mode_since_ns_ >= ns(options_.hold_s)) {
    mode_ = FcuMode::kLand;
    mode_since_ns_ = now_ns;
    z_ref_ = estimate.p_WB.z();
  }
  if (mode_ == FcuMode::kLand && estimate.on_ground) {
    mode_ = FcuMode::kDisarmed;
    mode_since_ns_ = now_ns;
  }
  switch (mode_) {
    case FcuMode::kHold:
      *out = position_.Compute(estimate, mass_kg, hold_W_, hold_yaw_rad_, dt_s);
      break;
    case FcuMode::kLand: {
      // The reference sinks at land speed, never more than a metre below the vehicle (the
      // position loop then asks for about land speed and no more) and down to below the ground.
      z_ref_ = std::max({z_ref_ - options_.land_speed_mps * dt_s, estimate.p_WB.z() - 1.0,
                         ground_z_m - 1.0});
      const Eigen::Vector3d ref(hold_W_.x(), hold_W_.y(), z_ref_);
      *out = position_.Compute(estimate, mass_kg, ref, hold_yaw_rad_, dt_s);
      break;
    }
    case FcuMode::kDisarmed:
    case FcuMode::kOffboard:
      *out = AttitudeThrustInput{};  // motors off
      break;
  }
  return true;
}

}  // namespace magpie::sim
