#include "magpie/runtime/msg_convert.hpp"

#include <gtest/gtest.h>

#include "geometry_msgs/msg/point.hpp"
#include "geometry_msgs/msg/quaternion.hpp"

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

}  // namespace
}  // namespace magpie::runtime
