// ENU/FLU (magpie: world W east-north-up, body B forward-left-up) <-> NED/FRD (PX4: world
// north-east-down, body forward-right-down), done once, here. Every conversion between magpie
// and PX4 goes through these functions (tested per axis in test/px4/frames_test.cpp).
//
//   vectors in the world:  ned = (e_n, e_e, -e_u)        = R_NE * enu,   R_NE = [0 1 0; 1 0 0; 0 0 -1]
//   vectors in the body:   frd = (f, -l, -u)             = R_DB * flu,   R_DB = diag(1, -1, -1)
//   attitudes:             q_NED_FRD = q_NE * q_ENU_FLU * q_BD   (q_BD = q_DB^-1 = q_DB, pi about x)
//   ZYX Euler angles:      roll_ned = roll_enu, pitch_ned = -pitch_enu, yaw_ned = pi/2 - yaw_enu
//   yaw rates:             about down = -(about up)
// PX4 quaternions are (w, x, y, z) float[4], Hamilton, rotating body vectors into the world.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::px4 {

Eigen::Vector3d EnuToNed(const Eigen::Vector3d& v_enu);
Eigen::Vector3d NedToEnu(const Eigen::Vector3d& v_ned);
Eigen::Vector3d FluToFrd(const Eigen::Vector3d& v_flu);
Eigen::Vector3d FrdToFlu(const Eigen::Vector3d& v_frd);

// Attitude of the body in the world: q_ENU_FLU (magpie's q_WB) <-> q_NED_FRD (PX4's q).
Eigen::Quaterniond AttitudeEnuFluToNedFrd(const Eigen::Quaterniond& q_enu_flu);
Eigen::Quaterniond AttitudeNedFrdToEnuFlu(const Eigen::Quaterniond& q_ned_frd);

// Heading: ENU yaw (from east, counter-clockwise) <-> NED yaw (from north, clockwise), wrapped
// to (-pi, pi].
double YawEnuToNed(double yaw_enu_rad);
double YawNedToEnu(double yaw_ned_rad);
// Yaw rate about world up <-> about world down.
inline double YawRateEnuToNed(double r) { return -r; }
inline double YawRateNedToEnu(double r) { return -r; }

// Wraps an angle to (-pi, pi].
double WrapPi(double a);

// ZYX Euler angles [roll, pitch, yaw] of a rotation (q = Rz(yaw) Ry(pitch) Rx(roll)), any frame
// pair; and back.
Eigen::Vector3d EulerZyxOf(const Eigen::Quaterniond& q);
Eigen::Quaterniond QuaternionFromEulerZyx(double roll, double pitch, double yaw);

// PX4's float[4] (w, x, y, z) <-> Eigen.
std::array<float, 4> ToPx4Quaternion(const Eigen::Quaterniond& q);
Eigen::Quaterniond FromPx4Quaternion(const std::array<float, 4>& q);

}  // namespace magpie::px4
