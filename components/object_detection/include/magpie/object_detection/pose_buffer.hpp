// A short history of the MAV pose T_WB (base_link in world ENU) from odometry, queried at an
// image's exposure stamp. Pure (Eigen only, no DDS) so it is unit-tested without a participant.
//
// Query semantics (PoseBuffer::Lookup): the sample nearest to the stamp must be within
// `max_age_ns` of it, else there is no pose. If the stamp lies between two samples, the pose is
// interpolated (translation linearly, rotation by slerp); before the oldest or after the newest
// sample the nearest sample is held (no extrapolation).
#pragma once

#include <cstdint>
#include <deque>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::perception {

class PoseBuffer {
public:
  // horizon_ns: samples older than (newest stamp - horizon_ns) are dropped, > 0.
  explicit PoseBuffer(int64_t horizon_ns = 2'000'000'000) : horizon_ns_(horizon_ns) {}

  // Adds a sample. Returns false (and counts it in rejected()) for a non-finite pose or a
  // quaternion far from unit length (| |q| - 1 | > 1e-3). A stamp older than the newest sample
  // is inserted in order; a stamp equal to an existing one replaces it.
  bool Add(int64_t stamp_ns, const Eigen::Vector3d& p_WB, const Eigen::Quaterniond& q_WB);

  // Pose at stamp_ns (see top). Returns false if the buffer is empty or the nearest sample is
  // more than max_age_ns away.
  bool Lookup(int64_t stamp_ns, int64_t max_age_ns, Eigen::Isometry3d* T_WB) const;

  size_t size() const { return samples_.size(); }
  uint64_t rejected() const { return rejected_; }
  void Clear() { samples_.clear(); }

private:
  struct Sample {
    int64_t stamp_ns;
    Eigen::Vector3d p_WB;
    Eigen::Quaterniond q_WB;
  };
  int64_t horizon_ns_;
  std::deque<Sample> samples_;
  uint64_t rejected_ = 0;
};

}  // namespace magpie::perception
