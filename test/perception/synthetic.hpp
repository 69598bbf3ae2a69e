// Synthetic test images with exact geometry: every pixel's coverage by an object is computed by
// supersampling the pixel, un-distorting each sample with the camera model, intersecting its ray
// with the object's plane and testing the object's outline there (anti-aliased by construction).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "magpie/perception/camera_model.hpp"

namespace magpie::perception::testing {

enum class Outline { kDisc, kSquare, kEllipse, kTriangle };

struct SceneObject {
  Outline outline = Outline::kDisc;
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();  // on a horizontal plane z = center_W.z
  double size_m = 0.2;   // disc diameter, square side, ellipse major axis, triangle side
  double aspect = 1.0;   // ellipse: minor / major
  double yaw_rad = 0.0;  // rotation of the outline about z_W
  cv::Vec3b rgb{200, 30, 30};
};

inline bool Inside(const SceneObject& o, const Eigen::Vector2d& d) {
  const double c = std::cos(o.yaw_rad), s = std::sin(o.yaw_rad);
  const double x = c * d.x() + s * d.y(), y = -s * d.x() + c * d.y();
  const double h = 0.5 * o.size_m;
  switch (o.outline) {
    case Outline::kDisc:
      return x * x + y * y <= h * h;
    case Outline::kSquare:
      return std::abs(x) <= h && std::abs(y) <= h;
    case Outline::kEllipse: {
      const double b = h * o.aspect;
      return (x * x) / (h * h) + (y * y) / (b * b) <= 1.0;
    }
    case Outline::kTriangle: {
      // Equilateral, centroid at origin, side size_m.
      const double r = o.size_m / std::sqrt(3.0);
      for (int k = 0; k < 3; ++k) {
        const double a = 2.0 * M_PI * k / 3.0;
        if (x * std::cos(a) + y * std::sin(a) > 0.5 * r) return false;
      }
      return true;
    }
  }
  return false;
}

// Renders objects over a background colour with Gaussian noise (std noise_std, fixed seed).
inline cv::Mat Render(const CameraIntrinsics& cam, const Eigen::Isometry3d& T_WC,
                      const std::vector<SceneObject>& objects, cv::Vec3b background,
                      double noise_std, std::uint32_t seed, int supersample = 6) {
  cv::Mat img(cam.height, cam.width, CV_8UC3);
  cv::Mat acc(cam.height, cam.width, CV_64FC3,
              cv::Scalar(background[0], background[1], background[2]));
  const Eigen::Isometry3d T_CW = T_WC.inverse();
  for (const SceneObject& o : objects) {
    // Pixel bounding box from the projected outline (a circle bounding any shape).
    double u0 = 1e18, v0 = 1e18, u1 = -1e18, v1 = -1e18;
    bool visible = false;
    for (int k = 0; k < 64; ++k) {
      const double a = 2.0 * M_PI * k / 64.0;
      const Eigen::Vector3d p_W =
          o.center_W + 0.75 * o.size_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
      Eigen::Vector2d uv;
      if (!ProjectPoint(cam, T_CW * p_W, &uv)) continue;
      visible = true;
      u0 = std::min(u0, uv.x());
      u1 = std::max(u1, uv.x());
      v0 = std::min(v0, uv.y());
      v1 = std::max(v1, uv.y());
    }
    if (!visible) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(u0)) - 2);
    const int y0 = std::max(0, static_cast<int>(std::floor(v0)) - 2);
    const int x1 = std::min(cam.width - 1, static_cast<int>(std::ceil(u1)) + 2);
    const int y1 = std::min(cam.height - 1, static_cast<int>(std::ceil(v1)) + 2);
    const Eigen::Vector3d origin = T_WC.translation();
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        int hits = 0;
        for (int sy = 0; sy < supersample; ++sy) {
          for (int sx = 0; sx < supersample; ++sx) {
            const Eigen::Vector2d uv(x - 0.5 + (sx + 0.5) / supersample,
                                     y - 0.5 + (sy + 0.5) / supersample);
            Eigen::Vector2d xy;
            if (!PixelToNormalized(cam, uv, &xy)) continue;
            const Eigen::Vector3d ray = T_WC.linear() * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
            if (std::abs(ray.z()) < 1e-12) continue;
            const double t = (o.center_W.z() - origin.z()) / ray.z();
            if (t <= 0) continue;
            const Eigen::Vector3d hit = origin + t * ray;
            if (Inside(o, (hit - o.center_W).head<2>())) ++hits;
          }
        }
        if (hits == 0) continue;
        const double a = static_cast<double>(hits) / (supersample * supersample);
        cv::Vec3d& px = acc.at<cv::Vec3d>(y, x);
        for (int c = 0; c < 3; ++c) px[c] = (1.0 - a) * px[c] + a * o.rgb[c];
      }
    }
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_std);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const cv::Vec3d& a = acc.at<cv::Vec3d>(y, x);
      cv::Vec3b& out = img.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        const double v = a[c] + (noise_std > 0 ? noise(rng) : 0.0);
        out[c] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return img;
}

// Camera pose looking down from altitude_m with roll/pitch tilt [rad]: body FLU at p_WB with
// R_WB from roll, pitch, yaw; camera optical frame pointing down (T_BC: x_C = -y_B, y_C = -x_B,
// z_C = -z_B).
inline Eigen::Isometry3d DownwardT_BC() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  return t;
}

inline Eigen::Isometry3d BodyPose(const Eigen::Vector3d& p_WB, double roll, double pitch,
                                  double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = p_WB;
  return t;
}

// A ground point that projects to pixel uv for camera pose T_WC, on plane z = z_plane.
inline Eigen::Vector3d GroundPointAtPixel(const CameraIntrinsics& cam,
                                          const Eigen::Isometry3d& T_WC, const Eigen::Vector2d& uv,
                                          double z_plane) {
  Eigen::Vector2d xy;
  PixelToNormalized(cam, uv, &xy);
  const Eigen::Vector3d ray = T_WC.linear() * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
  const double t = (z_plane - T_WC.translation().z()) / ray.z();
  return T_WC.translation() + t * ray;
}

}  // namespace magpie::perception::testing
