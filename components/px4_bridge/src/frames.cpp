#include "magpie/px4/frames.hpp"

#include "magpie/common/rotation.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::px4 {
namespace {

// Rotation taking ENU vectors to NED: swaps x and y and negates z (a proper rotation: pi about
// the (1, 1, 0)/sqrt(2) axis).
const Eigen::Quaterniond& QNedFromEnu() {
  static const Eigen::Quaterniond q = [] {
    Eigen::Matrix3d r;
    r << 0, 1, 0, 1, 0, 0, 0, 0, -1;
    return Eigen::Quaterniond(r).normalized();
  }();
  return q;
}

// Rotation taking FRD vectors to FLU (and back: pi about x is its own inverse).
const Eigen::Quaterniond& QFluFromFrd() {
  static const Eigen::Quaterniond q(0.0, 1.0, 0.0, 0.0);
  return q;
}

}  // namespace

Eigen::Vector3d EnuToNed(const Eigen::Vector3d& v) { return {v.y(), v.x(), -v.z()}; }
Eigen::Vector3d NedToEnu(const Eigen::Vector3d& v) { return {v.y(), v.x(), -v.z()}; }
Eigen::Vector3d FluToFrd(const Eigen::Vector3d& v) { return {v.x(), -v.y(), -v.z()}; }
Eigen::Vector3d FrdToFlu(const Eigen::Vector3d& v) { return {v.x(), -v.y(), -v.z()}; }

Eigen::Quaterniond AttitudeEnuFluToNedFrd(const Eigen::Quaterniond& q_enu_flu) {
  return (QNedFromEnu() * q_enu_flu * QFluFromFrd()).normalized();
}

Eigen::Quaterniond AttitudeNedFrdToEnuFlu(const Eigen::Quaterniond& q_ned_frd) {
  return (QNedFromEnu().conjugate() * q_ned_frd * QFluFromFrd().conjugate()).normalized();
}

double WrapPi(double a) {
  if (!std::isfinite(a)) return a;
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

double YawEnuToNed(double yaw_enu_rad) { return WrapPi(M_PI_2 - yaw_enu_rad); }
double YawNedToEnu(double yaw_ned_rad) { return WrapPi(M_PI_2 - yaw_ned_rad); }

Eigen::Vector3d EulerZyxOf(const Eigen::Quaterniond& q) { return common::EulerZyxOf(q); }

Eigen::Quaterniond QuaternionFromEulerZyx(double roll, double pitch, double yaw) {
  return common::QuaternionFromEulerZyx(roll, pitch, yaw);
}

std::array<float, 4> ToPx4Quaternion(const Eigen::Quaterniond& q) {
  return {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
          static_cast<float>(q.z())};
}

Eigen::Quaterniond FromPx4Quaternion(const std::array<float, 4>& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
}

}  // namespace magpie::px4
