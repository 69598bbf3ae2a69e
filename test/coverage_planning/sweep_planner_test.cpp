#include "magpie/planning/sweep_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace magpie::planning {
namespace {

Region RectRegion(double x0, double y0, double x1, double y1) {
  Region r;
  r.cells.push_back({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}});
  r.area_m2 = (x1 - x0) * (y1 - y0);
  return r;
}

SweepOptions Options() {
  SweepOptions o;
  o.altitude_m = 10.0;
  o.fov_x_rad = 1.2;
  o.fov_y_rad = 0.9;
  o.overlap = 0.2;
  o.inset_m = 0.5;
  return o;
}

TEST(SweepPlanner, SpacingEqualsEquationOne) {
  const SweepOptions o = Options();
  const double expected = (1.0 - 0.2) * 2.0 * 10.0 * std::tan(0.9 / 2.0);  // narrower FOV
  EXPECT_DOUBLE_EQ(o.LineSpacingM(), expected);
  EXPECT_DOUBLE_EQ(MaxLineSpacing(10.0, 0.9, 0.2), expected);

  const SweepPlan plan = PlanSweep(RectRegion(0, 0, 30, 60), {0, 0}, o);
  ASSERT_TRUE(plan.ok) << plan.error;
  EXPECT_DOUBLE_EQ(plan.line_spacing_m, expected);
  // Legs along the longest edge (y, 60 m): across positions are x.
  ASSERT_GE(plan.legs.size(), 3u);
  std::vector<double> xs;
  for (const auto& leg : plan.legs) {
    EXPECT_NEAR(leg.start_W.x(), leg.end_W.x(), 1e-9);
    xs.push_back(leg.start_W.x());
  }
  std::sort(xs.begin(), xs.end());
  // Outer lines d/2 inside the region; all gaps equal d_max except one (the last line is clamped
  // to d/2 from the far side), which is shorter.
  EXPECT_NEAR(xs.front(), expected / 2.0, 1e-9);
  EXPECT_NEAR(xs.back(), 30.0 - expected / 2.0, 1e-9);
  int exact = 0;
  for (size_t i = 1; i < xs.size(); ++i) {
    EXPECT_LE(xs[i] - xs[i - 1], expected + 1e-9);
    exact += std::abs(xs[i] - xs[i - 1] - expected) < 1e-9;
  }
  EXPECT_GE(exact, static_cast<int>(xs.size()) - 2);
  EXPECT_EQ(plan.legs.size(), static_cast<size_t>(std::ceil((30.0 - expected) / expected)) + 1);
}

TEST(SweepPlanner, LegsFollowLongestEdgeAndTurnInside) {
  const Region region = RectRegion(0, 0, 30, 60);
  const SweepPlan plan = PlanSweep(region, {0, 0}, Options());
  ASSERT_TRUE(plan.ok);
  EXPECT_NEAR(std::abs(plan.sweep_direction_W[0].y()), 1.0, 1e-12);
  for (const auto& wp : plan.waypoints) {
    EXPECT_TRUE(Contains(region.cells[0], wp.p_W.head<2>()));
    EXPECT_DOUBLE_EQ(wp.p_W.z(), 10.0);
    EXPECT_NEAR(std::abs(std::sin(wp.yaw_rad)), 1.0, 1e-12);  // yaw along the legs
  }
  // Zig-zag: consecutive legs run in opposite directions.
  for (size_t i = 1; i < plan.legs.size(); ++i) {
    const double d0 = plan.legs[i - 1].end_W.y() - plan.legs[i - 1].start_W.y();
    const double d1 = plan.legs[i].end_W.y() - plan.legs[i].start_W.y();
    EXPECT_LT(d0 * d1, 0.0);
  }
}

TEST(SweepPlanner, StartsNearTheAgent) {
  const Region region = RectRegion(0, 0, 30, 60);
  const std::vector<Eigen::Vector2d> corners{{0, 0}, {30, 0}, {30, 60}, {0, 60}};
  for (const auto& c : corners) {
    const SweepPlan plan = PlanSweep(region, c + Eigen::Vector2d(0.3, -0.2), Options());
    ASSERT_TRUE(plan.ok);
    const Eigen::Vector2d first = plan.waypoints.front().p_W.head<2>();
    for (const auto& wp : plan.waypoints) {
      EXPECT_LE((first - c).norm(), (wp.p_W.head<2>() - c).norm() + 1e-9);
    }
  }
}

TEST(SweepPlanner, CoversArenaRegionsAtConfiguredOverlap) {
  const RegionSplitResult split = SplitArena({{0, 0}, {90, 0}, {90, 60}, {0, 60}}, 3, {});
  ASSERT_TRUE(split.ok);
  for (const auto& region : split.regions) {
    const SweepPlan plan = PlanSweep(region, {45, -6}, Options());
    ASSERT_TRUE(plan.ok);
    EXPECT_GE(CoveredFraction(plan, 0.05), 0.999);
  }
}

TEST(SweepPlanner, CoversIrregularConvexAndNonConvexRegions) {
  const Polygon2 pentagon{{0, 0}, {70, -10}, {100, 30}, {60, 70}, {-10, 40}};
  const Polygon2 l_shape{{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}};
  for (const auto& arena : {pentagon, l_shape}) {
    const RegionSplitResult split = SplitArena(arena, 3, {});
    ASSERT_TRUE(split.ok);
    for (const auto& region : split.regions) {
      const SweepPlan plan = PlanSweep(region, {0, 0}, Options());
      ASSERT_TRUE(plan.ok) << plan.error;
      EXPECT_GE(CoveredFraction(plan, 0.05), 0.999);
      for (const auto& wp : plan.waypoints) {
        const Polygon2& cell = region.cells[wp.cell];
        // Transit points sit on the edge shared by two cells.
        EXPECT_TRUE(Contains(cell, wp.p_W.head<2>()) ||
                    (wp.kind == WaypointKind::kTransit &&
                     DistanceToBoundary(cell, wp.p_W.head<2>()) < 1e-6));
      }
    }
  }
}

TEST(SweepPlanner, CoversAtEveryOverlapAndAltitude) {
  for (double overlap : {0.0, 0.1, 0.3, 0.5}) {
    for (double altitude : {5.0, 10.0, 15.0}) {
      SweepOptions o = Options();
      o.overlap = overlap;
      o.altitude_m = altitude;
      const SweepPlan plan = PlanSweep(RectRegion(0, 0, 30, 60), {0, 0}, o);
      ASSERT_TRUE(plan.ok);
      EXPECT_GE(CoveredFraction(plan, 0.05), 0.999) << overlap << " " << altitude;
    }
  }
}

// Every straight segment of the plan stays inside the (non-convex) arena.
void ExpectPathInside(const Polygon2& arena, const SweepPlan& plan) {
  for (size_t i = 1; i < plan.waypoints.size(); ++i) {
    const Eigen::Vector2d a = plan.waypoints[i - 1].p_W.head<2>();
    const Eigen::Vector2d b = plan.waypoints[i].p_W.head<2>();
    for (int k = 0; k <= 50; ++k) {
      const Eigen::Vector2d p = a + (b - a) * (k / 50.0);
      EXPECT_TRUE(Contains(arena, p) || DistanceToBoundary(arena, p) < 1e-6)
          << "segment " << i << " leaves the arena at " << p.transpose();
    }
  }
}

TEST(SweepPlanner, MultiCellRegionsTransitThroughSharedEdges) {
  const Polygon2 l_shape{{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}};
  const Polygon2 u_shape{{0, 0},   {90, 0},  {90, 60}, {60, 60},
                         {60, 20}, {30, 20}, {30, 60}, {0, 60}};
  int transits = 0;
  for (const auto& arena : {l_shape, u_shape}) {
    for (int n : {1, 2, 3}) {
      const RegionSplitResult split = SplitArena(arena, n, {});
      ASSERT_TRUE(split.ok) << split.error;
      for (const auto& region : split.regions) {
        const SweepPlan plan = PlanSweep(region, {0, 0}, Options());
        ASSERT_TRUE(plan.ok);
        ExpectPathInside(arena, plan);
        for (const auto& wp : plan.waypoints) transits += wp.kind == WaypointKind::kTransit;
      }
    }
  }
  EXPECT_GT(transits, 0);
}

TEST(SweepPlanner, CoverageDropsWithoutOverlapMargin) {
  // A negative control: spacing wider than the footprint must leave gaps.
  SweepPlan plan = PlanSweep(RectRegion(0, 0, 30, 60), {0, 0}, Options());
  ASSERT_TRUE(plan.ok);
  plan.footprint_across_m = 0.5 * plan.line_spacing_m;
  EXPECT_LT(CoveredFraction(plan, 0.05), 0.7);
}

TEST(SweepPlanner, TinyRegionGetsOneLine) {
  const SweepPlan plan = PlanSweep(RectRegion(0, 0, 4, 3), {0, 0}, Options());
  ASSERT_TRUE(plan.ok);
  EXPECT_EQ(plan.legs.size(), 1u);
  EXPECT_GE(CoveredFraction(plan, 0.02), 0.999);
}

TEST(SweepPlanner, RejectsBadOptions) {
  SweepOptions o = Options();
  o.altitude_m = std::nan("");
  EXPECT_NE(o.Validate().find("altitude_m"), std::string::npos);
  EXPECT_FALSE(PlanSweep(RectRegion(0, 0, 30, 60), {0, 0}, o).ok);
  o = Options();
  o.overlap = 1.0;
  EXPECT_NE(o.Validate().find("overlap"), std::string::npos);
  o = Options();
  o.fov_y_rad = 4.0;
  EXPECT_NE(o.Validate().find("fov_y_rad"), std::string::npos);
  EXPECT_FALSE(PlanSweep(Region(), {0, 0}, Options()).ok);
}

TEST(SweepProgress, ResumesAndFindsNearestRemaining) {
  const SweepPlan plan = PlanSweep(RectRegion(0, 0, 30, 60), {0, 0}, Options());
  ASSERT_TRUE(plan.ok);
  SweepProgress progress;
  EXPECT_FALSE(progress.Done(plan));
  progress.next_index = 3;
  const Eigen::Vector3d near_first = plan.waypoints[0].p_W;
  // Waypoint 0 is nearest overall, but it is done: the nearest remaining is returned.
  const size_t k = NearestRemainingWaypoint(plan, progress, near_first);
  EXPECT_GE(k, 3u);
  for (size_t i = 3; i < plan.waypoints.size(); ++i) {
    EXPECT_LE((plan.waypoints[k].p_W - near_first).norm(),
              (plan.waypoints[i].p_W - near_first).norm());
  }
  progress.BreakOff(Eigen::Vector3d(1, 2, 10));
  EXPECT_TRUE(progress.has_resume_point);
  progress.next_index = plan.waypoints.size();
  EXPECT_TRUE(progress.Done(plan));
  EXPECT_EQ(NearestRemainingWaypoint(plan, progress, near_first), plan.waypoints.size());
}

}  // namespace
}  // namespace magpie::planning
