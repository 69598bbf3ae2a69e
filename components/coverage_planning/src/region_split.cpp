#include "magpie/planning/region_split.hpp"

#include <cmath>
#include <sstream>

namespace magpie::planning {
namespace {

double Perimeter(const Polygon2& p) {
  double len = 0.0;
  for (size_t i = 0; i < p.size(); ++i) len += (p[(i + 1) % p.size()] - p[i]).norm();
  return len;
}

// Direction (unit) among the polygon's edge directions along which it is the longest.
Eigen::Vector2d LongestAxis(const Polygon2& polygon) {
  Eigen::Vector2d best = Eigen::Vector2d::UnitX();
  double best_extent = -1.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    Eigen::Vector2d e = polygon[(i + 1) % polygon.size()] - polygon[i];
    if (e.norm() < 1e-9) continue;
    e.normalize();
    double lo = 0.0, hi = 0.0;
    ProjectExtent(polygon, e, &lo, &hi);
    if (hi - lo > best_extent + 1e-6) {
      best_extent = hi - lo;
      best = e;
    }
  }
  // Canonical sign so the agent order (low to high along the axis) does not depend on which
  // edge was picked.
  if (best.x() < -1e-12 || (std::abs(best.x()) <= 1e-12 && best.y() < 0.0)) best = -best;
  return best;
}

double AreaBelow(const std::vector<Polygon2>& cells, const Eigen::Vector2d& n, double s) {
  double area = 0.0;
  for (const auto& c : cells) area += SignedArea(ClipHalfPlane(c, n, s));
  return area;
}

}  // namespace

Eigen::Vector2d Region::Centroid() const {
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  double total = 0.0;
  for (const auto& c : cells) {
    const double a = SignedArea(c);
    acc += a * planning::Centroid(c);
    total += a;
  }
  return total > 0.0 ? Eigen::Vector2d(acc / total) : Eigen::Vector2d::Zero();
}

std::string RegionSplitOptions::Validate() const {
  std::ostringstream err;
  if (!(tolerance_m >= 0.0 && tolerance_m <= 1.0)) {
    err << "tolerance_m = " << tolerance_m << ", expected [0, 1] m";
  } else if (!(area_rel_tolerance > 0.0 && area_rel_tolerance <= 0.01)) {
    err << "area_rel_tolerance = " << area_rel_tolerance << ", expected (0, 0.01]";
  } else if (max_bisection_iterations < 10 || max_bisection_iterations > 200) {
    err << "max_bisection_iterations = " << max_bisection_iterations << ", expected [10, 200]";
  } else if (max_agents < 1 || max_agents > 1000) {
    err << "max_agents = " << max_agents << ", expected [1, 1000]";
  }
  return err.str();
}

double IntersectionArea(const Polygon2& convex, const std::vector<Polygon2>& convex_cells) {
  double area = 0.0;
  for (const auto& c : convex_cells) area += SignedArea(IntersectConvex(convex, c));
  return area;
}

std::string ValidateManualRegions(const Polygon2& arena, const std::vector<Polygon2>& regions,
                                  int num_agents, const RegionSplitOptions& options) {
  std::string why;
  if (!IsSimpleCcw(arena, &why)) return "arena: " + why;
  if (static_cast<int>(regions.size()) != num_agents) {
    return "regions: " + std::to_string(regions.size()) + " given, expected one per agent (" +
           std::to_string(num_agents) + ")";
  }
  const std::vector<Polygon2> arena_cells = ConvexDecomposition(arena);
  const double arena_area = SignedArea(arena);
  // An area slack equivalent to moving every edge by the tolerance.
  const double slack_m2 = options.tolerance_m * Perimeter(arena) + 1e-9;
  double sum = 0.0;
  for (size_t i = 0; i < regions.size(); ++i) {
    const std::string name = "regions[" + std::to_string(i) + "]";
    const Polygon2& r = regions[i];
    if (!IsSimpleCcw(r, &why)) return name + ": " + why;
    if (!IsConvex(r, options.tolerance_m)) return name + ": not convex";
    const double area = SignedArea(r);
    const double inside = IntersectionArea(r, arena_cells);
    if (area - inside > options.tolerance_m * Perimeter(r) + 1e-9) {
      std::ostringstream err;
      err << name << ": not inside the arena (" << area - inside << " m^2 outside)";
      return err.str();
    }
    for (size_t j = 0; j < i; ++j) {
      const double overlap = SignedArea(IntersectConvex(r, regions[j]));
      if (overlap > options.tolerance_m * std::min(Perimeter(r), Perimeter(regions[j])) + 1e-9) {
        std::ostringstream err;
        err << name << ": overlaps regions[" << j << "] by " << overlap << " m^2";
        return err.str();
      }
    }
    sum += inside;
  }
  if (std::abs(sum - arena_area) > slack_m2) {
    std::ostringstream err;
    err << "regions: cover " << sum << " m^2 of the arena's " << arena_area
        << " m^2 (must cover it)";
    return err.str();
  }
  return "";
}

RegionSplitResult SplitArena(const Polygon2& arena, int num_agents,
                             const std::vector<Polygon2>& manual_regions,
                             const RegionSplitOptions& options) {
  RegionSplitResult result;
  const std::string opt_error = options.Validate();
  if (!opt_error.empty()) {
    result.error = "options: " + opt_error;
    return result;
  }
  if (num_agents < 1 || num_agents > options.max_agents) {
    result.error = "num_agents = " + std::to_string(num_agents) + ", expected [1, " +
                   std::to_string(options.max_agents) + "]";
    return result;
  }
  std::string why;
  if (!IsSimpleCcw(arena, &why)) {
    result.error = "arena: " + why;
    return result;
  }
  if (!manual_regions.empty()) {
    result.error = ValidateManualRegions(arena, manual_regions, num_agents, options);
    if (!result.error.empty()) return result;
    for (const auto& r : manual_regions) {
      Region region;
      region.cells.push_back(Simplify(r));
      region.area_m2 = SignedArea(region.cells.back());
      result.regions.push_back(region);
    }
    result.ok = true;
    return result;
  }

  const std::vector<Polygon2> cells = ConvexDecomposition(Simplify(arena));
  const Eigen::Vector2d n = LongestAxis(arena);
  result.cut_normal_W = n;
  double lo = 0.0, hi = 0.0;
  ProjectExtent(arena, n, &lo, &hi);
  double total = 0.0;
  for (const auto& c : cells) total += SignedArea(c);

  // Cut positions s_0 = lo < s_1 < ... < s_N = hi with AreaBelow(s_k) = k * A / N.
  std::vector<double> cuts{lo};
  for (int k = 1; k < num_agents; ++k) {
    const double target = total * k / num_agents;
    double a = cuts.back(), b = hi;
    for (int it = 0; it < options.max_bisection_iterations; ++it) {
      const double mid = 0.5 * (a + b);
      const double area = AreaBelow(cells, n, mid);
      if (std::abs(area - target) <= 0.01 * options.area_rel_tolerance * total) {
        a = b = mid;
        break;
      }
      (area < target ? a : b) = mid;
    }
    cuts.push_back(0.5 * (a + b));
  }
  cuts.push_back(hi);

  for (int k = 0; k < num_agents; ++k) {
    Region region;
    for (const auto& c : cells) {
      Polygon2 piece = c;
      if (k > 0) piece = ClipHalfPlane(piece, -n, -cuts[k]);
      if (k + 1 < num_agents) piece = ClipHalfPlane(piece, n, cuts[k + 1]);
      piece = Simplify(piece, 1e-9);
      const double area = SignedArea(piece);
      if (piece.size() >= 3 && area > 1e-9 * total) {
        region.cells.push_back(piece);
        region.area_m2 += area;
      }
    }
    if (std::abs(region.area_m2 - total / num_agents) > options.area_rel_tolerance * total) {
      std::ostringstream err;
      err << "automatic split: region " << k << " has " << region.area_m2 << " m^2, expected "
          << total / num_agents;
      result.error = err.str();
      return result;
    }
    result.regions.push_back(region);
  }
  result.ok = true;
  return result;
}

}  // namespace magpie::planning
