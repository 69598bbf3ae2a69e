#include "magpie/sim/hover_controller.hpp"

#include <algorithm>
#include <cmath>

#include "check.hpp"

namespace magpie::sim {

std::string HoverControllerOptions::Validate() const {
  internal::Checker c;
  c.Range("kp_xy", kp_xy, 0.0, 20.0);
  c.Range("kd_xy", kd_xy, 0.0, 20.0);
  c.Range("ki_xy", ki_xy, 0.0, 5.0);
  c.Range("kp_z", kp_z, 0.0, 20.0);
  c.Range("kd_z", kd_z, 0.0, 20.0);
  c.Range("ki_z", ki_z, 0.0, 5.0);
  c.Range("max_tilt_rad", max_tilt_rad, 1e-3, 1.0);
  c.Range("max_accel_z_mps2", max_accel_z_mps2, 1e-3, 20.0);
  c.Range("yaw_kp", yaw_kp, 0.0, 10.0);
  c.Range("integral_limit_m_s", integral_limit_m_s, 0.0, 100.0);
  return c.str();
}

HoverController::HoverController(const HoverControllerOptions& options)
    : options_(options.Validate().empty() ? options : HoverControllerOptions()) {}

AttitudeThrustInput HoverController::Compute(const MulticopterState& state, double mass_kg,
                                             const Eigen::Vector3d& p_ref_W, double yaw_ref_rad,
                                             double dt_s) {
  const HoverControllerOptions& o = options_;
  const Eigen::Vector3d e = p_ref_W - state.p_WB;
  if (std::isfinite(dt_s) && dt_s > 0.0 && !state.on_ground) {
    integral_ =
        (integral_ + e * dt_s).cwiseMax(-o.integral_limit_m_s).cwiseMin(o.integral_limit_m_s);
  }
  Eigen::Vector3d a;
  a.head<2>() =
      o.kp_xy * e.head<2>() + o.ki_xy * integral_.head<2>() - o.kd_xy * state.v_WB_W.head<2>();
  a.z() = std::clamp(o.kp_z * e.z() + o.ki_z * integral_.z() - o.kd_z * state.v_WB_W.z(),
                     -o.max_accel_z_mps2, o.max_accel_z_mps2);
  // Limit the tilt by limiting the horizontal acceleration against the vertical one.
  const double az_total = a.z() + kGravity;
  const double max_h = std::tan(o.max_tilt_rad) * az_total;
  const double h = a.head<2>().norm();
  if (h > max_h && h > 0.0) a.head<2>() *= max_h / h;
  const double yaw = RollPitchYawOf(state.q_WB).z();
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Eigen::Vector3d a_h(c * a.x() + s * a.y(), -s * a.x() + c * a.y(), az_total);
  const Eigen::Vector3d f = a_h.normalized();
  AttitudeThrustInput u;
  u.roll_rad = -std::asin(std::clamp(f.y(), -1.0, 1.0));
  u.pitch_rad = std::atan2(f.x(), f.z());
  u.thrust_n = mass_kg * a_h.norm();
  u.yaw_rate_radps = o.yaw_kp * std::remainder(yaw_ref_rad - yaw, 2.0 * 3.14159265358979323846);
  return u;
}

}  // namespace magpie::sim
