#include "magpie/position_control/landing.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::control {

std::string LandingOptions::Validate() const {
  std::ostringstream e;
  if (!(reference_timeout_s > 0 && reference_timeout_s <= 60)) {
    e << "reference_timeout_s = " << reference_timeout_s << ", expected (0, 60] s";
  } else if (!(idle_altitude_m >= -1e4 && idle_altitude_m <= 1e4)) {
    e << "idle_altitude_m = " << idle_altitude_m << ", expected [-1e4, 1e4] m";
  } else if (!(motor_ramp_s >= 0 && motor_ramp_s <= 30)) {
    e << "motor_ramp_s = " << motor_ramp_s << ", expected [0, 30] s";
  } else if (!(open_loop_landing_margin_s >= 0 && open_loop_landing_margin_s <= 600)) {
    e << "open_loop_landing_margin_s = " << open_loop_landing_margin_s << ", expected [0, 600] s";
  }
  return e.str();
}

const char* ToString(LandingEvent e) {
  switch (e) {
    case LandingEvent::kNone: return "none";
    case LandingEvent::kMotorsOff: return "landed (reference stale at the ground): ramping the motors down";
    case LandingEvent::kMotorsOffOpenLoop:
      return "landed (reference stale at the ground, open-loop descent long enough from the last "
             "known height): ramping the motors down";
    case LandingEvent::kMotorsOn: return "reference again: motors on";
  }
  return "unknown";
}

LandingLogic::LandingLogic(const LandingOptions& options,
                           std::function<double(double)> open_loop_descent_time_s)
    : options_(options), descent_time_s_(std::move(open_loop_descent_time_s)) {}

LandingDecision LandingLogic::Update(const LandingInputs& in) {
  const int64_t timeout_ns = static_cast<int64_t>(std::llround(options_.reference_timeout_s * 1e9));
  bool landed = in.last_reference_ns >= 0 && in.now_ns - in.last_reference_ns > timeout_ns &&
                in.last_reference_z_m <= options_.idle_altitude_m;
  bool open_loop = false;
  if (landed && !motors_off_ && in.odometry_lost_s > 0.0) {
    const double needed =
        descent_time_s_(in.last_odometry_z_m - options_.idle_altitude_m) +
        options_.open_loop_landing_margin_s;
    landed = in.mode == ControlMode::kOdometryLostDescend && in.odometry_lost_s >= needed;
    open_loop = true;
  }
  LandingDecision d;
  if (landed != motors_off_) {
    d.event = !landed ? LandingEvent::kMotorsOn
                      : open_loop ? LandingEvent::kMotorsOffOpenLoop : LandingEvent::kMotorsOff;
    motors_off_ = landed;
    motors_off_since_ns_ = in.now_ns;
  }
  d.motors_off = motors_off_;
  if (motors_off_) {
    const double t = static_cast<double>(in.now_ns - motors_off_since_ns_) / 1e9;
    d.hover_fraction =
        options_.motor_ramp_s > 0 ? 0.9 * std::max(0.0, 1.0 - t / options_.motor_ramp_s) : 0.0;
  }
  return d;
}

}  // namespace magpie::control
