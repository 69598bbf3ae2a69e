#include "magpie/planning/polygon.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace magpie::planning {
namespace {

Polygon2 Rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

// An L-shaped (non-convex) arena: 90x60 with the 40x30 north-east corner missing.
Polygon2 LShape() { return {{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}}; }

TEST(Polygon, AreaCentroidAndOrientation) {
  const Polygon2 r = Rect(0, 0, 90, 60);
  EXPECT_DOUBLE_EQ(SignedArea(r), 5400.0);
  EXPECT_TRUE(Centroid(r).isApprox(Eigen::Vector2d(45, 30)));
  Polygon2 cw(r.rbegin(), r.rend());
  EXPECT_DOUBLE_EQ(SignedArea(cw), -5400.0);
  std::string why;
  EXPECT_FALSE(IsSimpleCcw(cw, &why));
  EXPECT_NE(why.find("counter-clockwise"), std::string::npos);
  EXPECT_TRUE(IsSimpleCcw(r));
}

TEST(Polygon, RejectsSelfIntersectionAndNaN) {
  const Polygon2 bowtie{{0, 0}, {10, 10}, {10, 0}, {0, 10}};
  EXPECT_FALSE(IsSimpleCcw(bowtie));
  Polygon2 bad = Rect(0, 0, 1, 1);
  bad[2].x() = std::nan("");
  std::string why;
  EXPECT_FALSE(IsSimpleCcw(bad, &why));
  EXPECT_NE(why.find("not finite"), std::string::npos);
}

TEST(Polygon, ConvexityAndContainment) {
  EXPECT_TRUE(IsConvex(Rect(0, 0, 3, 2)));
  EXPECT_FALSE(IsConvex(LShape()));
  EXPECT_TRUE(Contains(LShape(), {10, 50}));
  EXPECT_FALSE(Contains(LShape(), {70, 50}));
  EXPECT_NEAR(DistanceToBoundary(Rect(0, 0, 10, 10), {3, 5}), 3.0, 1e-12);
}

TEST(Polygon, ClipAndIntersect) {
  const Polygon2 left = ClipHalfPlane(Rect(0, 0, 10, 10), Eigen::Vector2d::UnitX(), 4.0);
  EXPECT_NEAR(SignedArea(left), 40.0, 1e-9);
  const Polygon2 both = IntersectConvex(Rect(0, 0, 10, 10), Rect(5, 5, 20, 20));
  EXPECT_NEAR(SignedArea(both), 25.0, 1e-9);
  EXPECT_TRUE(IntersectConvex(Rect(0, 0, 1, 1), Rect(2, 2, 3, 3)).empty());
}

TEST(Polygon, SimplifyDropsCollinearAndRepeated) {
  const Polygon2 p{{0, 0}, {5, 0}, {10, 0}, {10, 0}, {10, 10}, {0, 10}};
  EXPECT_EQ(Simplify(p).size(), 4u);
}

TEST(Polygon, ConvexDecompositionCoversNonConvexPolygon) {
  const Polygon2 l = LShape();
  const auto tris = Triangulate(l);
  EXPECT_EQ(tris.size(), l.size() - 2);
  const auto pieces = ConvexDecomposition(l);
  ASSERT_GE(pieces.size(), 2u);
  EXPECT_LE(pieces.size(), 3u);  // Hertel-Mehlhorn: one reflex vertex -> at most 2r+1 pieces
  double area = 0.0;
  for (const auto& p : pieces) {
    EXPECT_TRUE(IsConvex(p));
    area += SignedArea(p);
  }
  EXPECT_NEAR(area, SignedArea(l), 1e-9);
  for (size_t i = 0; i < pieces.size(); ++i) {
    for (size_t j = i + 1; j < pieces.size(); ++j) {
      EXPECT_NEAR(SignedArea(IntersectConvex(pieces[i], pieces[j])), 0.0, 1e-9);
    }
  }
}

TEST(Polygon, LongestEdgeDirection) {
  const Eigen::Vector2d d = LongestEdgeDirection(Rect(0, 0, 30, 60));
  EXPECT_NEAR(std::abs(d.y()), 1.0, 1e-12);
}

}  // namespace
}  // namespace magpie::planning
