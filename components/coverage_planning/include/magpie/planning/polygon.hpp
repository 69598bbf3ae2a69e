// Planar polygon helpers for coverage planning (world ENU, metres, x east, y north).
//
// A Polygon2 is a simple polygon given by its vertices in counter-clockwise order without
// repeating the first vertex. Functions taking a "convex" polygon assume it (checked by callers
// through IsConvex()); the general ones accept any simple polygon.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace magpie::planning {

using Polygon2 = std::vector<Eigen::Vector2d>;

// Signed area in m^2 (shoelace); > 0 for counter-clockwise.
double SignedArea(const Polygon2& polygon);

// Area centroid; for a degenerate polygon the vertex mean.
Eigen::Vector2d Centroid(const Polygon2& polygon);

// True when every vertex is finite, there are >= 3 vertices, the area is positive
// (counter-clockwise) and no two non-adjacent edges intersect. On false, *why says what failed.
bool IsSimpleCcw(const Polygon2& polygon, std::string* why = nullptr);

// True for a convex counter-clockwise polygon (collinear vertices tolerated within tol_m).
bool IsConvex(const Polygon2& polygon, double tol_m = 1e-9);

// Point-in-polygon (even-odd rule), valid for any simple polygon. Points on the boundary may go
// either way.
bool Contains(const Polygon2& polygon, const Eigen::Vector2d& p);

// Distance in m from p to the polygon boundary.
double DistanceToBoundary(const Polygon2& polygon, const Eigen::Vector2d& p);

// Keeps the part of a convex polygon where n.dot(p) <= offset (Sutherland-Hodgman on one plane).
Polygon2 ClipHalfPlane(const Polygon2& convex, const Eigen::Vector2d& n, double offset);

// Intersection of two convex polygons (empty when disjoint).
Polygon2 IntersectConvex(const Polygon2& a, const Polygon2& b);

// Drops repeated and collinear vertices (within tol_m).
Polygon2 Simplify(const Polygon2& polygon, double tol_m = 1e-9);

// Unit direction of the longest edge.
Eigen::Vector2d LongestEdgeDirection(const Polygon2& polygon);

// Min/max of dir.dot(v) over the vertices.
void ProjectExtent(const Polygon2& polygon, const Eigen::Vector2d& dir, double* min_out,
                   double* max_out);

// Triangulation of a simple counter-clockwise polygon by ear clipping: index triples.
std::vector<std::array<int, 3>> Triangulate(const Polygon2& polygon);

// Hertel-Mehlhorn convex decomposition of a simple counter-clockwise polygon: triangulate, then
// remove diagonals whose removal keeps both sides convex. At most 4x the optimum piece count.
std::vector<Polygon2> ConvexDecomposition(const Polygon2& polygon);

}  // namespace magpie::planning
