#include "magpie/planning/region_split.hpp"

#include <gtest/gtest.h>

namespace magpie::planning {
namespace {

Polygon2 Rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

// All cells of all regions: pairwise overlap ~0, all inside the arena, total = arena area.
void ExpectPartition(const Polygon2& arena, const std::vector<Region>& regions, int n) {
  ASSERT_EQ(static_cast<int>(regions.size()), n);
  const auto arena_cells = ConvexDecomposition(arena);
  std::vector<Polygon2> all;
  double total = 0.0;
  for (const auto& r : regions) {
    EXPECT_NEAR(r.area_m2, SignedArea(arena) / n, 1e-6 * SignedArea(arena));
    for (const auto& c : r.cells) {
      EXPECT_TRUE(IsConvex(c, 1e-6));
      EXPECT_NEAR(IntersectionArea(c, arena_cells), SignedArea(c), 1e-6);  // inside
      all.push_back(c);
      total += SignedArea(c);
    }
  }
  EXPECT_NEAR(total, SignedArea(arena), 1e-6);  // covers
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) {
      EXPECT_NEAR(SignedArea(IntersectConvex(all[i], all[j])), 0.0, 1e-6);  // no overlap
    }
  }
}

TEST(RegionSplit, AutomaticRectangleIntoThreeEqualStrips) {
  const Polygon2 arena = Rect(0, 0, 90, 60);
  const auto result = SplitArena(arena, 3, {});
  ASSERT_TRUE(result.ok) << result.error;
  ExpectPartition(arena, result.regions, 3);
  // Cuts perpendicular to the longest (x) axis: strips 30 m wide, ordered west to east.
  EXPECT_TRUE(result.cut_normal_W.isApprox(Eigen::Vector2d::UnitX()));
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(result.regions[k].cells.size(), 1u);
    EXPECT_NEAR(result.regions[k].Centroid().x(), 15.0 + 30.0 * k, 1e-6);
    EXPECT_NEAR(result.regions[k].Centroid().y(), 30.0, 1e-6);
  }
}

TEST(RegionSplit, AutomaticIrregularConvexEqualAreas) {
  const Polygon2 arena{{0, 0}, {70, -10}, {100, 30}, {60, 70}, {-10, 40}};
  for (int n = 1; n <= 5; ++n) {
    const auto result = SplitArena(arena, n, {});
    ASSERT_TRUE(result.ok) << result.error;
    ExpectPartition(arena, result.regions, n);
    for (const auto& r : result.regions) EXPECT_EQ(r.cells.size(), 1u);
  }
}

TEST(RegionSplit, AutomaticNonConvexUsesConvexCells) {
  const Polygon2 arena{{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}};
  const auto result = SplitArena(arena, 3, {});
  ASSERT_TRUE(result.ok) << result.error;
  ExpectPartition(arena, result.regions, 3);
}

TEST(RegionSplit, ManualRegionsAccepted) {
  const Polygon2 arena = Rect(0, 0, 90, 60);
  const std::vector<Polygon2> manual{Rect(0, 0, 30, 60), Rect(30, 0, 60, 60),
                                     Rect(60, 0, 90, 60)};
  const auto result = SplitArena(arena, 3, manual);
  ASSERT_TRUE(result.ok) << result.error;
  ExpectPartition(arena, result.regions, 3);
}

TEST(RegionSplit, ManualRegionsRejectedWithReason) {
  const Polygon2 arena = Rect(0, 0, 90, 60);
  RegionSplitOptions o;
  struct Case {
    std::vector<Polygon2> regions;
    std::string expect;
  };
  const std::vector<Case> cases{
      {{Rect(0, 0, 30, 60), Rect(30, 0, 90, 60)}, "one per agent"},
      {{Rect(0, 0, 35, 60), Rect(30, 0, 60, 60), Rect(60, 0, 90, 60)}, "overlaps regions[0]"},
      {{Rect(0, 0, 30, 60), Rect(30, 0, 60, 60), Rect(60, 0, 80, 60)}, "must cover"},
      {{Rect(0, 0, 30, 60), Rect(30, 0, 60, 60), Rect(60, 0, 95, 60)}, "not inside the arena"},
      {{Rect(0, 0, 30, 60),
        {{30, 0}, {60, 0}, {60, 60}, {45, 30}, {30, 60}},
        Rect(60, 0, 90, 60)},
       "not convex"},
      {{Rect(0, 0, 30, 60), {{30, 0}, {30, 60}, {60, 60}, {60, 0}}, Rect(60, 0, 90, 60)},
       "counter-clockwise"},
  };
  for (const auto& c : cases) {
    const std::string error = ValidateManualRegions(arena, c.regions, 3, o);
    EXPECT_NE(error.find(c.expect), std::string::npos) << "got: " << error;
    EXPECT_FALSE(SplitArena(arena, 3, c.regions).ok);
  }
}

TEST(RegionSplit, BadInputsRejected) {
  EXPECT_FALSE(SplitArena(Rect(0, 0, 1, 1), 0, {}).ok);
  Polygon2 nan_arena = Rect(0, 0, 1, 1);
  nan_arena[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SplitArena(nan_arena, 2, {}).ok);
  RegionSplitOptions o;
  o.tolerance_m = -1.0;
  EXPECT_NE(o.Validate().find("tolerance_m"), std::string::npos);
  EXPECT_FALSE(SplitArena(Rect(0, 0, 1, 1), 1, {}, o).ok);
}

}  // namespace
}  // namespace magpie::planning
