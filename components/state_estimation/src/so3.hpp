// Small SO(3) helpers (internal).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace magpie::estimation::so3 {

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Exp map of a rotation vector as a unit quaternion.
inline Eigen::Quaterniond ExpQ(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle < 1e-10) {
    return Eigen::Quaterniond(1.0, 0.5 * theta.x(), 0.5 * theta.y(), 0.5 * theta.z()).normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, theta / angle));
}

// Log map of a unit quaternion as a rotation vector (angle in [0, pi]).
inline Eigen::Vector3d LogQ(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-10) return 2.0 * q.vec();
  return 2.0 * std::atan2(s, q.w()) / s * q.vec();
}

inline double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

inline Eigen::Matrix3d RotZ(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// d atan2(u'_y, u'_x) / d theta for u' = Exp(theta) u at theta = 0 (global perturbation).
inline Eigen::RowVector3d HeadingJacobian(const Eigen::Vector3d& u) {
  const double n2 = u.x() * u.x() + u.y() * u.y();
  const Eigen::RowVector3d dh_du(-u.y() / n2, u.x() / n2, 0.0);
  return dh_du * (-Skew(u));
}

// Yaw of a rotation (ZYX convention): heading of its x axis.
inline double Yaw(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

}  // namespace magpie::estimation::so3
