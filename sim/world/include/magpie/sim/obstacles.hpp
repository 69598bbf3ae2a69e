// Static obstacles (poles, walls, trees) as boxes and vertical cylinders in W.
// Vehicles are spheres of MulticopterParams::collision_radius_m around the centre of mass.
// The set exports as an OctoMap .bt file: the surveyed map a team loads onto its MAVs.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace magpie::sim {

struct BoxObstacle {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  // box centre in W
  Eigen::Vector3d size_m{1.0, 1.0, 1.0};               // full extents along its axes, each > 0
  double yaw_rad = 0.0;                                // rotation about W z
};

struct CylinderObstacle {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();  // axis position in W x-y
  double radius_m = 0.1;                               // > 0
  double height_m = 3.0;                               // > 0, from base_z_m up
  double base_z_m = 0.0;
};

class Obstacles {
public:
  Obstacles() = default;
  Obstacles(std::vector<BoxObstacle> boxes, std::vector<CylinderObstacle> cylinders)
      : boxes_(std::move(boxes)), cylinders_(std::move(cylinders)) {}

  // Distance from p to the nearest obstacle surface (negative inside; +inf if none).
  double Distance(const Eigen::Vector3d& p_W) const;
  bool Collides(const Eigen::Vector3d& p_W, double radius_m) const {
    return Distance(p_W) < radius_m;
  }
  bool Inside(const Eigen::Vector3d& p_W) const { return Distance(p_W) <= 0.0; }

  // Writes an OctoMap (octomap::OcTree, binary .bt) with every voxel whose centre lies inside an
  // obstacle marked occupied, at `resolution_m` (0.01 .. 5). If mark_free_up_to_m > 0 the rest of
  // the bounding box of (min_W, max_W) below that height is marked free. Returns false with a
  // message on failure. `occupied_voxels` (optional) receives the count of occupied leaves.
  bool ExportOctomap(const std::string& path, double resolution_m, std::string* error,
                     size_t* occupied_voxels = nullptr,
                     const Eigen::Vector2d& free_min_W = Eigen::Vector2d::Zero(),
                     const Eigen::Vector2d& free_max_W = Eigen::Vector2d::Zero(),
                     double mark_free_up_to_m = 0.0) const;

  const std::vector<BoxObstacle>& boxes() const { return boxes_; }
  const std::vector<CylinderObstacle>& cylinders() const { return cylinders_; }
  bool empty() const { return boxes_.empty() && cylinders_.empty(); }

private:
  std::vector<BoxObstacle> boxes_;
  std::vector<CylinderObstacle> cylinders_;
};

}  // namespace magpie::sim
