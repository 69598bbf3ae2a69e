#include "magpie/object_detection/pose_buffer.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::perception {

bool PoseBuffer::Add(int64_t stamp_ns, const Eigen::Vector3d& p_WB,
                     const Eigen::Quaterniond& q_WB) {
  if (!p_WB.allFinite() || !q_WB.coeffs().allFinite() || std::abs(q_WB.norm() - 1.0) > 1e-3) {
    ++rejected_;
    return false;
  }
  const Sample s{stamp_ns, p_WB, q_WB.normalized()};
  auto it = std::lower_bound(samples_.begin(), samples_.end(), stamp_ns,
                             [](const Sample& a, int64_t t) { return a.stamp_ns < t; });
  if (it != samples_.end() && it->stamp_ns == stamp_ns) {
    *it = s;
  } else {
    samples_.insert(it, s);
  }
  const int64_t oldest_kept = samples_.back().stamp_ns - horizon_ns_;
  while (samples_.size() > 1 && samples_.front().stamp_ns < oldest_kept) samples_.pop_front();
  return true;
}

bool PoseBuffer::Lookup(int64_t stamp_ns, int64_t max_age_ns, Eigen::Isometry3d* T_WB) const {
  if (samples_.empty()) return false;
  auto after = std::lower_bound(samples_.begin(), samples_.end(), stamp_ns,
                                [](const Sample& a, int64_t t) { return a.stamp_ns < t; });
  auto make = [T_WB](const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
    T_WB->setIdentity();
    T_WB->linear() = q.toRotationMatrix();
    T_WB->translation() = p;
  };
  if (after == samples_.end() || after == samples_.begin()) {
    // Outside the buffered interval (or exactly on the first sample): hold the nearest.
    const Sample& s = after == samples_.end() ? samples_.back() : samples_.front();
    if (std::abs(s.stamp_ns - stamp_ns) > max_age_ns) return false;
    make(s.p_WB, s.q_WB);
    return true;
  }
  const Sample& b = *after;
  const Sample& a = *(after - 1);
  if (std::min(stamp_ns - a.stamp_ns, b.stamp_ns - stamp_ns) > max_age_ns) return false;
  const double s =
      static_cast<double>(stamp_ns - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  make(a.p_WB + s * (b.p_WB - a.p_WB), a.q_WB.slerp(s, b.q_WB));
  return true;
}

}  // namespace magpie::perception
