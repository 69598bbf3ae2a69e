// Axis-aligned box in the world frame W (ENU, metres): the shape static obstacles take once a
// surveyed OctoMap is merged into boxes (planning::LoadOccupiedBoxes) and the shape the position
// controller keeps its clearance from. Header-only, Eigen only.
#pragma once

#include <algorithm>

#include <Eigen/Core>

namespace magpie::common {

struct Aabb {
  Eigen::Vector3d lo_W = Eigen::Vector3d::Zero();  // minimum corner, m
  Eigen::Vector3d hi_W = Eigen::Vector3d::Zero();  // maximum corner, m (>= lo_W on every axis)

  bool Valid() const {
    return lo_W.allFinite() && hi_W.allFinite() && (lo_W.array() <= hi_W.array()).all();
  }
  // The point of the box nearest to p (p itself when inside).
  Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& p) const {
    return p.cwiseMax(lo_W).cwiseMin(hi_W);
  }
  // Euclidean distance from p to the box; 0 inside.
  double Distance(const Eigen::Vector3d& p) const { return (p - ClosestPoint(p)).norm(); }
  // Signed distance: negative inside (minus the depth to the nearest face).
  double SignedDistance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d c = 0.5 * (lo_W + hi_W);
    const Eigen::Vector3d q = (p - c).cwiseAbs() - 0.5 * (hi_W - lo_W);
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
};

}  // namespace magpie::common
