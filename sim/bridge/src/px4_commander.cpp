#include "magpie/sim/px4_commander.hpp"

#include <cmath>
#include <sstream>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/px4_defs.hpp"

namespace magpie::sim {
namespace {

int64_t SToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }
uint64_t Us(int64_t ns) { return ns > 0 ? static_cast<uint64_t>(ns / 1000) : 0; }

FcuFailsafeOptions WithTimeout(FcuFailsafeOptions f, double timeout_s) {
  f.command_timeout_s = timeout_s;
  return f;
}

}  // namespace

std::string Px4CommanderOptions::Validate() const {
  std::ostringstream e;
  if (!(offboard_loss_timeout_s >= 0.01 && offboard_loss_timeout_s <= 10.0)) {
    e << "offboard_loss_timeout_s = " << offboard_loss_timeout_s << ", expected [0.01, 10] s";
  } else if (const std::string f = WithTimeout(failsafe, offboard_loss_timeout_s).Validate(); !f.empty()) {
    e << "failsafe." << f;
  } else if (const std::string t = thrust.Validate(); !t.empty()) {
    e << "thrust." << t;
  } else if (!(yaw_p >= 0.0 && yaw_p <= 20.0)) {
    e << "yaw_p = " << yaw_p << ", expected [0, 20] 1/s";
  } else if (!(disarm_land_s > 0.0 && disarm_land_s <= 60.0)) {
    e << "disarm_land_s = " << disarm_land_s << ", expected (0, 60] s";
  } else if (!(land_low_thrust_fraction >= 0.0 && land_low_thrust_fraction <= 1.0)) {
    e << "land_low_thrust_fraction = " << land_low_thrust_fraction << ", expected [0, 1]";
  }
  return e.str();
}

Px4Commander::Px4Commander(const Px4CommanderOptions& options)
    : options_(options.Validate().empty() ? options : Px4CommanderOptions()),
      failsafe_(WithTimeout(options_.failsafe, options_.offboard_loss_timeout_s)) {}

bool Px4Commander::TakeStatusChanged() {
  const bool c = status_changed_;
  status_changed_ = false;
  return c;
}

std::vector<std::string> Px4Commander::TakeEvents() {
  std::vector<std::string> e;
  e.swap(events_);
  return e;
}

bool Px4Commander::offboard_available(int64_t now_ns) const {
  return last_heartbeat_ns_ >= 0 && now_ns - last_heartbeat_ns_ <= SToNs(options_.offboard_loss_timeout_s);
}

void Px4Commander::OnOffboardControlMode(int64_t now_ns, bool position, bool velocity,
                                         bool acceleration, bool attitude, bool body_rate,
                                         bool thrust_and_torque, bool direct_actuator) {
  // Only attitude setpoints are emulated; a stream asking for another kind is no signal here
  // (PX4 would fly it; the emulation cannot).
  const bool other = position || velocity || acceleration || body_rate || thrust_and_torque || direct_actuator;
  if (!attitude || other) {
    ++counters_.heartbeats_unsupported;
    return;
  }
  ++counters_.heartbeats;
  last_heartbeat_ns_ = now_ns;
}

bool Px4Commander::OnAttitudeSetpoint(int64_t, const px4::AttitudeSetpoint& s) {
  const px4::DecodedSetpoint d = px4::FromAttitudeSetpoint(s, options_.thrust);
  if (!d.valid || std::abs(d.roll_rad) >= M_PI_2 || std::abs(d.pitch_rad) >= M_PI_2) {
    ++counters_.setpoints_rejected;
    return false;
  }
  ++counters_.setpoints;
  setpoint_ = d;
  return true;
}

void Px4Commander::Arm(int64_t now_ns, uint8_t reason) {
  status_.arming_state = px4::kArmingStateArmed;
  status_.armed_time_us = Us(now_ns);
  status_.takeoff_time_us = 0;
  status_.latest_arming_reason = reason;
  status_changed_ = true;
  low_thrust_since_ns_ = -1;
  airborne_since_arming_ = false;
  events_.push_back("armed");
}

void Px4Commander::Disarm(int64_t now_ns, uint8_t reason) {
  (void)now_ns;
  status_.arming_state = px4::kArmingStateDisarmed;
  status_.latest_disarming_reason = reason;
  status_changed_ = true;
  low_thrust_since_ns_ = -1;
  events_.push_back(reason == px4::kArmDisarmReasonAutoDisarmLand ? "disarmed (landed)" : "disarmed (command)");
}

void Px4Commander::SetNavState(int64_t now_ns, uint8_t nav_state, bool failsafe) {
  if (status_.nav_state == nav_state && status_.failsafe == failsafe) return;
  std::ostringstream e;
  e << "nav_state " << px4::NavStateName(status_.nav_state) << " -> " << px4::NavStateName(nav_state)
    << (failsafe ? " (failsafe)" : "");
  events_.push_back(e.str());
  if (failsafe && !status_.failsafe) ++counters_.failsafes;
  status_.nav_state = nav_state;
  status_.failsafe = failsafe;
  status_.nav_state_timestamp_us = Us(now_ns);
  status_changed_ = true;
}

std::optional<Px4AckOut> Px4Commander::OnCommand(int64_t now_ns, const Px4CommandIn& c,
                                                 const MulticopterState& estimate) {
  if (c.target_system != 0 && c.target_system != options_.system_id) {
    ++counters_.commands_ignored;  // another vehicle's
    return std::nullopt;
  }
  ++counters_.commands;
  Px4AckOut ack;
  ack.command = c.command;
  ack.target_system = c.source_system;
  ack.target_component = c.source_component;
  const bool finite = std::isfinite(c.param1) && std::isfinite(c.param2) && std::isfinite(c.param3) &&
                      std::isfinite(c.param4) && std::isfinite(c.param5) && std::isfinite(c.param6) &&
                      std::isfinite(c.param7);
  auto result = [&](uint8_t r) {
    ack.result = r;
    if (r != px4::kResultAccepted) ++counters_.commands_rejected;
    return ack;
  };
  if (!finite) return result(px4::kResultDenied);
  switch (c.command) {
    case px4::kCmdDoSetMode: {
      const bool custom = (static_cast<int>(c.param1) & 1) != 0;
      if (!custom || c.param2 != px4::kPx4MainModeOffboard) return result(px4::kResultUnsupported);
      const bool in_failsafe = failsafe_.mode() == FcuMode::kHold || failsafe_.mode() == FcuMode::kLand;
      if (!offboard_available(now_ns) || in_failsafe) return result(px4::kResultTemporarilyRejected);
      if (status_.nav_state_user_intention != px4::kNavStateOffboard) {
        status_.nav_state_user_intention = px4::kNavStateOffboard;
        status_changed_ = true;
      }
      SetNavState(now_ns, px4::kNavStateOffboard, false);
      return result(px4::kResultAccepted);
    }
    case px4::kCmdComponentArmDisarm: {
      if (c.param1 == 1.0f) {
        if (estimate.crashed) return result(px4::kResultTemporarilyRejected);  // pre-flight checks fail
        if (status_.nav_state == px4::kNavStateOffboard && !offboard_available(now_ns)) {
          return result(px4::kResultTemporarilyRejected);
        }
        if (status_.arming_state != px4::kArmingStateArmed) Arm(now_ns, px4::kArmDisarmReasonCommandExternal);
        return result(px4::kResultAccepted);
      }
      if (c.param1 == 0.0f) {
        const bool forced = c.param2 == px4::kArmForceMagic;
        if (!estimate.on_ground && !forced) return result(px4::kResultTemporarilyRejected);
        if (status_.arming_state == px4::kArmingStateArmed) Disarm(now_ns, px4::kArmDisarmReasonCommandExternal);
        return result(px4::kResultAccepted);
      }
      return result(px4::kResultDenied);
    }
    default:
      return result(px4::kResultUnsupported);
  }
}

void Px4Commander::Step(int64_t now_ns, const MulticopterState& estimate, double mass_kg,
                        double ground_z_m, AttitudeThrustInput* out) {
  const bool offboard_intended = status_.nav_state_user_intention == px4::kNavStateOffboard;
  const FcuMode before = failsafe_.mode();
  AttitudeThrustInput fs_out;
  // The offboard-loss failsafe watches the heartbeat once offboard is the user's mode (-1: it
  // keeps its clock and does nothing).
  const bool fs_active = failsafe_.Step(now_ns, offboard_intended ? last_heartbeat_ns_ : -1,
                                        estimate, mass_kg, ground_z_m, &fs_out);
  const FcuMode after = failsafe_.mode();
  if (after != before) {
    events_.push_back(std::string("offboard-loss failsafe: ") + ToString(before) + " -> " + ToString(after));
    if (after == FcuMode::kOffboard) ++counters_.resumptions;
    if (after == FcuMode::kDisarmed && status_.arming_state == px4::kArmingStateArmed) {
      Disarm(now_ns, px4::kArmDisarmReasonAutoDisarmLand);
      ++counters_.auto_disarms;
    }
  }
  if (fs_active && after == FcuMode::kHold) {
    SetNavState(now_ns, px4::kNavStateAutoLoiter, true);
  } else if (fs_active && after == FcuMode::kLand) {
    SetNavState(now_ns, px4::kNavStateAutoLand, true);
  } else {
    SetNavState(now_ns, status_.nav_state_user_intention, false);
  }
  const bool pre_flight = !estimate.crashed;
  if (status_.pre_flight_checks_pass != pre_flight) {
    status_.pre_flight_checks_pass = pre_flight;
    status_changed_ = true;
  }

  *out = AttitudeThrustInput{};  // disarmed, or armed but not flying offboard: motors at idle
  if (status_.arming_state != px4::kArmingStateArmed) return;
  if (fs_active) {
    *out = fs_out;
  } else if (offboard_intended && setpoint_) {
    const double yaw = RollPitchYawOf(estimate.q_WB).z();
    out->roll_rad = setpoint_->roll_rad;
    out->pitch_rad = setpoint_->pitch_rad;
    out->yaw_rate_radps = setpoint_->yaw_rate_ff_radps +
                          options_.yaw_p * px4::WrapPi(setpoint_->yaw_rad - yaw);
    out->thrust_n = setpoint_->thrust_n;
  }
  if (!estimate.on_ground && !airborne_since_arming_) {
    airborne_since_arming_ = true;
    status_.takeoff_time_us = Us(now_ns);
    status_changed_ = true;
  }
  // Land detector: on the ground with low thrust for disarm_land_s.
  const bool low = out->thrust_n < options_.land_low_thrust_fraction * options_.thrust.hover_thrust_n;
  if (!(estimate.on_ground && low)) {
    low_thrust_since_ns_ = -1;
  } else if (low_thrust_since_ns_ < 0) {
    low_thrust_since_ns_ = now_ns;
  } else if (now_ns - low_thrust_since_ns_ >= SToNs(options_.disarm_land_s)) {
    Disarm(now_ns, px4::kArmDisarmReasonAutoDisarmLand);
    ++counters_.auto_disarms;
    *out = AttitudeThrustInput{};
  }
}

}  // namespace magpie::sim
