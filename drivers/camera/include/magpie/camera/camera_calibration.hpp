// A camera's calibration in the ROS camera_info YAML format (the file camera_calibration and
// camera_info_manager write: image_width, image_height, camera_name, camera_matrix,
// distortion_model, distortion_coefficients, rectification_matrix, projection_matrix), read and
// written without ROS. Pure C++ (yaml-cpp).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace magpie::camera {

struct CameraCalibration {
  std::string camera_name;
  uint32_t width = 0, height = 0;              // px
  std::string distortion_model = "plumb_bob";  // plumb_bob: k1, k2, p1, p2, k3
  std::vector<double> d;                       // distortion coefficients, unitless
  std::array<double, 9> k{};                   // intrinsic matrix, row-major, px
  std::array<double, 9> r{1, 0, 0, 0, 1, 0, 0, 0, 1};  // rectification rotation
  std::array<double, 12> p{};                  // projection matrix, row-major, px
};

// Reads `path`; false and *error as "<path>:<line>: <key>: expected <what>, got <what>" for a
// missing key, a matrix of the wrong size, a non-finite number, fx/fy <= 0, a principal point
// outside the image, or an unknown distortion model.
bool LoadCameraCalibration(const std::string& path, CameraCalibration* out, std::string* error);
// The same from YAML text (`source` names it in errors).
bool ParseCameraCalibration(const std::string& yaml, const std::string& source,
                            CameraCalibration* out, std::string* error);
// The ROS camera_info YAML text of `c` (ParseCameraCalibration reads it back exactly).
std::string CameraCalibrationYaml(const CameraCalibration& c);

}  // namespace magpie::camera
