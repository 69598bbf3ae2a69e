#include "magpie/sim/camera_model.hpp"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace magpie {
namespace sim {
namespace {

CameraModel TestCamera() {
  CameraModel cam;
  cam.width = 1024;
  cam.height = 768;
  cam.fx = 560.0;
  cam.fy = 555.0;
  cam.cx = 515.3;
  cam.cy = 380.8;
  cam.d = {-0.11, 0.018, 3e-4, -2e-4, 0.002};
  return cam;
}

TEST(CameraModel, ProjectMatchesClosedFormPlumbBob) {
  const CameraModel cam = TestCamera();
  const double k1 = -0.11, k2 = 0.018, p1 = 3e-4, p2 = -2e-4, k3 = 0.002;
  const Eigen::Vector3d points[] = {
      {0.0, 0.0, 5.0}, {0.3, -0.2, 2.0}, {-1.5, 1.1, 3.0}, {2.0, 1.4, 2.5}, {-0.01, 0.02, 0.5}};
  for (const auto& p : points) {
    // The formula written out: normalize, radial and tangential terms, then intrinsics.
    const double x = p.x() / p.z();
    const double y = p.y() / p.z();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    const double u = 560.0 * xd + 515.3;
    const double v = 555.0 * yd + 380.8;
    const auto uv = cam.Project(p);
    ASSERT_TRUE(uv.has_value());
    EXPECT_NEAR(uv->x(), u, 1e-9);
    EXPECT_NEAR(uv->y(), v, 1e-9);
  }
  // The principal point sees the optical axis.
  const auto centre = cam.Project({0.0, 0.0, 1.0});
  ASSERT_TRUE(centre.has_value());
  EXPECT_DOUBLE_EQ(centre->x(), 515.3);
  EXPECT_DOUBLE_EQ(centre->y(), 380.8);
}

TEST(CameraModel, ProjectUnprojectRoundTrip) {
  for (const CameraModel& cam :
       {TestCamera(), CameraModel::Default(1024, 768), CameraModel::Default(2048, 1536)}) {
    double worst = 0.0;
    for (double v = -0.5; v <= cam.height - 0.5; v += cam.height / 23.0) {
      for (double u = -0.5; u <= cam.width - 0.5; u += cam.width / 31.0) {
        const Eigen::Vector3d ray = cam.Unproject({u, v});
        EXPECT_DOUBLE_EQ(ray.z(), 1.0);
        for (double depth : {0.3, 5.0, 40.0}) {
          const auto uv = cam.Project(ray * depth);
          ASSERT_TRUE(uv.has_value());
          worst = std::max(worst, (*uv - Eigen::Vector2d(u, v)).norm());
        }
      }
    }
    EXPECT_LT(worst, 1e-8) << "width " << cam.width;
  }
  // And from 3D: Unproject(Project(p)) is the ray through p.
  const CameraModel cam = TestCamera();
  const Eigen::Vector3d p(-0.7, 0.45, 1.3);
  const auto uv = cam.Project(p);
  ASSERT_TRUE(uv.has_value());
  EXPECT_LT((cam.Unproject(*uv) - p / p.z()).norm(), 1e-10);
}

TEST(CameraModel, DefaultHas90DegreeFovAndBarrelDistortion) {
  const CameraModel small = CameraModel::Default();
  const CameraModel large = CameraModel::Default(2048, 1536);
  EXPECT_EQ(small.width, 1024);
  EXPECT_EQ(small.height, 768);
  EXPECT_TRUE(small.Validate().empty()) << small.Validate();
  EXPECT_TRUE(large.Validate().empty()) << large.Validate();
  const Eigen::Vector3d left = small.Unproject({-0.5, small.cy}).normalized();
  const Eigen::Vector3d right = small.Unproject({small.width - 0.5, small.cy}).normalized();
  EXPECT_NEAR(std::acos(left.dot(right)), M_PI / 2.0, 1e-9);
  // Same lens at twice the resolution.
  EXPECT_NEAR(large.fx / small.fx, 2.0, 1e-9);
  EXPECT_NEAR(large.cx + 0.5, 2.0 * (small.cx + 0.5), 1e-9);
  EXPECT_DOUBLE_EQ(small.fx, small.fy);
  // Barrel: a point near the corner lands closer to the centre than the pinhole would put it.
  const Eigen::Vector3d p(0.6, 0.45, 1.0);
  const auto uv = small.Project(p);
  ASSERT_TRUE(uv.has_value());
  EXPECT_LT(uv->x() - small.cx, small.fx * 0.6);
  EXPECT_GT(uv->x() - small.cx, small.fx * 0.6 * 0.9);  // "mild": < 10 % at this radius
}

TEST(CameraModel, ProjectRejectsPointsBehindNonFiniteAndBeyondFoldOver) {
  const CameraModel cam = TestCamera();
  EXPECT_FALSE(cam.Project({0.1, 0.1, 0.0}).has_value());
  EXPECT_FALSE(cam.Project({0.1, 0.1, -1.0}).has_value());
  EXPECT_FALSE(cam.Project({NAN, 0.1, 1.0}).has_value());
  EXPECT_FALSE(cam.Project({0.1, INFINITY, 1.0}).has_value());
  // Strong barrel distortion folds over at r^2 = 1 / (3 * 0.5): beyond it there is no pixel.
  CameraModel folded = TestCamera();
  folded.d = {-0.5, 0.0, 0.0, 0.0, 0.0};
  EXPECT_NEAR(folded.MaxUndistortedRadius2(), 1.0 / 1.5, 1e-9);
  EXPECT_TRUE(folded.Project({0.5, 0.0, 1.0}).has_value());
  EXPECT_FALSE(folded.Project({0.9, 0.0, 1.0}).has_value());
  EXPECT_TRUE(std::isinf(CameraModel::Default().MaxUndistortedRadius2()));
}

TEST(CameraModel, ValidateNamesTheBadField) {
  struct Case {
    const char* field;
    void (*mutate)(CameraModel*);
  };
  const Case cases[] = {
      {"width", [](CameraModel* c) { c->width = 0; }},
      {"height", [](CameraModel* c) { c->height = 100000; }},
      {"fx", [](CameraModel* c) { c->fx = -1.0; }},
      {"fy", [](CameraModel* c) { c->fy = NAN; }},
      {"cx", [](CameraModel* c) { c->cx = 2000.0; }},
      {"cy", [](CameraModel* c) { c->cy = -3.0; }},
      {"k1", [](CameraModel* c) { c->d[0] = INFINITY; }},
      {"p2", [](CameraModel* c) { c->d[3] = 20.0; }},
      {"folds over", [](CameraModel* c) { c->d[0] = -0.9; }},
  };
  EXPECT_EQ(TestCamera().Validate(), "");
  for (const Case& c : cases) {
    CameraModel cam = TestCamera();
    c.mutate(&cam);
    const std::string msg = cam.Validate();
    EXPECT_NE(msg.find(c.field), std::string::npos) << c.field << ": " << msg;
    EXPECT_FALSE(cam.IsValid());
  }
}

}  // namespace
}  // namespace sim
}  // namespace magpie
