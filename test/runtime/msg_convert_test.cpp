#include "magpie/runtime/msg_convert.hpp"

#include <gtest/gtest.h>

#include "geometry_msgs/msg/point.hpp"
#include "geometry_msgs/msg/quaternion.hpp"
#include "nav_msgs/msg/odometry.hpp"

namespace magpie::runtime {
namespace {

TEST(MsgConvert, StampsRoundTripIncludingNegativeTimes) {
  for (int64_t ns : {int64_t{0}, int64_t{1}, int64_t{999999999}, int64_t{1000000000},
                     int64_t{1734000123456789012}, int64_t{-1}, int64_t{-1500000000}}) {
    builtin_interfaces::msg::Time t;
    SetStampNs(t, ns);
    EXPECT_LT(t.nanosec(), 1000000000u) << ns;
    EXPECT_EQ(StampNs(t), ns);
  }
  builtin_interfaces::msg::Time t;
  SetStampNs(t, -1500000000);
  EXPECT_EQ(t.sec(), -2);
  EXPECT_EQ(t.nanosec(), 500000000u);
}

TEST(MsgConvert, VectorsAndQuaternionsRoundTrip) {
  geometry_msgs::msg::Point p;
  SetVector(p, {1.5, -2.0, 3.25});
  EXPECT_EQ(ToEigen(p), Eigen::Vector3d(1.5, -2.0, 3.25));
  geometry_msgs::msg::Quaternion q;
  const Eigen::Quaterniond e(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  SetQuaternion(q, e);
  EXPECT_TRUE(ToQuaternion(q).isApprox(e));
  EXPECT_EQ(q.w(), e.w());
}

// nav_msgs twist is in the body frame: a vehicle yawed 90 deg (facing north) flying forward at
// 2 m/s moves north in the world; the quaternion is passed on as given (not normalised).
TEST(MsgConvert, OdometryVelocityIsRotatedIntoTheWorldFrame) {
  nav_msgs::msg::Odometry m;
  SetStampNs(m.header().stamp(), 1'500'000'000);
  SetVector(m.pose().pose().position(), Eigen::Vector3d(1, 2, 3));
  const Eigen::Quaterniond q(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  SetQuaternion(m.pose().pose().orientation(), Eigen::Quaterniond(2 * q.w(), 2 * q.x(), 2 * q.y(), 2 * q.z()));
  SetVector(m.twist().twist().linear(), Eigen::Vector3d(2, 0, 0.5));
  const WorldOdometry w = ToWorldOdometry(m);
  EXPECT_EQ(w.stamp_ns, 1'500'000'000);
  EXPECT_EQ(w.p_WB, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(w.q_WB.norm(), 2.0, 1e-12);  // as given: callers validate
  EXPECT_NEAR(w.v_WB_W.x(), 0.0, 1e-12);
  EXPECT_NEAR(w.v_WB_W.y(), 2.0, 1e-12);
  EXPECT_NEAR(w.v_WB_W.z(), 0.5, 1e-12);
}

}  // namespace
}  // namespace magpie::runtime
