// Planar polygon helpers (ENU x-y, metres).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magpie::sim {

using Polygon2d = std::vector<Eigen::Vector2d>;

// Twice the signed area: > 0 for counter-clockwise vertex order.
double SignedArea(const Polygon2d& polygon);
// True if p is strictly inside (boundary counts as outside).
bool Contains(const Polygon2d& polygon, const Eigen::Vector2d& p);
// Distance from p to the polygon's boundary (>= 0, inside or out).
double DistanceToBoundary(const Polygon2d& polygon, const Eigen::Vector2d& p);
// The point of the polygon's boundary nearest to p.
Eigen::Vector2d ClosestBoundaryPoint(const Polygon2d& polygon, const Eigen::Vector2d& p);
// True if no two non-adjacent edges intersect.
bool IsSimple(const Polygon2d& polygon);
Eigen::Vector2d Centroid(const Polygon2d& polygon);
// Axis-aligned bounds: min and max corners.
void Bounds(const Polygon2d& polygon, Eigen::Vector2d* min, Eigen::Vector2d* max);

}  // namespace magpie::sim
