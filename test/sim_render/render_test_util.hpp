// Helpers shared by the renderer's tests.
#pragma once

#include <cstring>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace magpie::sim::render_test {

// Downward camera at p_W, x_C = east, y_C = south, z_C = down, then tilted about x_C, and the
// whole turned by yaw about the world's z.
inline Eigen::Isometry3d DownPose(const Eigen::Vector3d& p_W, double tilt_rad = 0.0,
                                  double yaw_rad = 0.0) {
  Eigen::Matrix3d R_WC;
  R_WC << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_WC *
               Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = p_W;
  return T;
}

// Same size, type and bytes.
inline bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

}  // namespace magpie::sim::render_test
