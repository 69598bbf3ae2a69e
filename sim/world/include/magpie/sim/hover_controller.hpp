// A simple position-hold controller on TRUE state, for running the world without agents
// (`magpie_sim` alone "hovering on a built-in hover command"), for benchmarks and tests. Agents
// never use it: they run the real estimation and NMPC on sensor data.
//
//   a_W = kp (p_ref - p) + ki integral(p_ref - p) - kd v        (per axis, xy and z gains)
//   thrust direction f = (a_W + g e_z) / |.|, thrust = m |a_W + g e_z|
//   in the heading frame (yaw removed): roll = -asin(f_y), pitch = atan2(f_x, f_z)
//   yaw rate = yaw_kp * wrap(yaw_ref - yaw)
#pragma once

#include <string>

#include <Eigen/Core>

#include "magpie/sim/multicopter.hpp"

namespace magpie::sim {

struct HoverControllerOptions {
  double kp_xy = 1.2;               // [1/s^2], [0, 20]
  double kd_xy = 1.8;               // [1/s], [0, 20]
  double ki_xy = 0.15;              // [1/s^3], [0, 5]
  double kp_z = 2.0;                // [1/s^2], [0, 20]
  double kd_z = 2.4;                // [1/s], [0, 20]
  double ki_z = 0.3;                // [1/s^3], [0, 5]
  double max_tilt_rad = 0.35;       // (0, 1]
  double max_accel_z_mps2 = 4.0;    // vertical acceleration limit, (0, 20]
  double yaw_kp = 1.0;              // [1/s], [0, 10]
  double integral_limit_m_s = 5.0;  // anti-windup bound of each integral, [0, 100]

  std::string Validate() const;
};

class HoverController {
public:
  explicit HoverController(const HoverControllerOptions& options = {});
  // dt_s: time since the last call (for the integral); mass_kg including payload.
  AttitudeThrustInput Compute(const MulticopterState& state, double mass_kg,
                              const Eigen::Vector3d& p_ref_W, double yaw_ref_rad, double dt_s);
  void Reset() { integral_.setZero(); }

private:
  HoverControllerOptions options_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
};

}  // namespace magpie::sim
