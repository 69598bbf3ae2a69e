// Static-obstacle map and clearance-keeping path search for sweep legs and transit paths.
//
// The map is the OctoMap of static obstacles (octomap::OcTree, e.g. the `.bt` the simulator
// exports or a surveyed one). For planning it is rasterised once into a voxel grid over a bounding
// box: every planning voxel that an occupied octree leaf overlaps is a "core" voxel, and every
// voxel whose centre lies within clearance_m + (sqrt(3)/2) voxel_size_m of a core voxel's cube is
// blocked. The core cube contains the leaf parts inside it and the extra half-diagonal covers the
// voxel's extent, so the check is conservative: any point inside a free voxel keeps at least
// clearance_m from every occupied leaf (in exchange, up to about one voxel more than needed).
// Straight segments are checked voxel by voxel (3D DDA, every voxel the segment touches); where a
// segment is blocked, A* on the 26-connected grid (Euclidean cost and heuristic) finds a free path,
// which is then shortcut-smoothed (greedy: from each kept point, jump to the farthest later point
// reachable in a straight free line).
//
// Unknown space (no octree node) counts as free unless unknown_is_occupied: a surveyed map lists
// obstacles only. Everything outside the bounding box is blocked (min_W.z() keeps paths above the
// ground).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/common/aabb.hpp"
#include "magpie/planning/sweep_planner.hpp"

namespace octomap {
class OcTree;
}

namespace magpie::planning {

struct ObstacleMapOptions {
  double clearance_m = 1.5;    // minimum distance kept from occupied space, [0, 20] m
  double voxel_size_m = 0.25;  // planning grid resolution, [0.05, 5] m
  Eigen::Vector3d min_W = Eigen::Vector3d(-10.0, -20.0, 1.0);   // planning box, ENU metres
  Eigen::Vector3d max_W = Eigen::Vector3d(100.0, 70.0, 20.0);   // (min < max on every axis)
  bool unknown_is_occupied = false;  // treat unmapped space as blocked
  double snap_radius_m = 2.0;  // a blocked start/goal is moved to the nearest free voxel within
                               // this distance, [0, 20] m
  int max_expansions = 1000000;  // A* node budget, [1000, 1e8]; bounds the worst-case search
                                 // time (~2.7 M expansions/s measured: 1e6 ~ 0.4 s)
  long max_voxels = 50000000;    // grid size limit, [1000, 2e8]

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct PathResult {
  bool ok = false;
  std::string error;
  std::vector<Eigen::Vector3d> points_W;  // start ... goal (start/goal snapped if they were blocked)
  bool used_search = false;               // false when the straight segment was free
  int expansions = 0;                     // A* nodes expanded
  double length_m = 0.0;
};

class ObstacleMap {
 public:
  // Builds the grid from a tree. On failure (invalid options, grid too large) error() is set and
  // every query reports blocked.
  ObstacleMap(const octomap::OcTree& tree, const ObstacleMapOptions& options);
  // An empty map (no obstacles) over the options' box.
  explicit ObstacleMap(const ObstacleMapOptions& options);

  // Reads a binary octree (.bt). Returns nullptr and sets *error when the file cannot be read.
  static std::unique_ptr<ObstacleMap> FromFile(const std::string& path,
                                               const ObstacleMapOptions& options,
                                               std::string* error);

  const std::string& error() const { return error_; }
  const ObstacleMapOptions& options() const { return options_; }
  long blocked_voxels() const { return blocked_count_; }

  // True when p_W is inside the box and keeps the clearance.
  bool IsFree(const Eigen::Vector3d& p_W) const;
  // True when every voxel the straight segment a-b touches is free.
  bool SegmentFree(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W) const;
  // Straight when free, else A* + shortcut smoothing.
  PathResult FindPath(const Eigen::Vector3d& start_W, const Eigen::Vector3d& goal_W) const;

  // Sweep with obstacles: waypoints inside the clearance are dropped (counted in
  // plan->skipped_waypoints) and every blocked segment between consecutive waypoints (and from
  // start_W to the first) is replaced by a searched path (kDetour waypoints). Returns false and
  // sets plan->error when some segment has no free path (the plan keeps the part before it).
  bool RouteAroundObstacles(const Eigen::Vector3d& start_W, SweepPlan* plan) const;

 private:
  bool InBox(const Eigen::Vector3d& p) const;
  long Index(long ix, long iy, long iz) const { return ix + nx_ * (iy + ny_ * iz); }
  Eigen::Vector3d Center(long ix, long iy, long iz) const;
  bool Blocked(long ix, long iy, long iz) const;
  bool ToVoxel(const Eigen::Vector3d& p, long* ix, long* iy, long* iz) const;
  bool Snap(const Eigen::Vector3d& p, Eigen::Vector3d* out) const;
  void Allocate();

  ObstacleMapOptions options_;
  std::string error_;
  long nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<unsigned char> blocked_;
  long blocked_count_ = 0;
};

// The occupied space of a surveyed OctoMap as few axis-aligned boxes, for constraints that need
// the nearest obstacle surface (the position controller's static-obstacle half-spaces). Every
// occupied leaf is split into voxels of the tree's resolution and the voxels are merged greedily
// (runs along x, then whole runs along y, then whole rectangles along z), so the union of the
// boxes is exactly the union of the occupied leaves: a 10 m tower is one box, a cylinder a few.
// Deterministic (voxels visited in z, y, x order).
std::vector<common::Aabb> MergeOccupiedBoxes(const octomap::OcTree& tree);
// Reads a binary octree (.bt) and merges it. false and *error (naming the file) on failure.
bool LoadOccupiedBoxes(const std::string& path, std::vector<common::Aabb>* boxes,
                       std::string* error);

}  // namespace magpie::planning
