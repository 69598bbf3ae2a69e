// Camera extrinsics T_BC (optical frame C in body B) from the component's parameters, with
// exactly the convention of the simulator's sim::CameraMountOptions::T_BC() (sim/world):
// nadir mounting (optical x = -y_B: image right = body right, optical y = -x_B: image down =
// body back, optical z = -z_B: looking down), then R_BC = R_nadir * R(roll, pitch, yaw) with
// R = Rz(yaw) * Ry(pitch) * Rx(roll), and the optical centre at p_BC_m in B.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::perception {

inline Eigen::Isometry3d CameraMountT_BC(const Eigen::Vector3d& p_BC_m,
                                         const Eigen::Vector3d& rpy_offset_rad) {
  Eigen::Matrix3d r_nadir;
  r_nadir << 0.0, -1.0, 0.0,  //
      -1.0, 0.0, 0.0,         //
      0.0, 0.0, -1.0;
  const Eigen::Matrix3d r_offset =
      (Eigen::AngleAxisd(rpy_offset_rad.z(), Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(rpy_offset_rad.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rpy_offset_rad.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r_nadir * r_offset;
  t.translation() = p_BC_m;
  return t;
}

}  // namespace magpie::perception
