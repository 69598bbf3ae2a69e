// Pinhole camera with ROS CameraInfo "plumb_bob" (radial-tangential) distortion.
//
// Conventions: pixel coordinates (u, v) with the centre of the top-left pixel at (0, 0), as ROS
// CameraInfo and OpenCV use; camera optical frame C: x right, y down, z forward (metres).
// "Normalised" coordinates are the undistorted image-plane coordinates (x/z, y/z) of the paper's
// perspective projection, Section "Calculate 3D position from a Single Object Detection":
//   u_nx = (u_x - p_x) / f_x,  u_ny = (u_y - p_y) / f_y   (after removing the lens distortion).
#pragma once

#include <string>

#include <Eigen/Core>

namespace magpie::perception {

// Intrinsics as in sensor_msgs/CameraInfo with distortion_model "plumb_bob":
// K = [fx 0 cx; 0 fy cy; 0 0 1], D = [k1 k2 p1 p2 k3].
struct CameraIntrinsics {
  int width = 1024;   // image width [px], > 0
  int height = 768;   // image height [px], > 0
  double fx = 600.0;  // focal length x [px], > 0
  double fy = 600.0;  // focal length y [px], > 0
  double cx = 511.5;  // principal point x [px], finite
  double cy = 383.5;  // principal point y [px], finite
  double k1 = 0.0;    // radial distortion coefficients [-], finite
  double k2 = 0.0;
  double p1 = 0.0;  // tangential distortion coefficients [-], finite
  double p2 = 0.0;
  double k3 = 0.0;

  // Empty if valid, else a message naming the field and the expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// Applies the plumb_bob model to normalised undistorted coordinates (x/z, y/z).
Eigen::Vector2d Distort(const CameraIntrinsics& camera, const Eigen::Vector2d& xy);

// Normalised undistorted coordinates -> pixel (distorted) coordinates.
Eigen::Vector2d NormalizedToPixel(const CameraIntrinsics& camera, const Eigen::Vector2d& xy);

// Pixel (distorted) -> normalised undistorted coordinates. Gauss-Newton on the distortion model
// (more accurate than cv::undistortPoints' fixed 5 fixed-point iterations at the image corners);
// converges to < 1e-12 for any realistic lens. Returns false if it did not converge.
bool PixelToNormalized(const CameraIntrinsics& camera, const Eigen::Vector2d& uv,
                       Eigen::Vector2d* xy);

// Projects a point in the camera optical frame to pixels. Returns false if p_C.z <= 0.
bool ProjectPoint(const CameraIntrinsics& camera, const Eigen::Vector3d& p_C, Eigen::Vector2d* uv);

// Jacobian d(normalised)/d(pixel) of PixelToNormalized at uv (numeric, central differences).
Eigen::Matrix2d PixelToNormalizedJacobian(const CameraIntrinsics& camera,
                                          const Eigen::Vector2d& uv);

// Reads a ROS camera_info YAML (camera_calibration / camera_info_manager format: image_width,
// image_height, camera_matrix.data[9], distortion_model, distortion_coefficients.data[5]).
// Returns an empty string on success, else an error naming the file, the key and the expected
// value.
std::string LoadCameraInfoYaml(const std::string& path, CameraIntrinsics* camera);

}  // namespace magpie::perception
