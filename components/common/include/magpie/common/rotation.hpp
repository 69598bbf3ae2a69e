// Roll, pitch, yaw (Z-Y-X Euler angles: yaw about z, then pitch about y, then roll about x) of a
// rotation, and back. Any right-handed frame pair: ENU/FLU (the world and body) or NED/FRD (PX4).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::common {

// {roll, pitch, yaw} in rad; pitch in [-pi/2, pi/2]. The quaternion is normalised first.
inline Eigen::Vector3d EulerZyxOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return {roll, pitch, yaw};
}

inline Eigen::Quaterniond QuaternionFromEulerZyx(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

}  // namespace magpie::common
