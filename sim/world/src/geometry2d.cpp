#include "magpie/sim/geometry2d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::sim {
namespace {

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

bool SegmentsIntersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                       const Eigen::Vector2d& q1, const Eigen::Vector2d& q2) {
  const double d1 = Cross(q2 - q1, p1 - q1), d2 = Cross(q2 - q1, p2 - q1);
  const double d3 = Cross(p2 - p1, q1 - p1), d4 = Cross(p2 - p1, q2 - p1);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 &&
         d4 != 0;
}

}  // namespace

double SignedArea(const Polygon2d& polygon) {
  double a = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    a += Cross(polygon[i], polygon[(i + 1) % polygon.size()]);
  }
  return a;
}

bool Contains(const Polygon2d& polygon, const Eigen::Vector2d& p) {
  if (polygon.size() < 3) return false;
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside && DistanceToBoundary(polygon, p) > 0.0;
}

double DistanceToBoundary(const Polygon2d& polygon, const Eigen::Vector2d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon.size(); ++i) {
    d = std::min(d, SegmentDistance(p, polygon[i], polygon[(i + 1) % polygon.size()]));
  }
  return d;
}

Eigen::Vector2d ClosestBoundaryPoint(const Polygon2d& polygon, const Eigen::Vector2d& p) {
  Eigen::Vector2d best = p;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d ab = polygon[(i + 1) % polygon.size()] - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d q = a + t * ab;
    const double d = (q - p).norm();
    if (d < best_d) {
      best_d = d;
      best = q;
    }
  }
  return best;
}

bool IsSimple(const Polygon2d& polygon) {
  const size_t n = polygon.size();
  if (n < 3) return false;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // adjacent edges
      if (SegmentsIntersect(polygon[i], polygon[(i + 1) % n], polygon[j], polygon[(j + 1) % n])) {
        return false;
      }
    }
  }
  return true;
}

Eigen::Vector2d Centroid(const Polygon2d& polygon) {
  const double a2 = SignedArea(polygon);
  if (std::abs(a2) < 1e-12) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : polygon) mean += p;
    return polygon.empty() ? mean : Eigen::Vector2d(mean / polygon.size());
  }
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& p = polygon[i];
    const Eigen::Vector2d& q = polygon[(i + 1) % polygon.size()];
    c += (p + q) * Cross(p, q);
  }
  return c / (3.0 * a2);
}

void Bounds(const Polygon2d& polygon, Eigen::Vector2d* min, Eigen::Vector2d* max) {
  *min = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  *max = -*min;
  for (const auto& p : polygon) {
    *min = min->cwiseMin(p);
    *max = max->cwiseMax(p);
  }
}

}  // namespace magpie::sim
