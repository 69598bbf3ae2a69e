#include "magpie/planning/obstacle_map.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <cstdio>

namespace magpie::planning {
namespace {

constexpr double kPoleRadius = 0.3;
const Eigen::Vector2d kPoleXY(5.0, 0.0);

// A vertical pole (cylinder) from the ground to 12 m, occupied leaves at 0.1 m.
octomap::OcTree PoleTree() {
  octomap::OcTree tree(0.1);
  for (double z = 0.05; z < 12.0; z += 0.1) {
    for (double x = -kPoleRadius; x <= kPoleRadius; x += 0.05) {
      for (double y = -kPoleRadius; y <= kPoleRadius; y += 0.05) {
        if (x * x + y * y > kPoleRadius * kPoleRadius) continue;
        tree.updateNode(octomap::point3d(static_cast<float>(kPoleXY.x() + x),
                                         static_cast<float>(kPoleXY.y() + y),
                                         static_cast<float>(z)),
                        true);
      }
    }
  }
  tree.updateInnerOccupancy();
  return tree;
}

ObstacleMapOptions Options() {
  ObstacleMapOptions o;
  o.clearance_m = 1.0;
  o.voxel_size_m = 0.2;
  o.min_W = Eigen::Vector3d(-5, -10, 0.5);
  o.max_W = Eigen::Vector3d(15, 10, 8);
  return o;
}

// Distance from p to the pole surface (the true obstacle, not its octree approximation).
double PoleDistance(const Eigen::Vector3d& p) {
  return (p.head<2>() - kPoleXY).norm() - kPoleRadius;
}

void ExpectPathKeepsClearance(const PathResult& path, double clearance) {
  for (size_t i = 1; i < path.points_W.size(); ++i) {
    const Eigen::Vector3d a = path.points_W[i - 1];
    const Eigen::Vector3d b = path.points_W[i];
    for (int k = 0; k <= 200; ++k) {
      const Eigen::Vector3d p = a + (b - a) * (k / 200.0);
      EXPECT_GE(PoleDistance(p), clearance) << "at " << p.transpose();
    }
  }
}

TEST(ObstacleMap, StraightSegmentUsedWhenFree) {
  const ObstacleMap map(PoleTree(), Options());
  ASSERT_TRUE(map.error().empty()) << map.error();
  EXPECT_GT(map.blocked_voxels(), 0);
  const PathResult path = map.FindPath({0, 5, 3}, {10, 5, 3});
  ASSERT_TRUE(path.ok) << path.error;
  EXPECT_FALSE(path.used_search);
  EXPECT_EQ(path.points_W.size(), 2u);
  EXPECT_NEAR(path.length_m, 10.0, 1e-9);
}

TEST(ObstacleMap, AStarAroundPoleKeepsClearance) {
  const ObstacleMap map(PoleTree(), Options());
  const Eigen::Vector3d a(0, 0, 3), b(10, 0, 3);
  EXPECT_FALSE(map.SegmentFree(a, b));
  EXPECT_FALSE(map.IsFree({kPoleXY.x() + 1.0, 0, 3}));  // within 1 m clearance of the surface
  EXPECT_TRUE(map.IsFree({kPoleXY.x() + 2.0, 0, 3}));
  const PathResult path = map.FindPath(a, b);
  ASSERT_TRUE(path.ok) << path.error;
  EXPECT_TRUE(path.used_search);
  EXPECT_TRUE(path.points_W.front().isApprox(a));
  EXPECT_TRUE(path.points_W.back().isApprox(b));
  ExpectPathKeepsClearance(path, 1.0);
  // Smoothed: a few corners only, and not much longer than the tangent detour
  // (about 2 * sqrt(5^2 + r^2) with r ~ 1.3-1.6 m).
  EXPECT_LE(path.points_W.size(), 6u);
  EXPECT_LT(path.length_m, 11.5);
  for (size_t i = 1; i < path.points_W.size(); ++i) {
    EXPECT_TRUE(map.SegmentFree(path.points_W[i - 1], path.points_W[i]));
  }
}

TEST(ObstacleMap, BlockedGoalSnapsOrFails) {
  ObstacleMapOptions o = Options();
  o.snap_radius_m = 0.0;
  const ObstacleMap strict(PoleTree(), o);
  const PathResult fail = strict.FindPath({0, 0, 3}, {kPoleXY.x(), 0, 3});
  EXPECT_FALSE(fail.ok);
  EXPECT_NE(fail.error.find("goal is blocked"), std::string::npos);
  o.snap_radius_m = 3.0;
  const ObstacleMap snapping(PoleTree(), o);
  const PathResult ok = snapping.FindPath({0, 0, 3}, {kPoleXY.x() - 1.5, 0, 3});
  ASSERT_TRUE(ok.ok) << ok.error;
  EXPECT_GE(PoleDistance(ok.points_W[ok.points_W.size() - 2]), 1.0);
}

TEST(ObstacleMap, OutsideBoxIsBlockedAndEmptyMapIsFree) {
  const ObstacleMap empty(Options());
  EXPECT_TRUE(empty.IsFree({0, 0, 3}));
  EXPECT_FALSE(empty.IsFree({0, 0, 0.2}));  // below min_W.z: the ground
  EXPECT_FALSE(empty.IsFree({100, 0, 3}));
  EXPECT_FALSE(empty.IsFree({std::nan(""), 0, 3}));
  EXPECT_TRUE(empty.SegmentFree({-4, -9, 1}, {14, 9, 7}));
}

TEST(ObstacleMap, UnknownSpaceCanBeBlocked) {
  ObstacleMapOptions o = Options();
  o.unknown_is_occupied = true;
  const ObstacleMap map(PoleTree(), o);
  EXPECT_FALSE(map.IsFree({0, 5, 3}));  // never observed
}

TEST(ObstacleMap, RejectsBadOptions) {
  ObstacleMapOptions o = Options();
  o.voxel_size_m = 0.0;
  EXPECT_NE(o.Validate().find("voxel_size_m"), std::string::npos);
  const ObstacleMap map(o);
  EXPECT_FALSE(map.error().empty());
  EXPECT_FALSE(map.FindPath({0, 0, 3}, {1, 0, 3}).ok);
  o = Options();
  o.max_W = o.min_W;
  EXPECT_NE(o.Validate().find("min_W/max_W"), std::string::npos);
  o = Options();
  o.voxel_size_m = 0.05;
  o.max_voxels = 1000;
  EXPECT_NE(ObstacleMap(o).error().find("max_voxels"), std::string::npos);
}

TEST(ObstacleMap, LoadsBinaryOctreeFile) {
  const std::string path = testing::TempDir() + "/magpie_pole.bt";
  octomap::OcTree tree = PoleTree();
  ASSERT_TRUE(tree.writeBinary(path));
  std::string error;
  const auto map = ObstacleMap::FromFile(path, Options(), &error);
  ASSERT_NE(map, nullptr) << error;
  EXPECT_FALSE(map->SegmentFree({0, 0, 3}, {10, 0, 3}));
  std::remove(path.c_str());
  EXPECT_EQ(ObstacleMap::FromFile(path, Options(), &error), nullptr);
  EXPECT_NE(error.find("cannot open"), std::string::npos);
}

TEST(ObstacleMap, SweepRoutedAroundPole) {
  // A 10 x 20 m region with the pole on the second sweep line.
  Region region;
  region.cells.push_back({{0, -10}, {10, -10}, {10, 10}, {0, 10}});
  SweepOptions so;
  so.altitude_m = 3.0;
  so.fov_x_rad = so.fov_y_rad = 1.2;
  so.overlap = 0.2;
  SweepPlan plan = PlanSweep(region, {0, -10}, so);
  ASSERT_TRUE(plan.ok);
  const size_t before = plan.waypoints.size();
  const ObstacleMap map(PoleTree(), Options());
  const Eigen::Vector3d start(0, -10, 3);
  ASSERT_TRUE(map.RouteAroundObstacles(start, &plan)) << plan.error;
  int detours = 0;
  Eigen::Vector3d prev = start;
  for (const auto& wp : plan.waypoints) {
    detours += wp.kind == WaypointKind::kDetour;
    EXPECT_TRUE(map.SegmentFree(prev, wp.p_W)) << wp.p_W.transpose();
    prev = wp.p_W;
  }
  EXPECT_GT(detours, 0);
  EXPECT_EQ(plan.waypoints.size() - static_cast<size_t>(detours) +
                static_cast<size_t>(plan.skipped_waypoints),
            before);
}

// The occupied space as boxes: a solid block is one box with its exact extent; a pole's
// staircase of voxels becomes a few boxes whose union is exactly the occupied voxels (the same
// volume, every occupied leaf inside one box, no overlap).
TEST(MergeOccupiedBoxes, SolidBlockIsOneBox) {
  octomap::OcTree tree(0.2);
  for (double x = 4.1; x < 6.0; x += 0.2) {
    for (double y = -1.9; y < 2.0; y += 0.2) {
      for (double z = 0.1; z < 10.0; z += 0.2) {
        tree.updateNode(octomap::point3d(static_cast<float>(x), static_cast<float>(y),
                                         static_cast<float>(z)),
                        true);
      }
    }
  }
  tree.updateInnerOccupancy();
  const std::vector<common::Aabb> boxes = MergeOccupiedBoxes(tree);
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_TRUE(boxes[0].lo_W.isApprox(Eigen::Vector3d(4.0, -2.0, 0.0), 1e-6))
      << boxes[0].lo_W.transpose();
  EXPECT_TRUE(boxes[0].hi_W.isApprox(Eigen::Vector3d(6.0, 2.0, 10.0), 1e-6))
      << boxes[0].hi_W.transpose();
}

TEST(MergeOccupiedBoxes, UnionIsExactlyTheOccupiedVoxels) {
  const octomap::OcTree tree = PoleTree();
  const std::vector<common::Aabb> boxes = MergeOccupiedBoxes(tree);
  const double res = tree.getResolution();
  double volume = 0.0, occupied = 0.0;
  for (const auto& b : boxes) volume += (b.hi_W - b.lo_W).prod();
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    occupied += std::pow(it.getSize(), 3);
    const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
    int inside = 0;
    for (const auto& b : boxes) inside += b.SignedDistance(c) < 0.0 ? 1 : 0;
    EXPECT_EQ(inside, 1) << c.transpose();
  }
  EXPECT_NEAR(volume, occupied, 1e-6 * occupied);
  EXPECT_LT(boxes.size(), 40u);  // a 12 m pole: a handful of columns, not 10^4 voxels
  std::printf("pole: %zu boxes for %.0f voxels of %.2f m\n", boxes.size(),
              occupied / std::pow(res, 3), res);
}

TEST(MergeOccupiedBoxes, LoadNamesTheFileOnError) {
  std::vector<common::Aabb> boxes;
  std::string error;
  EXPECT_FALSE(LoadOccupiedBoxes("/nonexistent/map.bt", &boxes, &error));
  EXPECT_NE(error.find("/nonexistent/map.bt"), std::string::npos);
}

}  // namespace
}  // namespace magpie::planning
