#include "magpie/camera/camera_calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace magpie::camera {
namespace {

struct Reader {
  std::string source;
  std::string* error;
  bool Fail(const YAML::Node& n, const std::string& key, const std::string& what,
            const std::string& got) {
    const int line = n.IsDefined() ? n.Mark().line + 1 : 0;
    *error = source + (line > 0 ? ":" + std::to_string(line) : "") + ": " + key + ": expected " +
             what + ", got " + got;
    return false;
  }
  bool Number(const YAML::Node& n, const std::string& key, double* out) {
    try {
      *out = n.as<double>();
    } catch (const YAML::Exception&) {
      return Fail(n, key, "a number", n.IsScalar() ? "'" + n.Scalar() + "'" : "a non-scalar");
    }
    if (!std::isfinite(*out)) return Fail(n, key, "a finite number", n.Scalar());
    return true;
  }
  // A ROS matrix: {rows: R, cols: C, data: [R*C numbers]}.
  bool Matrix(const YAML::Node& root, const std::string& key, int rows, int cols,
              std::vector<double>* out) {
    const YAML::Node m = root[key];
    if (!m) return Fail(root, key, "a matrix {rows, cols, data}", "nothing");
    if (!m.IsMap() || !m["data"] || !m["data"].IsSequence()) {
      return Fail(m, key, "a matrix {rows, cols, data}", "something else");
    }
    double r = 0, c = 0;
    if (!Number(m["rows"], key + ".rows", &r) || !Number(m["cols"], key + ".cols", &c)) return false;
    if ((rows > 0 && r != rows) || (cols > 0 && c != cols) || r < 1 || c < 0) {
      std::ostringstream want;
      want << (rows > 0 ? std::to_string(rows) : "1") << " x " << (cols > 0 ? std::to_string(cols) : "n");
      std::ostringstream got;
      got << r << " x " << c;
      return Fail(m, key, want.str(), got.str());
    }
    if (m["data"].size() != static_cast<size_t>(r * c)) {
      return Fail(m["data"], key + ".data", std::to_string(static_cast<int>(r * c)) + " numbers",
                  std::to_string(m["data"].size()));
    }
    out->clear();
    for (size_t i = 0; i < m["data"].size(); ++i) {
      double v = 0;
      if (!Number(m["data"][i], key + ".data[" + std::to_string(i) + "]", &v)) return false;
      out->push_back(v);
    }
    return true;
  }
};

}  // namespace

bool ParseCameraCalibration(const std::string& yaml, const std::string& source,
                            CameraCalibration* out, std::string* error) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    *error = source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg;
    return false;
  }
  Reader r{source, error};
  if (!root.IsMap()) return r.Fail(root, "(top level)", "a camera_info map", "something else");
  CameraCalibration c;
  double w = 0, h = 0;
  if (!root["image_width"]) return r.Fail(root, "image_width", "the image width in px", "nothing");
  if (!root["image_height"]) return r.Fail(root, "image_height", "the image height in px", "nothing");
  if (!r.Number(root["image_width"], "image_width", &w) ||
      !r.Number(root["image_height"], "image_height", &h)) {
    return false;
  }
  if (w < 1 || w > 65535 || w != std::floor(w)) {
    return r.Fail(root["image_width"], "image_width", "an integer in [1, 65535] px", root["image_width"].Scalar());
  }
  if (h < 1 || h > 65535 || h != std::floor(h)) {
    return r.Fail(root["image_height"], "image_height", "an integer in [1, 65535] px", root["image_height"].Scalar());
  }
  c.width = static_cast<uint32_t>(w);
  c.height = static_cast<uint32_t>(h);
  if (root["camera_name"]) c.camera_name = root["camera_name"].as<std::string>("");
  if (root["distortion_model"]) c.distortion_model = root["distortion_model"].as<std::string>("");
  if (c.distortion_model != "plumb_bob" && c.distortion_model != "rational_polynomial" &&
      c.distortion_model != "equidistant") {
    return r.Fail(root["distortion_model"], "distortion_model",
                  "plumb_bob, rational_polynomial or equidistant", "'" + c.distortion_model + "'");
  }
  std::vector<double> v;
  if (!r.Matrix(root, "camera_matrix", 3, 3, &v)) return false;
  std::copy(v.begin(), v.end(), c.k.begin());
  if (!(c.k[0] > 0) || !(c.k[4] > 0)) {
    return r.Fail(root["camera_matrix"], "camera_matrix", "fx > 0 and fy > 0 (data[0], data[4])",
                  std::to_string(c.k[0]) + ", " + std::to_string(c.k[4]));
  }
  if (c.k[2] < 0 || c.k[2] > c.width || c.k[5] < 0 || c.k[5] > c.height) {
    return r.Fail(root["camera_matrix"], "camera_matrix", "a principal point inside the image",
                  std::to_string(c.k[2]) + ", " + std::to_string(c.k[5]));
  }
  if (!r.Matrix(root, "distortion_coefficients", 1, 0, &c.d)) return false;
  const size_t need = c.distortion_model == "plumb_bob" ? 5 : c.distortion_model == "equidistant" ? 4 : 8;
  if (c.d.size() != need) {
    return r.Fail(root["distortion_coefficients"], "distortion_coefficients",
                  std::to_string(need) + " coefficients for " + c.distortion_model,
                  std::to_string(c.d.size()));
  }
  if (root["rectification_matrix"]) {
    if (!r.Matrix(root, "rectification_matrix", 3, 3, &v)) return false;
    std::copy(v.begin(), v.end(), c.r.begin());
  }
  if (root["projection_matrix"]) {
    if (!r.Matrix(root, "projection_matrix", 3, 4, &v)) return false;
    std::copy(v.begin(), v.end(), c.p.begin());
  } else {  // monocular: P = [K | 0]
    c.p = {c.k[0], c.k[1], c.k[2], 0, c.k[3], c.k[4], c.k[5], 0, c.k[6], c.k[7], c.k[8], 0};
  }
  *out = c;
  return true;
}

bool LoadCameraCalibration(const std::string& path, CameraCalibration* out, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    *error = path + ": cannot open the camera calibration file";
    return false;
  }
  std::stringstream text;
  text << f.rdbuf();
  return ParseCameraCalibration(text.str(), path, out, error);
}

std::string CameraCalibrationYaml(const CameraCalibration& c) {
  std::ostringstream s;
  // The shortest text that reads back as the same double.
  auto number = [](double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
  };
  auto matrix = [&s, &number](const char* name, int rows, int cols, const double* data) {
    s << name << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: [";
    for (int i = 0; i < rows * cols; ++i) s << (i ? ", " : "") << number(data[i]);
    s << "]\n";
  };
  s << "image_width: " << c.width << "\nimage_height: " << c.height << "\ncamera_name: "
    << (c.camera_name.empty() ? "camera" : c.camera_name) << "\n";
  matrix("camera_matrix", 3, 3, c.k.data());
  s << "distortion_model: " << c.distortion_model << "\n";
  matrix("distortion_coefficients", 1, static_cast<int>(c.d.size()), c.d.data());
  matrix("rectification_matrix", 3, 3, c.r.data());
  matrix("projection_matrix", 3, 4, c.p.data());
  return s.str();
}

}  // namespace magpie::camera
