#include "magpie/perception/inverse_projection.hpp"

#include <random>

#include <gtest/gtest.h>

#include "synthetic.hpp"

namespace magpie::perception {
namespace {

// Exact synthetic projections: two points of a horizontal disc, arbitrary tilted camera.
TEST(InverseProjection, RecoversPointsFromExactProjectionsTiltedCamera) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> angle(-0.35, 0.35), yaw(-3.14, 3.14), alt(3.0, 10.0),
      off(-4.0, 4.0), dir(0.0, 6.283);
  const Eigen::Isometry3d T_BC = testing::DownwardT_BC();
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Isometry3d T_WB = testing::BodyPose(Eigen::Vector3d(off(rng), off(rng), alt(rng)),
                                                     angle(rng), angle(rng), yaw(rng));
    const Eigen::Isometry3d T_WC = T_WB * T_BC;
    const Eigen::Vector3d c_W(T_WB.translation().x() + off(rng), T_WB.translation().y() + off(rng),
                              0.0);
    const double l = 0.2, a = dir(rng);
    const Eigen::Vector3d d_W(std::cos(a), std::sin(a), 0.0);
    const Eigen::Vector3d p1_C = T_WC.inverse() * (c_W + 0.5 * l * d_W);
    const Eigen::Vector3d p2_C = T_WC.inverse() * (c_W - 0.5 * l * d_W);
    if (p1_C.z() <= 0 || p2_C.z() <= 0) continue;
    // Arbitrarily scaled image vectors u_in.
    const Eigen::Vector3d u1n = p1_C / p1_C.z() * 3.0;
    const Eigen::Vector3d u2n = p2_C / p2_C.z() * 0.5;
    InverseProjection ip;
    ASSERT_TRUE(InverseProject(u1n, u2n, ObjectNormalInCamera(T_WC.linear()), l, &ip));
    EXPECT_LT((ip.p1_C - p1_C).norm(), 1e-9);
    EXPECT_LT((ip.p2_C - p2_C).norm(), 1e-9);
    EXPECT_LT((CameraToWorld(T_WB, T_BC, ip.p_C) - c_W).norm(), 1e-9);
    // The constraints (1) and (2).
    EXPECT_NEAR((ip.p1_C - ip.p2_C).norm(), l, 1e-12);
    EXPECT_NEAR(ObjectNormalInCamera(T_WC.linear()).dot(ip.p1_C - ip.p2_C), 0.0, 1e-12);
  }
}

TEST(InverseProjection, RejectsDegenerateInput) {
  const Eigen::Vector3d n(0, 0, -1), u(0.1, 0.2, 1.0);
  InverseProjection ip;
  EXPECT_FALSE(InverseProject(u, u, n, 0.2, &ip));                            // same ray
  EXPECT_FALSE(InverseProject(u, Eigen::Vector3d(0, 0.2, 1), n, -0.2, &ip));  // l < 0
  EXPECT_FALSE(InverseProject(u, Eigen::Vector3d(0, 0.2, 1), n, std::nan(""), &ip));
  // Both rays parallel to the plane.
  EXPECT_FALSE(InverseProject(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), n, 0.2, &ip));
  EXPECT_TRUE(InverseProject(u, Eigen::Vector3d(0, 0.2, 1), n, 0.2, &ip));
}

}  // namespace
}  // namespace magpie::perception
