// Conversions between IDL message fields and the clock's / Eigen's types, shared by every
// component adapter (header-only; include it only where Eigen is wanted).
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "builtin_interfaces/msg/time.hpp"
#include "magpie/runtime/clock.hpp"

namespace magpie::runtime {

// builtin_interfaces/Time <-> nanoseconds on the Clock.
inline int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * kNsPerS + t.nanosec();
}
inline void SetStampNs(builtin_interfaces::msg::Time& t, int64_t ns) {
  int64_t sec = ns / kNsPerS;
  int64_t rem = ns % kNsPerS;
  if (rem < 0) {  // floor division: nanosec stays in [0, 1e9)
    rem += kNsPerS;
    --sec;
  }
  t.sec(static_cast<int32_t>(sec));
  t.nanosec(static_cast<uint32_t>(rem));
}

// geometry_msgs Point / Vector3 <-> Eigen::Vector3d.
template <class V>
Eigen::Vector3d ToEigen(const V& v) {
  return {v.x(), v.y(), v.z()};
}
template <class V>
void SetVector(V& v, const Eigen::Vector3d& e) {
  v.x(e.x());
  v.y(e.y());
  v.z(e.z());
}

// geometry_msgs Quaternion <-> Eigen::Quaterniond (not normalised: callers validate).
template <class Q>
Eigen::Quaterniond ToQuaternion(const Q& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
}
template <class Q>
void SetQuaternion(Q& q, const Eigen::Quaterniond& e) {
  q.x(e.x());
  q.y(e.y());
  q.z(e.z());
  q.w(e.w());
}

// nav_msgs/Odometry in the world frame: the pose as given (p_WB, q_WB; the quaternion is not
// normalised: callers validate it) and the twist's linear velocity, which nav_msgs gives in the
// child (body) frame, rotated into the world frame with the normalised attitude.
struct WorldOdometry {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();
};
template <class Odometry>
WorldOdometry ToWorldOdometry(const Odometry& m) {
  WorldOdometry o;
  o.stamp_ns = StampNs(m.header().stamp());
  o.p_WB = ToEigen(m.pose().pose().position());
  o.q_WB = ToQuaternion(m.pose().pose().orientation());
  o.v_WB_W = o.q_WB.normalized() * ToEigen(m.twist().twist().linear());
  return o;
}

}  // namespace magpie::runtime
