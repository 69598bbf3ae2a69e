// Camera mounting on the body from a flight over surveyed discs (issue 17, "Calibration with
// Ceres"): the rotation and translation of the camera's optical frame C in the body frame B
// (object_detection's camera_rpy_offset_rad and camera_position_B_m, the convention of
// perception::CameraMountT_BC) by non-linear least squares over reprojection residuals with a
// robust loss. Pure: Eigen and Ceres, no DDS (the flight log is read by flight_log.hpp).
//
// Frames: W world (ENU), B body (FLU, the odometry's child frame), C optical (x right, y down,
// z along the view). Pixels are undistorted (the pinhole of the camera's K).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::calibration {

struct Pinhole {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // px
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const {
    return {fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy};
  }
};

// The parameters object_detection reads: optical centre in B [m] and the roll/pitch/yaw of R_BC
// relative to the nadir mounting [rad] (perception::CameraMountT_BC).
struct CameraMount {
  Eigen::Vector3d p_BC_m{0.10, 0.0, -0.10};
  Eigen::Vector3d rpy_offset_rad = Eigen::Vector3d::Zero();
};

Eigen::Isometry3d MountT_BC(const CameraMount& m);
// The inverse of MountT_BC's rotation: the rpy offset of a rotation R_BC (yaw, pitch in
// (-pi/2, pi/2), roll: Z-Y-X Euler angles of R_nadir^T R_BC).
Eigen::Vector3d RpyOffsetOf(const Eigen::Matrix3d& R_BC);
// The angle between two rotations [rad].
double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// One surveyed disc seen in one image.
struct Sighting {
  int64_t stamp_ns = 0;           // the image's exposure
  Eigen::Vector2d uv_px;          // undistorted pixel of the disc's centre
  Eigen::Isometry3d T_WB;         // the body pose at exposure (the state estimate)
  Eigen::Vector3d p_W_m;          // the surveyed centre of the disc's top face in W
  int disc = -1;                  // index in the survey
};

struct MountSolveOptions {
  double huber_px = 2.0;             // robust loss: quadratic within this residual [px]
  double inlier_px = 6.0;            // a residual below this after the solve is an inlier [px]
  int max_iterations = 100;
  bool estimate_translation = true;  // false: only the rotation (p_BC_m kept)
};

struct MountSolveResult {
  CameraMount mount;
  int sightings = 0;
  int inliers = 0;                        // residual norm below inlier_px after the solve
  double rms_before_px = 0.0;             // over all sightings, at the initial mount
  double rms_after_px = 0.0;              // over the inliers, at the solution
  Eigen::Vector3d rotation_sigma_rad = Eigen::Vector3d::Constant(-1.0);  // 1-sigma, about B's axes
  Eigen::Vector3d translation_sigma_m = Eigen::Vector3d::Constant(-1.0);  // (-1: not computed)
  std::string report;                     // Ceres' brief report
};

// Solves for the mount from `initial`. False with `error` when there are fewer than 10 sightings,
// a sighting is behind the camera at the initial mount, or Ceres fails.
bool SolveCameraMount(const std::vector<Sighting>& sightings, const Pinhole& camera,
                      const CameraMount& initial, const MountSolveOptions& options,
                      MountSolveResult* result, std::string* error);

// The pixel where a point of W appears at the mount T_BC and body pose T_WB; false when it is
// behind the camera.
bool Reproject(const Pinhole& camera, const Eigen::Isometry3d& T_BC, const Eigen::Isometry3d& T_WB,
               const Eigen::Vector3d& p_W, Eigen::Vector2d* uv);

// A surveyed disc.
struct SurveyedDisc {
  std::string color;
  Eigen::Vector3d p_W_m;  // centre of the top face in W [m]
};

// A detection in one image, before it is matched to the survey.
struct Detection {
  int64_t stamp_ns = 0;
  std::string color;
  Eigen::Vector2d uv_px;  // undistorted
};

struct AssociationOptions {
  double gate_px = 80.0;          // the surveyed disc must reproject within this [px]
  double ambiguity_ratio = 2.0;   // and the second-nearest of its colour this many times farther
};

// Each detection to the surveyed disc of its colour that reprojects nearest at `mount`, if within
// the gate and unambiguous; the rest are counted in *unmatched. `poses[i]` is the body pose at
// detections[i]'s exposure.
std::vector<Sighting> Associate(const std::vector<Detection>& detections,
                                const std::vector<Eigen::Isometry3d>& poses,
                                const std::vector<SurveyedDisc>& survey, const Pinhole& camera,
                                const CameraMount& mount, const AssociationOptions& options,
                                int* unmatched);

}  // namespace magpie::calibration
