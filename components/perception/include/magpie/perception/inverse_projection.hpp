// 3D position of a planar object from a single detection: paper, Section "Calculate 3D position
// from a Single Object Detection" (Bähnemann et al., MBZIRC 2017), equations (1)-(6) below.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::perception {

// Two image points u1, u2 (normalised undistorted image vectors u_in = (u_nx, u_ny, 1), any
// scale) of two object points p1, p2 that lie on a plane with normal n_O (camera frame) and are a
// known metric distance l apart. Solves the paper's constraints
//   (1) ||p1 - p2|| = l,              (2) n_O . (p1 - p2) = 0,
//   (3) p1 = lambda1 * l * u1n,       (4) p2 = lambda2 * l * u2n,
//   (5) lambda1 = |n_O.u2n| / || (n_O.u2n) u1n - (n_O.u1n) u2n ||,
//   (6) lambda2 = |n_O.u1n| / || (n_O.u2n) u1n - (n_O.u1n) u2n ||,
// and returns the centre p = (p1 + p2) / 2 (the paper's object centre point).
struct InverseProjection {
  Eigen::Vector3d p1_C = Eigen::Vector3d::Zero();  // [m] camera optical frame
  Eigen::Vector3d p2_C = Eigen::Vector3d::Zero();  // [m]
  Eigen::Vector3d p_C = Eigen::Vector3d::Zero();   // [m] mean of p1 and p2
};

// n_C: object normal in the camera frame, n_O = R_CW * z_W (unit or not). distance_m: l > 0.
// Returns false for degenerate input (u1 parallel to u2, rays parallel to the plane, points
// behind the camera, non-finite values).
bool InverseProject(const Eigen::Vector3d& u1n, const Eigen::Vector3d& u2n,
                    const Eigen::Vector3d& n_C, double distance_m, InverseProjection* out);

// Object normal in the camera frame: n_O = R_CW * z_W = R_WC^T * (0, 0, 1).
inline Eigen::Vector3d ObjectNormalInCamera(const Eigen::Matrix3d& R_WC) {
  return R_WC.transpose() * Eigen::Vector3d::UnitZ();
}

// Camera -> world: p_W = T_WB * T_BC * p_C (MAV pose T_WB from state estimation, camera
// extrinsics T_BC from calibration; paper step 6).
inline Eigen::Vector3d CameraToWorld(const Eigen::Isometry3d& T_WB, const Eigen::Isometry3d& T_BC,
                                     const Eigen::Vector3d& p_C) {
  return T_WB * (T_BC * p_C);
}

}  // namespace magpie::perception
