#include "magpie/sim/obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <octomap/OcTree.h>

namespace magpie::sim {
namespace {

double BoxDistance(const BoxObstacle& box, const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d d = p_W - box.center_m;
  const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
  const Eigen::Vector3d local(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  const Eigen::Vector3d q = local.cwiseAbs() - 0.5 * box.size_m;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return outside + inside;
}

double CylinderDistance(const CylinderObstacle& cyl, const Eigen::Vector3d& p_W) {
  const double radial = (p_W.head<2>() - cyl.center_m).norm() - cyl.radius_m;
  const double mid = cyl.base_z_m + 0.5 * cyl.height_m;
  const double vertical = std::abs(p_W.z() - mid) - 0.5 * cyl.height_m;
  const Eigen::Vector2d q(radial, vertical);
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

}  // namespace

double Obstacles::Distance(const Eigen::Vector3d& p_W) const {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& b : boxes_) d = std::min(d, BoxDistance(b, p_W));
  for (const auto& c : cylinders_) d = std::min(d, CylinderDistance(c, p_W));
  return d;
}

bool Obstacles::ExportOctomap(const std::string& path, double resolution_m, std::string* error,
                              size_t* occupied_voxels, const Eigen::Vector2d& free_min_W,
                              const Eigen::Vector2d& free_max_W, double mark_free_up_to_m) const {
  if (!std::isfinite(resolution_m) || resolution_m < 0.01 || resolution_m > 5.0) {
    if (error)
      *error =
          "resolution_m = " + std::to_string(resolution_m) + ", expected a number in [0.01, 5]";
    return false;
  }
  octomap::OcTree tree(resolution_m);
  const double h = resolution_m;
  // Voxel centres sit at (k + 0.5) h in OctoMap's grid.
  auto voxel_center = [h](double x) { return (std::floor(x / h) + 0.5) * h; };
  auto mark_aabb = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    for (double x = voxel_center(lo.x()); x <= hi.x() + 0.5 * h; x += h) {
      for (double y = voxel_center(lo.y()); y <= hi.y() + 0.5 * h; y += h) {
        for (double z = voxel_center(lo.z()); z <= hi.z() + 0.5 * h; z += h) {
          if (Inside(Eigen::Vector3d(x, y, z))) {
            tree.updateNode(octomap::point3d(static_cast<float>(x), static_cast<float>(y),
                                             static_cast<float>(z)),
                            true, true);
          }
        }
      }
    }
  };
  if (mark_free_up_to_m > 0.0) {
    for (double x = voxel_center(free_min_W.x()); x <= free_max_W.x(); x += h) {
      for (double y = voxel_center(free_min_W.y()); y <= free_max_W.y(); y += h) {
        for (double z = 0.5 * h; z <= mark_free_up_to_m; z += h) {
          if (!Inside(Eigen::Vector3d(x, y, z))) {
            tree.updateNode(octomap::point3d(static_cast<float>(x), static_cast<float>(y),
                                             static_cast<float>(z)),
                            false, true);
          }
        }
      }
    }
  }
  for (const auto& b : boxes_) {
    const double r = 0.5 * b.size_m.head<2>().norm();
    const Eigen::Vector3d ext(r, r, 0.5 * b.size_m.z());
    mark_aabb(b.center_m - ext, b.center_m + ext);
  }
  for (const auto& c : cylinders_) {
    mark_aabb(Eigen::Vector3d(c.center_m.x() - c.radius_m, c.center_m.y() - c.radius_m, c.base_z_m),
              Eigen::Vector3d(c.center_m.x() + c.radius_m, c.center_m.y() + c.radius_m,
                              c.base_z_m + c.height_m));
  }
  tree.updateInnerOccupancy();
  if (occupied_voxels != nullptr) {
    size_t n = 0;
    for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
      if (tree.isNodeOccupied(*it)) {
        const double size = it.getSize();
        n += static_cast<size_t>(std::llround(std::pow(size / h, 3)));
      }
    }
    *occupied_voxels = n;
  }
  if (!tree.writeBinary(path)) {
    if (error) *error = "cannot write OctoMap to '" + path + "'";
    return false;
  }
  return true;
}

}  // namespace magpie::sim
