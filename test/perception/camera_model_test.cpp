#include "magpie/perception/camera_model.hpp"

#include <cstdio>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace magpie::perception {
namespace {

CameraIntrinsics Distorted() {
  CameraIntrinsics c;
  c.width = 1024;
  c.height = 768;
  c.fx = 620.0;
  c.fy = 615.0;
  c.cx = 515.2;
  c.cy = 380.7;
  c.k1 = -0.28;
  c.k2 = 0.09;
  c.p1 = 0.0012;
  c.p2 = -0.0008;
  c.k3 = -0.012;
  return c;
}

TEST(CameraModel, UndistortInvertsDistortEverywhere) {
  const CameraIntrinsics c = Distorted();
  for (int y = 0; y < c.height; y += 37) {
    for (int x = 0; x < c.width; x += 41) {
      Eigen::Vector2d xy;
      ASSERT_TRUE(PixelToNormalized(c, Eigen::Vector2d(x, y), &xy));
      const Eigen::Vector2d back = NormalizedToPixel(c, xy);
      EXPECT_NEAR(back.x(), x, 1e-8);
      EXPECT_NEAR(back.y(), y, 1e-8);
    }
  }
}

TEST(CameraModel, MatchesOpenCvProjectPoints) {
  const CameraIntrinsics c = Distorted();
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const std::vector<double> d{c.k1, c.k2, c.p1, c.p2, c.k3};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.7, 0.7);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 50; ++i) pts.emplace_back(u(rng), u(rng), 1.0 + 0.5 * (u(rng) + 0.7));
  std::vector<cv::Point2d> uv;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, uv);
  for (size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector2d ours;
    ASSERT_TRUE(ProjectPoint(c, Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z), &ours));
    EXPECT_NEAR(ours.x(), uv[i].x, 1e-9);
    EXPECT_NEAR(ours.y(), uv[i].y, 1e-9);
  }
  Eigen::Vector2d dummy;
  EXPECT_FALSE(ProjectPoint(c, Eigen::Vector3d(0, 0, -1), &dummy));
}

TEST(CameraModel, ValidateNamesField) {
  CameraIntrinsics c;
  EXPECT_TRUE(c.IsValid());
  c.fy = -1.0;
  EXPECT_NE(c.Validate().find("fy"), std::string::npos);
  c = CameraIntrinsics();
  c.k2 = std::nan("");
  EXPECT_FALSE(c.IsValid());
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(CameraModel, LoadsRosCameraInfoYaml) {
  const std::string path = WriteTemp("cam_ok.yaml", R"(image_width: 1024
image_height: 768
camera_name: down
camera_matrix: {rows: 3, cols: 3, data: [600.5, 0, 511.5, 0, 601.5, 383.5, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [-0.1, 0.01, 0.001, 0.002, 0.0]}
)");
  CameraIntrinsics c;
  ASSERT_EQ(LoadCameraInfoYaml(path, &c), "");
  EXPECT_EQ(c.width, 1024);
  EXPECT_DOUBLE_EQ(c.fx, 600.5);
  EXPECT_DOUBLE_EQ(c.fy, 601.5);
  EXPECT_DOUBLE_EQ(c.k1, -0.1);
  EXPECT_DOUBLE_EQ(c.p2, 0.002);
}

TEST(CameraModel, CameraInfoErrorsNameFileAndKey) {
  CameraIntrinsics c;
  const std::string missing = WriteTemp("cam_missing.yaml", "image_width: 10\nimage_height: 10\n");
  std::string e = LoadCameraInfoYaml(missing, &c);
  EXPECT_NE(e.find(missing), std::string::npos);
  EXPECT_NE(e.find("camera_matrix"), std::string::npos);
  const std::string model = WriteTemp("cam_model.yaml", R"(image_width: 10
image_height: 10
camera_matrix: {data: [5, 0, 5, 0, 5, 5, 0, 0, 1]}
distortion_model: equidistant
)");
  e = LoadCameraInfoYaml(model, &c);
  EXPECT_NE(e.find("distortion_model"), std::string::npos);
  EXPECT_NE(e.find("plumb_bob"), std::string::npos);
  const std::string bad_f = WriteTemp("cam_f.yaml", R"(image_width: 10
image_height: 10
camera_matrix: {data: [-5, 0, 5, 0, 5, 5, 0, 0, 1]}
)");
  e = LoadCameraInfoYaml(bad_f, &c);
  EXPECT_NE(e.find("fx"), std::string::npos);
  EXPECT_NE(LoadCameraInfoYaml("/nonexistent/cam.yaml", &c), "");
}

}  // namespace
}  // namespace magpie::perception
