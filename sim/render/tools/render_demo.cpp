// Writes sample frames of the downward camera renderer as PNG files, for looking at them.
//
//   magpie_render_demo OUT_DIR [WIDTH HEIGHT]
//
// Frames: nadir at 2, 5 and 20 m, 15 deg tilted at 5 m, over a scene of discs and distractors.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "magpie/sim/camera_model.hpp"
#include "magpie/sim/renderer.hpp"

namespace {

using magpie::sim::CameraModel;
using magpie::sim::Disc;
using magpie::sim::Distractor;
using magpie::sim::Renderer;
using magpie::sim::RenderOptions;
using magpie::sim::Scene;

// Camera looking straight down at (x, y, z), image top towards +y (north).
Eigen::Isometry3d NadirPose(double x, double y, double z, double tilt_rad) {
  Eigen::Matrix3d R_WC;
  R_WC << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // x_C = east, y_C = south, z_C = down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_WC * Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && argc != 4) {
    std::fprintf(stderr, "usage: %s OUT_DIR [WIDTH HEIGHT]\n", argv[0]);
    return 2;
  }
  const std::string out = argv[1];
  const int width = argc == 4 ? std::atoi(argv[2]) : 1024;
  const int height = argc == 4 ? std::atoi(argv[3]) : 768;
  const CameraModel cam = CameraModel::Default(width, height);
  if (!cam.IsValid()) {
    std::fprintf(stderr, "%s\n", cam.Validate().c_str());
    return 2;
  }
  Scene scene;
  const char* colors[] = {"red", "green", "blue", "yellow", "orange"};
  for (int i = 0; i < 5; ++i) {
    Disc d;
    d.center_W = Eigen::Vector3d(-1.2 + 0.6 * i, 0.3 * std::sin(i), 0.0);
    d.color = colors[i];
    scene.discs.push_back(d);
  }
  Disc big;
  big.center_W = Eigen::Vector3d(1.5, 1.4, 0.0);
  big.diameter_m = 0.6;
  big.color = "orange";
  scene.discs.push_back(big);
  Distractor sq;
  sq.center_W = Eigen::Vector3d(-1.5, 1.5, 0.0);
  sq.size_m = 0.3;
  sq.yaw_rad = 0.4;
  sq.color = "white";
  scene.distractors.push_back(sq);
  Distractor tri;
  tri.kind = Distractor::kTriangle;
  tri.center_W = Eigen::Vector3d(0.2, -1.4, 0.0);
  tri.size_m = 0.35;
  tri.color = "red";
  scene.distractors.push_back(tri);
  Distractor rect;
  rect.kind = Distractor::kRectangle;
  rect.center_W = Eigen::Vector3d(-0.6, -1.1, 0.0);
  rect.size_m = 0.5;
  rect.aspect = 0.4;
  rect.yaw_rad = -0.3;
  rect.color = "blue";
  scene.distractors.push_back(rect);
  scene.distractors.push_back(
      Distractor::Stripe(Eigen::Vector3d(0.0, 2.3, 0.0), 6.0, 0.1, 0.05, "white"));

  Renderer renderer(cam, RenderOptions{});
  struct View {
    const char* name;
    Eigen::Isometry3d T_WC;
  };
  const std::vector<View> views = {{"nadir_2m", NadirPose(0.0, 0.0, 2.0, 0.0)},
                                   {"nadir_5m", NadirPose(0.0, 0.0, 5.0, 0.0)},
                                   {"tilt15_5m", NadirPose(0.0, 0.5, 5.0, 0.2618)},
                                   {"nadir_20m", NadirPose(0.0, 0.0, 20.0, 0.0)}};
  cv::Mat rgb;
  cv::Mat bgr;
  for (const View& view : views) {
    renderer.Render(view.T_WC, scene, 1, &rgb);
    cv::Mat channels[3];
    cv::split(rgb, channels);
    std::swap(channels[0], channels[2]);
    cv::merge(channels, 3, bgr);
    const std::string path = out + "/" + view.name + ".png";
    if (!cv::imwrite(path, bgr)) {
      std::fprintf(stderr, "cannot write %s\n", path.c_str());
      return 1;
    }
    std::printf("wrote %s\n", path.c_str());
  }
  return 0;
}
