// The planner on the real scenario file and on the OctoMap the simulator exports from it:
// bringup/scenarios/mbzirc2017.yaml (90 x 60 m arena, manual regions, poles and a tower).
#include <gtest/gtest.h>

#include <cstdio>

#include "magpie/planning/obstacle_map.hpp"
#include "magpie/planning/region_split.hpp"
#include "magpie/planning/sweep_planner.hpp"
#include "magpie/sim/obstacles.hpp"
#include "magpie/sim/scenario.hpp"

namespace magpie::planning {
namespace {

sim::Scenario LoadMbzirc() {
  const auto result =
      sim::LoadScenarioFile(std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/mbzirc2017.yaml");
  EXPECT_TRUE(result.ok()) << result.ErrorText();
  return result.ok() ? *result.scenario : sim::Scenario();
}

SweepOptions Sweep(double altitude_m) {
  SweepOptions o;
  o.altitude_m = altitude_m;
  o.fov_x_rad = 1.2;
  o.fov_y_rad = 0.95;
  o.overlap = 0.2;
  return o;
}

TEST(PlanningScenario, ManualAndAutomaticSplitsCoverTheArena) {
  const sim::Scenario s = LoadMbzirc();
  ASSERT_EQ(s.agents.size(), 3u);
  for (const bool manual : {true, false}) {
    const RegionSplitResult split =
        SplitArena(s.boundary, static_cast<int>(s.agents.size()),
                   manual ? s.regions : std::vector<Polygon2>{});
    ASSERT_TRUE(split.ok) << split.error;
    double area = 0.0;
    for (size_t k = 0; k < split.regions.size(); ++k) {
      area += split.regions[k].area_m2;
      const SweepPlan plan =
          PlanSweep(split.regions[k], s.agents[k].start.head<2>(), Sweep(10.0));
      ASSERT_TRUE(plan.ok) << plan.error;
      EXPECT_GE(CoveredFraction(plan, 0.05), 0.999) << "agent " << k;
    }
    EXPECT_NEAR(area, 5400.0, 1e-6);
  }
}

TEST(PlanningScenario, SweepAndTransitKeepClearanceInTheExportedOctomap) {
  const sim::Scenario s = LoadMbzirc();
  const sim::Obstacles obstacles(s.boxes, s.cylinders);
  ASSERT_FALSE(obstacles.empty());
  const std::string path = testing::TempDir() + "/magpie_mbzirc2017_planning.bt";
  std::string error;
  ASSERT_TRUE(obstacles.ExportOctomap(path, s.octomap_resolution_m, &error)) << error;

  ObstacleMapOptions mo;
  mo.clearance_m = 1.5;
  mo.voxel_size_m = 0.25;
  mo.min_W = Eigen::Vector3d(-5, -12, 1.0);
  mo.max_W = Eigen::Vector3d(95, 65, 12);
  const auto map = ObstacleMap::FromFile(path, mo, &error);
  std::remove(path.c_str());
  ASSERT_NE(map, nullptr) << error;
  // The export marks voxels whose centre is inside an obstacle: the true surface may stick out of
  // the occupied cubes by up to half a voxel diagonal in the horizontal plane.
  const double tolerance = s.octomap_resolution_m * std::sqrt(0.5);
  auto expect_clear = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    for (int k = 0; k <= 100; ++k) {
      const Eigen::Vector3d p = a + (b - a) * (k / 100.0);
      EXPECT_GE(obstacles.Distance(p), mo.clearance_m - tolerance) << p.transpose();
    }
  };

  // Sweeping at 5 m, below the 6 m poles: the legs through the poles need detours.
  const RegionSplitResult split = SplitArena(s.boundary, 3, s.regions);
  ASSERT_TRUE(split.ok);
  int detours = 0;
  for (size_t k = 0; k < 3; ++k) {
    const Eigen::Vector3d start(s.agents[k].start.x(), s.agents[k].start.y(), 5.0);
    SweepPlan plan = PlanSweep(split.regions[k], start.head<2>(), Sweep(5.0));
    ASSERT_TRUE(plan.ok);
    ASSERT_TRUE(map->RouteAroundObstacles(start, &plan)) << plan.error;
    Eigen::Vector3d prev = start;
    for (const auto& wp : plan.waypoints) {
      detours += wp.kind == WaypointKind::kDetour;
      expect_clear(prev, wp.p_W);
      prev = wp.p_W;
    }
    // Transit from the end of the sweep to the drop box and back to the start.
    const Eigen::Vector3d box(s.drop_zone.center.x(), s.drop_zone.center.y(), 5.0);
    for (const auto& [a, b] : {std::make_pair(prev, box), std::make_pair(box, start)}) {
      const PathResult path_ab = map->FindPath(a, b);
      ASSERT_TRUE(path_ab.ok) << path_ab.error;
      for (size_t i = 1; i < path_ab.points_W.size(); ++i) {
        expect_clear(path_ab.points_W[i - 1], path_ab.points_W[i]);
      }
    }
  }
  EXPECT_GT(detours, 0);
}

}  // namespace
}  // namespace magpie::planning
