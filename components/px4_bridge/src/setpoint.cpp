#include "magpie/px4/setpoint.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/px4_defs.hpp"

namespace magpie::px4 {

std::string ThrustMapping::Validate() const {
  std::ostringstream e;
  if (!(hover_thrust >= 0.05 && hover_thrust <= 0.95)) {
    e << "hover_thrust = " << hover_thrust << ", expected [0.05, 0.95]";
  } else if (!(hover_thrust_n > 0.0 && hover_thrust_n <= 1000.0)) {
    e << "hover_thrust_n = " << hover_thrust_n << ", expected (0, 1000] N";
  }
  return e.str();
}

double ThrustMapping::Normalise(double thrust_n) const {
  return std::clamp(hover_thrust * thrust_n / hover_thrust_n, 0.0, 1.0);
}

double ThrustMapping::Newtons(double normalised) const {
  return std::clamp(normalised, 0.0, 1.0) * hover_thrust_n / hover_thrust;
}

bool IsValid(const AttitudeThrust& c) {
  return std::isfinite(c.roll_rad) && std::isfinite(c.pitch_rad) &&
         std::isfinite(c.yaw_rate_radps) && std::isfinite(c.thrust_n) && c.thrust_n >= 0.0 &&
         std::abs(c.roll_rad) < M_PI_2 && std::abs(c.pitch_rad) < M_PI_2;
}

AttitudeSetpoint ToAttitudeSetpoint(const AttitudeThrust& c, double yaw_ref_enu_rad,
                                    const ThrustMapping& mapping) {
  const Eigen::Quaterniond q_enu = QuaternionFromEulerZyx(c.roll_rad, c.pitch_rad, yaw_ref_enu_rad);
  const Eigen::Quaterniond q_ned = AttitudeEnuFluToNedFrd(q_enu);
  const Eigen::Vector3d euler = EulerZyxOf(q_ned);
  AttitudeSetpoint s;
  s.roll_body = static_cast<float>(euler.x());
  s.pitch_body = static_cast<float>(euler.y());
  s.yaw_body = static_cast<float>(euler.z());
  s.yaw_sp_move_rate = static_cast<float>(YawRateEnuToNed(c.yaw_rate_radps));
  s.q_d = ToPx4Quaternion(q_ned);
  s.thrust_body = {0.0f, 0.0f, static_cast<float>(-mapping.Normalise(c.thrust_n))};
  return s;
}

DecodedSetpoint FromAttitudeSetpoint(const AttitudeSetpoint& s, const ThrustMapping& mapping) {
  DecodedSetpoint d;
  for (float v : s.q_d) {
    if (!std::isfinite(v)) return d;
  }
  for (float v : s.thrust_body) {
    if (!std::isfinite(v)) return d;
  }
  if (!std::isfinite(s.yaw_sp_move_rate)) return d;
  const Eigen::Quaterniond q = FromPx4Quaternion(s.q_d);
  if (std::abs(q.norm() - 1.0) > 1e-3) return d;
  if (s.thrust_body[2] > 0.0f) return d;
  const Eigen::Vector3d euler = EulerZyxOf(AttitudeNedFrdToEnuFlu(q));
  d.roll_rad = euler.x();
  d.pitch_rad = euler.y();
  d.yaw_rad = euler.z();
  d.yaw_rate_ff_radps = YawRateNedToEnu(s.yaw_sp_move_rate);
  d.thrust_normalised = std::clamp(-static_cast<double>(s.thrust_body[2]), 0.0, 1.0);
  d.thrust_n = mapping.Newtons(d.thrust_normalised);
  d.valid = true;
  return d;
}

double YawReference(double measured_yaw_enu_rad, double age_s, double yaw_rate_radps,
                    double max_age_s) {
  return WrapPi(measured_yaw_enu_rad + yaw_rate_radps * std::clamp(age_s, 0.0, max_age_s));
}

}  // namespace magpie::px4
