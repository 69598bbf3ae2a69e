#include "magpie/perception/camera_model.hpp"

#include <cmath>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/LU>

namespace magpie::perception {
namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

std::string CameraIntrinsics::Validate() const {
  std::ostringstream err;
  if (width <= 0)
    err << "width=" << width << " expected > 0";
  else if (height <= 0)
    err << "height=" << height << " expected > 0";
  else if (!(fx > 0.0) || !Finite(fx))
    err << "fx=" << fx << " expected finite > 0";
  else if (!(fy > 0.0) || !Finite(fy))
    err << "fy=" << fy << " expected finite > 0";
  else if (!Finite(cx))
    err << "cx=" << cx << " expected finite";
  else if (!Finite(cy))
    err << "cy=" << cy << " expected finite";
  else if (!Finite(k1) || !Finite(k2) || !Finite(p1) || !Finite(p2) || !Finite(k3))
    err << "D=[k1 k2 p1 p2 k3] expected finite";
  return err.str();
}

Eigen::Vector2d Distort(const CameraIntrinsics& c, const Eigen::Vector2d& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  return {x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x),
          y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y};
}

Eigen::Vector2d NormalizedToPixel(const CameraIntrinsics& c, const Eigen::Vector2d& xy) {
  const Eigen::Vector2d d = Distort(c, xy);
  return {c.fx * d.x() + c.cx, c.fy * d.y() + c.cy};
}

bool PixelToNormalized(const CameraIntrinsics& c, const Eigen::Vector2d& uv, Eigen::Vector2d* xy) {
  const Eigen::Vector2d target((uv.x() - c.cx) / c.fx, (uv.y() - c.cy) / c.fy);
  Eigen::Vector2d x = target;  // initial guess: no distortion
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d r = Distort(c, x) - target;
    if (r.squaredNorm() < 1e-26) {
      *xy = x;
      return true;
    }
    // Analytic Jacobian of Distort().
    const double px = x.x(), py = x.y();
    const double r2 = px * px + py * py;
    const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    const double dradial_dr2 = c.k1 + r2 * (2.0 * c.k2 + 3.0 * r2 * c.k3);
    Eigen::Matrix2d j;
    j(0, 0) = radial + 2.0 * px * px * dradial_dr2 + 2.0 * c.p1 * py + 6.0 * c.p2 * px;
    j(0, 1) = 2.0 * px * py * dradial_dr2 + 2.0 * c.p1 * px + 2.0 * c.p2 * py;
    j(1, 0) = 2.0 * px * py * dradial_dr2 + 2.0 * c.p1 * px + 2.0 * c.p2 * py;
    j(1, 1) = radial + 2.0 * py * py * dradial_dr2 + 6.0 * c.p1 * py + 2.0 * c.p2 * px;
    if (!std::isfinite(j.determinant()) || std::abs(j.determinant()) < 1e-12) return false;
    x -= j.inverse() * r;
    if (!x.allFinite()) return false;
  }
  const bool ok = (Distort(c, x) - target).squaredNorm() < 1e-20;
  if (ok) *xy = x;
  return ok;
}

bool ProjectPoint(const CameraIntrinsics& camera, const Eigen::Vector3d& p_C, Eigen::Vector2d* uv) {
  if (!(p_C.z() > 0.0)) return false;
  *uv = NormalizedToPixel(camera, p_C.head<2>() / p_C.z());
  return uv->allFinite();
}

Eigen::Matrix2d PixelToNormalizedJacobian(const CameraIntrinsics& camera,
                                          const Eigen::Vector2d& uv) {
  constexpr double kStepPx = 0.5;
  Eigen::Matrix2d j;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d step = Eigen::Vector2d::Zero();
    step[k] = kStepPx;
    Eigen::Vector2d plus, minus;
    if (!PixelToNormalized(camera, uv + step, &plus) ||
        !PixelToNormalized(camera, uv - step, &minus)) {
      j.setZero();
      j(0, 0) = 1.0 / camera.fx;
      j(1, 1) = 1.0 / camera.fy;
      return j;
    }
    j.col(k) = (plus - minus) / (2.0 * kStepPx);
  }
  return j;
}

std::string LoadCameraInfoYaml(const std::string& path, CameraIntrinsics* camera) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    return path + ": cannot parse YAML: " + e.what();
  }
  auto read_list = [&](const char* key, size_t n, std::vector<double>* out) -> std::string {
    const YAML::Node node = root[key];
    if (!node) return path + ": key '" + key + "' missing";
    const YAML::Node data = node.IsMap() ? node["data"] : node;
    if (!data || !data.IsSequence() || data.size() != n) {
      return path + ": key '" + key + ".data' expected a list of " + std::to_string(n) + " numbers";
    }
    out->clear();
    try {
      for (const auto& v : data) out->push_back(v.as<double>());
    } catch (const std::exception&) {
      return path + ": key '" + key + ".data' expected numbers";
    }
    return "";
  };
  CameraIntrinsics c;
  try {
    if (!root["image_width"]) return path + ": key 'image_width' missing";
    if (!root["image_height"]) return path + ": key 'image_height' missing";
    c.width = root["image_width"].as<int>();
    c.height = root["image_height"].as<int>();
  } catch (const std::exception&) {
    return path + ": keys 'image_width'/'image_height' expected positive integers";
  }
  std::vector<double> k, d;
  if (std::string e = read_list("camera_matrix", 9, &k); !e.empty()) return e;
  if (root["distortion_model"]) {
    const std::string model = root["distortion_model"].as<std::string>("");
    if (model != "plumb_bob") {
      return path + ": key 'distortion_model' is '" + model + "', expected 'plumb_bob'";
    }
  }
  const YAML::Node dnode = root["distortion_coefficients"];
  if (dnode) {
    const YAML::Node data = dnode.IsMap() ? dnode["data"] : dnode;
    if (!data || !data.IsSequence() || (data.size() != 5 && data.size() != 0)) {
      return path + ": key 'distortion_coefficients.data' expected a list of 5 numbers " +
             "[k1 k2 p1 p2 k3]";
    }
    if (data.size() == 5) {
      if (std::string e = read_list("distortion_coefficients", 5, &d); !e.empty()) return e;
    }
  }
  if (d.empty()) d.assign(5, 0.0);
  if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
    return path + ": key 'camera_matrix.data' expected [fx 0 cx 0 fy cy 0 0 1]";
  }
  c.fx = k[0];
  c.cx = k[2];
  c.fy = k[4];
  c.cy = k[5];
  c.k1 = d[0];
  c.k2 = d[1];
  c.p1 = d[2];
  c.p2 = d[3];
  c.k3 = d[4];
  if (std::string e = c.Validate(); !e.empty()) return path + ": " + e;
  *camera = c;
  return "";
}

}  // namespace magpie::perception
