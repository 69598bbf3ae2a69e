#include "magpie/sim/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

namespace magpie {
namespace sim {
namespace {

constexpr double kMinDepthM = 1e-9;

// g(s) = d(r * radial(r^2)) / dr expressed in s = r^2: 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3.
double RadialSlope(const std::array<double, 5>& d, double s) {
  return 1.0 + s * (3.0 * d[0] + s * (5.0 * d[1] + s * 7.0 * d[4]));
}

// True when g > 0 on [0, s]: g(0) = 1, so check s and the critical points of g inside (0, s)
// (roots of g'(s) = 3 k1 + 10 k2 s + 21 k3 s^2).
bool RadialMonotonicUpTo(const std::array<double, 5>& d, double s) {
  if (RadialSlope(d, s) <= 0.0) return false;
  const double a = 21.0 * d[4];
  const double b = 10.0 * d[1];
  const double c = 3.0 * d[0];
  double roots[2];
  int n = 0;
  if (std::abs(a) < 1e-300) {
    if (std::abs(b) > 1e-300) roots[n++] = -c / b;
  } else {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      roots[n++] = (-b + sq) / (2.0 * a);
      roots[n++] = (-b - sq) / (2.0 * a);
    }
  }
  for (int i = 0; i < n; ++i) {
    if (roots[i] > 0.0 && roots[i] < s && RadialSlope(d, roots[i]) <= 0.0) return false;
  }
  return true;
}

// Angle [rad] between the rays through the left and right image borders at the principal row.
double HorizontalFov(const CameraModel& cam) {
  const Eigen::Vector3d left = cam.Unproject({-0.5, cam.cy}).normalized();
  const Eigen::Vector3d right = cam.Unproject({cam.width - 0.5, cam.cy}).normalized();
  return std::acos(std::clamp(left.dot(right), -1.0, 1.0));
}

}  // namespace

std::string CameraModel::Validate() const {
  std::ostringstream msg;
  if (width < 16 || width > 8192) {
    msg << "CameraModel.width = " << width << ", expected 16..8192 px";
  } else if (height < 16 || height > 8192) {
    msg << "CameraModel.height = " << height << ", expected 16..8192 px";
  } else if (!std::isfinite(fx) || fx <= 0.0) {
    msg << "CameraModel.fx = " << fx << ", expected a finite value > 0 px";
  } else if (!std::isfinite(fy) || fy <= 0.0) {
    msg << "CameraModel.fy = " << fy << ", expected a finite value > 0 px";
  } else if (!std::isfinite(cx) || cx < 0.0 || cx > width - 1.0) {
    msg << "CameraModel.cx = " << cx << ", expected 0.." << width - 1 << " px";
  } else if (!std::isfinite(cy) || cy < 0.0 || cy > height - 1.0) {
    msg << "CameraModel.cy = " << cy << ", expected 0.." << height - 1 << " px";
  } else {
    static const char* kNames[5] = {"k1", "k2", "p1", "p2", "k3"};
    for (int i = 0; i < 5; ++i) {
      if (!std::isfinite(d[i]) || std::abs(d[i]) > 10.0) {
        msg << "CameraModel.d[" << i << "] (" << kNames[i] << ") = " << d[i]
            << ", expected a finite value in -10..10";
        return msg.str();
      }
    }
    // Every image corner must undistort to a point where the radial map is still monotonic,
    // and the inversion must reproduce the corner.
    const double corners[4][2] = {
        {-0.5, -0.5}, {width - 0.5, -0.5}, {-0.5, height - 0.5}, {width - 0.5, height - 0.5}};
    for (const auto& c : corners) {
      const Eigen::Vector2d xy_d((c[0] - cx) / fx, (c[1] - cy) / fy);
      const Eigen::Vector2d xy = Undistort(xy_d);
      const Eigen::Vector2d back = Distort(xy);
      if (!xy.allFinite() || !RadialMonotonicUpTo(d, xy.squaredNorm()) ||
          (back - xy_d).norm() * std::max(fx, fy) > 1e-6) {
        msg << "CameraModel.d = [" << d[0] << ", " << d[1] << ", " << d[2] << ", " << d[3] << ", "
            << d[4] << "]: distortion folds over or is not invertible at image corner (" << c[0]
            << ", " << c[1] << "), expected a monotonic radial mapping over the image";
        return msg.str();
      }
    }
  }
  return msg.str();
}

CameraModel CameraModel::Default(int width, int height) {
  CameraModel cam;
  cam.width = width;
  cam.height = height;
  // Principal point a few pixels off centre, as a real calibration has; it scales with the image.
  cam.cx = 0.5 * width - 0.5 + 0.0035 * width;
  cam.cy = 0.5 * height - 0.5 - 0.0030 * height;
  // Mild barrel distortion (corner displacement ~ -6 % of the radius), small decentering.
  cam.d = {-0.12, 0.02, 2.0e-4, -1.5e-4, 0.0};
  // Solve fx = fy for a 90 deg horizontal FOV by bisection (the FOV falls as fx grows).
  double lo = 0.05 * width;
  double hi = 5.0 * width;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    cam.fx = cam.fy = mid;
    if (HorizontalFov(cam) > kDefaultHorizontalFovRad) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  cam.fx = cam.fy = 0.5 * (lo + hi);
  return cam;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& xy) const {
  const double x = xy.x();
  const double y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  return {x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x),
          y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y};
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& xy_d) const {
  Eigen::Vector2d xy = xy_d;
  for (int iter = 0; iter < 30; ++iter) {
    const double x = xy.x();
    const double y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dradial = d[0] + r2 * (2.0 * d[1] + r2 * 3.0 * d[4]);  // d radial / d r2
    const Eigen::Vector2d f = Distort(xy) - xy_d;
    Eigen::Matrix2d jac;
    jac(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * d[2] * y + 6.0 * d[3] * x;
    jac(0, 1) = 2.0 * x * y * dradial + 2.0 * d[2] * x + 2.0 * d[3] * y;
    jac(1, 0) = jac(0, 1);
    jac(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * d[2] * y + 2.0 * d[3] * x;
    const Eigen::Vector2d step = jac.inverse() * f;
    if (!step.allFinite()) break;
    xy -= step;
    if (step.squaredNorm() < 1e-28) break;
  }
  return xy;
}

Eigen::Vector3d CameraModel::Unproject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = Undistort({(uv.x() - cx) / fx, (uv.y() - cy) / fy});
  return {xy.x(), xy.y(), 1.0};
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p_C) const {
  if (!p_C.allFinite() || p_C.z() <= kMinDepthM) return std::nullopt;
  const Eigen::Vector2d xy(p_C.x() / p_C.z(), p_C.y() / p_C.z());
  if (!RadialMonotonicUpTo(d, xy.squaredNorm())) return std::nullopt;
  const Eigen::Vector2d xy_d = Distort(xy);
  return Eigen::Vector2d(fx * xy_d.x() + cx, fy * xy_d.y() + cy);
}

double CameraModel::MaxUndistortedRadius2() const {
  double hi = 1.0;
  while (RadialMonotonicUpTo(d, hi)) {
    hi *= 2.0;
    if (hi > 1e12) return std::numeric_limits<double>::infinity();
  }
  double lo = 0.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (RadialMonotonicUpTo(d, mid) ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace sim
}  // namespace magpie
