// When the motors go off after a landing, and how (the touchdown logic the position-control
// component runs after every Compute). Pure: no DDS, no clock of its own.
//
// Landed means: the mission's last reference was at the ground (world z <= idle_altitude_m)
// and has gone stale (no new one for reference_timeout_s). Then thrust ramps from 0.9 of hover
// to zero over motor_ramp_s at a level attitude, which settles the vehicle on its feet even if
// "landed" was declared a little above the ground.
// Without odometry a stale ground reference is no evidence the vehicle is down (the mission
// gives up on a land timeout): the controller's open-loop descent must first have lasted long
// enough to come down from the last known height (plus open_loop_landing_margin_s). Cutting
// the motors in the air crashed a MAV in mbzirc2017 seed 17.
// Once off, the motors stay off while the reference stays stale: an estimator that drops out on
// the ground (VIO at touchdown) must not spin them up again. A fresh reference turns them on.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "magpie/position_control/types.hpp"

namespace magpie::control {

struct LandingOptions {
  double reference_timeout_s = 1.0;         // (0, 60] s
  double idle_altitude_m = 0.3;             // world z, [-1e4, 1e4] m
  double motor_ramp_s = 2.0;                // [0, 30] s (0: off at once)
  double open_loop_landing_margin_s = 10.0; // [0, 600] s
  std::string Validate() const;             // empty when valid, else "name = v, expected range"
};

struct LandingInputs {
  int64_t now_ns = 0;
  int64_t last_reference_ns = -1;  // when the last accepted reference arrived, -1: never
  double last_reference_z_m = 0.0;
  ControlMode mode = ControlMode::kIdle;  // the controller's (ControllerStatus)
  double odometry_lost_s = 0.0;           // ControllerStatus: 0 while odometry is fresh
  double last_odometry_z_m = 0.0;         // ControllerStatus: the last known height
};

enum class LandingEvent { kNone, kMotorsOff, kMotorsOffOpenLoop, kMotorsOn };
const char* ToString(LandingEvent e);

struct LandingDecision {
  bool motors_off = false;
  // While off: the thrust as a fraction of hover thrust (0.9 falling to 0 over motor_ramp_s);
  // the attitude is level, yaw rate 0.
  double hover_fraction = 0.0;
  LandingEvent event = LandingEvent::kNone;  // what changed on this update
};

class LandingLogic {
 public:
  // `open_loop_descent_time_s(height_m)`: how long the controller's open-loop descent takes to
  // come down `height_m` (PositionController::OpenLoopDescentTimeS). Options must be valid.
  LandingLogic(const LandingOptions& options, std::function<double(double)> open_loop_descent_time_s);
  LandingDecision Update(const LandingInputs& in);
  bool motors_off() const { return motors_off_; }
  const LandingOptions& options() const { return options_; }

 private:
  LandingOptions options_;
  std::function<double(double)> descent_time_s_;
  bool motors_off_ = false;
  int64_t motors_off_since_ns_ = 0;
};

}  // namespace magpie::control
