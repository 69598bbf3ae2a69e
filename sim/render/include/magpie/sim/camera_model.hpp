// Pinhole camera with plumb_bob (radial-tangential) distortion, as in a ROS sensor_msgs/CameraInfo.
//
// Frames: the camera optical frame C has z forward (along the optical axis), x right and y down
// in the image. Pixel coordinates follow OpenCV: the centre of pixel (col, row) is at (u, v) =
// (col, row); pixel (0, 0) covers [-0.5, 0.5] x [-0.5, 0.5].
//
// Model (OpenCV / ROS plumb_bob), for a point p_C = (X, Y, Z) with Z > 0:
//   x = X / Z, y = Y / Z, r2 = x^2 + y^2
//   radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy
#ifndef MAGPIE_SIM_CAMERA_MODEL_HPP_
#define MAGPIE_SIM_CAMERA_MODEL_HPP_

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>

namespace magpie {
namespace sim {

struct CameraModel {
  int width = 1024;   // image width [px], 16..8192
  int height = 768;   // image height [px], 16..8192
  double fx = 550.0;  // focal length along x [px], > 0
  double fy = 550.0;  // focal length along y [px], > 0
  double cx = 512.0;  // principal point x [px], inside the image
  double cy = 384.0;  // principal point y [px], inside the image
  // plumb_bob coefficients in ROS CameraInfo order: k1, k2, p1, p2, k3 (dimensionless), each
  // |value| <= 10; the radial mapping must be monotonic over the image (no fold-over).
  std::array<double, 5> d = {0.0, 0.0, 0.0, 0.0, 0.0};

  // Empty when valid, otherwise a message naming the first bad field and its expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }

  // The factory used by the simulator: a Chameleon3-like downward camera with a 90 deg
  // horizontal field of view (measured through the distortion, across the full image width),
  // square pixels, a principal point slightly off centre and mild barrel distortion. The same
  // lens is assumed for every resolution, so 2048x1536 has exactly twice the focal length of
  // 1024x768. Any size 16..8192 is accepted; the vertical FOV follows from the aspect ratio.
  static CameraModel Default(int width = 1024, int height = 768);

  // Horizontal field of view [rad] in the Default() factory.
  static constexpr double kDefaultHorizontalFovRad = 1.5707963267948966;  // 90 deg

  // Pixel of a point in the optical frame; nullopt when Z <= 1e-9 m, a coordinate is not finite,
  // or the point lies beyond the radius where the radial distortion folds over (the model is not
  // invertible there). The pixel may lie outside the image; callers check the bounds.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const;

  // Applies the distortion to normalized undistorted coordinates (x, y) -> (x_d, y_d).
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy) const;
  // Inverts Distort() by Newton iterations (converges to ~1e-12 within the image).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xy_d) const;

  // Ray through a pixel: (x, y, 1) in the optical frame (not unit length), so that
  // Project(Unproject(uv) * Z) == uv for any depth Z > 0.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv) const;

  // Largest squared normalized radius x^2 + y^2 for which the radial distortion is monotonic
  // (d(r radial)/dr > 0); +infinity when it never folds over.
  double MaxUndistortedRadius2() const;

  bool operator==(const CameraModel& o) const {
    return width == o.width && height == o.height && fx == o.fx && fy == o.fy && cx == o.cx &&
           cy == o.cy && d == o.d;
  }
  bool operator!=(const CameraModel& o) const { return !(*this == o); }
};

}  // namespace sim
}  // namespace magpie

#endif  // MAGPIE_SIM_CAMERA_MODEL_HPP_
