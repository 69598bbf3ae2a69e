#include "magpie/planning/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::planning {
namespace {

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Orientation of c relative to the directed line a->b: > 0 left, < 0 right.
double Orient(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return Cross(b - a, c - a);
}

bool SegmentsProperlyIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                               const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  const double o1 = Orient(a, b, c);
  const double o2 = Orient(a, b, d);
  const double o3 = Orient(c, d, a);
  const double o4 = Orient(c, d, b);
  return ((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0));
}

double PointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                            const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

bool PointInTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                     const Eigen::Vector2d& c) {
  return Orient(a, b, p) >= 0.0 && Orient(b, c, p) >= 0.0 && Orient(c, a, p) >= 0.0;
}

}  // namespace

double SignedArea(const Polygon2& polygon) {
  double twice = 0.0;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) twice += Cross(polygon[i], polygon[(i + 1) % n]);
  return 0.5 * twice;
}

Eigen::Vector2d Centroid(const Polygon2& polygon) {
  const size_t n = polygon.size();
  if (n == 0) return Eigen::Vector2d::Zero();
  double twice_area = 0.0;
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  // Relative to the first vertex for numerical stability far from the origin.
  const Eigen::Vector2d o = polygon[0];
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = polygon[i] - o;
    const Eigen::Vector2d b = polygon[(i + 1) % n] - o;
    const double c = Cross(a, b);
    twice_area += c;
    acc += c * (a + b);
  }
  if (std::abs(twice_area) < 1e-12) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& v : polygon) mean += v;
    return mean / static_cast<double>(n);
  }
  return o + acc / (3.0 * twice_area);
}

bool IsSimpleCcw(const Polygon2& polygon, std::string* why) {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  const size_t n = polygon.size();
  if (n < 3) return fail("needs at least 3 vertices, got " + std::to_string(n));
  for (size_t i = 0; i < n; ++i) {
    if (!polygon[i].allFinite()) return fail("vertex " + std::to_string(i) + " is not finite");
    if ((polygon[i] - polygon[(i + 1) % n]).norm() < 1e-9) {
      return fail("vertices " + std::to_string(i) + " and " + std::to_string((i + 1) % n) +
                  " coincide");
    }
  }
  if (SignedArea(polygon) <= 0.0) return fail("not counter-clockwise (signed area <= 0)");
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the wrap
      if (SegmentsProperlyIntersect(polygon[i], polygon[(i + 1) % n], polygon[j],
                                    polygon[(j + 1) % n])) {
        return fail("edges " + std::to_string(i) + " and " + std::to_string(j) + " intersect");
      }
    }
  }
  return true;
}

bool IsConvex(const Polygon2& polygon, double tol_m) {
  const size_t n = polygon.size();
  if (n < 3 || SignedArea(polygon) <= 0.0) return false;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[(i + 1) % n];
    const Eigen::Vector2d& c = polygon[(i + 2) % n];
    const double len = (b - a).norm();
    if (len <= 0.0) continue;
    // Signed distance of c from the line a->b; negative means a right turn (reflex vertex).
    if (Orient(a, b, c) / len < -tol_m) return false;
  }
  return true;
}

bool Contains(const Polygon2& polygon, const Eigen::Vector2d& p) {
  bool inside = false;
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double DistanceToBoundary(const Polygon2& polygon, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    best = std::min(best, PointSegmentDistance(p, polygon[i], polygon[(i + 1) % n]));
  }
  return best;
}

Polygon2 ClipHalfPlane(const Polygon2& convex, const Eigen::Vector2d& n, double offset) {
  Polygon2 out;
  const size_t m = convex.size();
  out.reserve(m + 1);
  for (size_t i = 0; i < m; ++i) {
    const Eigen::Vector2d& a = convex[i];
    const Eigen::Vector2d& b = convex[(i + 1) % m];
    const double da = n.dot(a) - offset;
    const double db = n.dot(b) - offset;
    if (da <= 0.0) out.push_back(a);
    if ((da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0)) {
      const double t = da / (da - db);
      out.push_back(a + t * (b - a));
    }
  }
  if (out.size() < 3) out.clear();
  return out;
}

Polygon2 IntersectConvex(const Polygon2& a, const Polygon2& b) {
  Polygon2 out = a;
  const size_t m = b.size();
  for (size_t i = 0; i < m && !out.empty(); ++i) {
    const Eigen::Vector2d e = b[(i + 1) % m] - b[i];
    // Outward normal of a counter-clockwise edge points right of the edge.
    const Eigen::Vector2d normal(e.y(), -e.x());
    out = ClipHalfPlane(out, normal, normal.dot(b[i]));
  }
  return out;
}

Polygon2 Simplify(const Polygon2& polygon, double tol_m) {
  Polygon2 pts;
  for (const auto& v : polygon) {
    if (pts.empty() || (pts.back() - v).norm() > tol_m) pts.push_back(v);
  }
  while (pts.size() > 1 && (pts.front() - pts.back()).norm() <= tol_m) pts.pop_back();
  bool changed = true;
  while (changed && pts.size() >= 3) {
    changed = false;
    for (size_t i = 0; i < pts.size() && pts.size() >= 3; ++i) {
      const size_t n = pts.size();
      const Eigen::Vector2d& a = pts[(i + n - 1) % n];
      const Eigen::Vector2d& b = pts[i];
      const Eigen::Vector2d& c = pts[(i + 1) % n];
      const double len = (c - a).norm();
      if (len <= tol_m || std::abs(Orient(a, c, b)) / len <= tol_m) {
        pts.erase(pts.begin() + static_cast<long>(i));
        changed = true;
        break;
      }
    }
  }
  return pts;
}

Eigen::Vector2d LongestEdgeDirection(const Polygon2& polygon) {
  Eigen::Vector2d best = Eigen::Vector2d::UnitX();
  double best_len = -1.0;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d e = polygon[(i + 1) % n] - polygon[i];
    // Ties broken towards the earlier edge for determinism (strictly longer by 1 mm wins).
    if (e.norm() > best_len + 1e-3) {
      best_len = e.norm();
      best = e / e.norm();
    }
  }
  return best;
}

void ProjectExtent(const Polygon2& polygon, const Eigen::Vector2d& dir, double* min_out,
                   double* max_out) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (const auto& v : polygon) {
    lo = std::min(lo, dir.dot(v));
    hi = std::max(hi, dir.dot(v));
  }
  *min_out = lo;
  *max_out = hi;
}

std::vector<std::array<int, 3>> Triangulate(const Polygon2& polygon) {
  std::vector<std::array<int, 3>> tris;
  std::vector<int> idx(polygon.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  size_t guard = 0;
  while (idx.size() > 3 && guard < 4 * polygon.size() * polygon.size()) {
    ++guard;
    bool clipped = false;
    const size_t n = idx.size();
    for (size_t i = 0; i < n; ++i) {
      const int ia = idx[(i + n - 1) % n];
      const int ib = idx[i];
      const int ic = idx[(i + 1) % n];
      const Eigen::Vector2d& a = polygon[ia];
      const Eigen::Vector2d& b = polygon[ib];
      const Eigen::Vector2d& c = polygon[ic];
      if (Orient(a, b, c) <= 0.0) continue;  // reflex or collinear: not an ear
      bool empty = true;
      for (size_t k = 0; k < n && empty; ++k) {
        const int ik = idx[k];
        if (ik == ia || ik == ib || ik == ic) continue;
        if (PointInTriangle(polygon[ik], a, b, c)) empty = false;
      }
      if (!empty) continue;
      tris.push_back({ia, ib, ic});
      idx.erase(idx.begin() + static_cast<long>(i));
      clipped = true;
      break;
    }
    if (!clipped) {
      // Only collinear vertices left to clip: drop one so the loop terminates.
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector2d& a = polygon[idx[(i + n - 1) % n]];
        const Eigen::Vector2d& b = polygon[idx[i]];
        const Eigen::Vector2d& c = polygon[idx[(i + 1) % n]];
        if (std::abs(Orient(a, b, c)) < 1e-12) {
          idx.erase(idx.begin() + static_cast<long>(i));
          clipped = true;
          break;
        }
      }
      if (!clipped) break;
    }
  }
  if (idx.size() == 3 && Orient(polygon[idx[0]], polygon[idx[1]], polygon[idx[2]]) > 0.0) {
    tris.push_back({idx[0], idx[1], idx[2]});
  }
  return tris;
}

std::vector<Polygon2> ConvexDecomposition(const Polygon2& polygon) {
  if (IsConvex(polygon)) return {polygon};
  // Pieces as vertex index loops (counter-clockwise).
  std::vector<std::vector<int>> pieces;
  for (const auto& t : Triangulate(polygon)) pieces.push_back({t[0], t[1], t[2]});
  auto to_poly = [&polygon](const std::vector<int>& loop) {
    Polygon2 p;
    for (int i : loop) p.push_back(polygon[i]);
    return p;
  };
  bool merged = true;
  while (merged) {
    merged = false;
    for (size_t a = 0; a < pieces.size() && !merged; ++a) {
      for (size_t b = a + 1; b < pieces.size() && !merged; ++b) {
        const auto& pa = pieces[a];
        const auto& pb = pieces[b];
        // Find an edge u->v of A that appears as v->u in B (a shared diagonal).
        for (size_t i = 0; i < pa.size() && !merged; ++i) {
          const int u = pa[i];
          const int v = pa[(i + 1) % pa.size()];
          for (size_t j = 0; j < pb.size(); ++j) {
            if (pb[j] != v || pb[(j + 1) % pb.size()] != u) continue;
            std::vector<int> loop;
            // A from v around to u, then B strictly between u and v.
            for (size_t k = 0; k < pa.size(); ++k) loop.push_back(pa[(i + 1 + k) % pa.size()]);
            for (size_t k = 2; k < pb.size(); ++k) loop.push_back(pb[(j + k) % pb.size()]);
            if (IsConvex(to_poly(loop), 1e-9)) {
              pieces[a] = loop;
              pieces.erase(pieces.begin() + static_cast<long>(b));
              merged = true;
            }
            break;
          }
        }
      }
    }
  }
  std::vector<Polygon2> out;
  for (const auto& loop : pieces) out.push_back(Simplify(to_poly(loop)));
  return out;
}

}  // namespace magpie::planning
