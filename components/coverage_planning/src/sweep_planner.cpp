#include "magpie/planning/sweep_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace magpie::planning {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Cell frame: a = p . u (along the legs), b = p . w (across), w = u rotated +90 deg.
struct Frame {
  Eigen::Vector2d u;
  Eigen::Vector2d w;
  Eigen::Vector2d ToWorld(double a, double b) const { return a * u + b * w; }
};

// Chord of the convex polygon on the line p . w = b, as [a0, a1] along u. False when empty.
bool ChordAt(const Polygon2& cell, const Frame& f, double b, double* a0, double* a1) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  const size_t n = cell.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = cell[i];
    const Eigen::Vector2d& q = cell[(i + 1) % n];
    const double bp = p.dot(f.w) - b;
    const double bq = q.dot(f.w) - b;
    if (bp == 0.0) {
      lo = std::min(lo, p.dot(f.u));
      hi = std::max(hi, p.dot(f.u));
    }
    if ((bp < 0.0 && bq > 0.0) || (bp > 0.0 && bq < 0.0)) {
      const double t = bp / (bp - bq);
      const double a = (p + t * (q - p)).dot(f.u);
      lo = std::min(lo, a);
      hi = std::max(hi, a);
    }
  }
  if (!(lo <= hi)) return false;
  *a0 = lo;
  *a1 = hi;
  return true;
}

struct Line {
  double b;   // across position
  double a0;  // leg from a0 ...
  double a1;  // ... to a1 (a0 <= a1)
};

std::vector<Line> CellLines(const Polygon2& cell, const Frame& f, const SweepOptions& o) {
  const double d = o.LineSpacingM();
  const double reach = (1.0 - o.overlap) * 0.5 * o.FootprintAlongM();
  double bmin = 0.0, bmax = 0.0;
  ProjectExtent(cell, f.w, &bmin, &bmax);
  std::vector<double> positions;
  const double height = bmax - bmin;
  if (height <= d) {
    positions.push_back(0.5 * (bmin + bmax));
  } else {
    const int n = static_cast<int>(std::ceil((height - d) / d - 1e-9)) + 1;
    for (int i = 0; i + 1 < n; ++i) positions.push_back(bmin + 0.5 * d + i * d);
    positions.push_back(bmax - 0.5 * d);
  }
  std::vector<Line> lines;
  for (size_t i = 0; i < positions.size(); ++i) {
    const double b = positions[i];
    double c0 = 0.0, c1 = 0.0;
    if (!ChordAt(cell, f, b, &c0, &c1)) continue;
    // Extent of the cell within the strip this line is responsible for.
    const double half = positions.size() == 1 ? 0.5 * height + 1e-9 : 0.5 * d;
    Polygon2 band = ClipHalfPlane(cell, f.w, b + half);
    band = ClipHalfPlane(band, -f.w, -(b - half));
    double e0 = c0, e1 = c1;
    if (!band.empty()) ProjectExtent(band, f.u, &e0, &e1);
    const double in0 = c0 + o.inset_m;
    const double in1 = c1 - o.inset_m;
    Line line{b, std::max(in0, e0 + reach), std::min(in1, e1 - reach)};
    if (line.a0 > line.a1) {
      // Short chord: one point, as central as the inset allows.
      double m = 0.5 * (e0 + e1);
      m = in0 <= in1 ? std::clamp(m, in0, in1) : 0.5 * (c0 + c1);
      line.a0 = line.a1 = m;
    }
    lines.push_back(line);
  }
  return lines;
}

// Waypoints (2D) of the cell's lines in one of four orders.
std::vector<Eigen::Vector2d> Ordered(const std::vector<Line>& lines, const Frame& f,
                                     bool reverse_lines, bool first_backwards,
                                     std::vector<std::pair<double, double>>* leg_b_a = nullptr) {
  std::vector<Eigen::Vector2d> pts;
  const size_t n = lines.size();
  for (size_t k = 0; k < n; ++k) {
    const Line& l = lines[reverse_lines ? n - 1 - k : k];
    const bool backwards = first_backwards != (k % 2 == 1);
    const double s = backwards ? l.a1 : l.a0;
    const double e = backwards ? l.a0 : l.a1;
    pts.push_back(f.ToWorld(s, l.b));
    pts.push_back(f.ToWorld(e, l.b));
    if (leg_b_a) leg_b_a->push_back({s, e});
  }
  return pts;
}

// Midpoint of the longest common stretch of an edge of `a` and an edge of `b` (adjacent convex
// cells share a boundary segment). False when they share none.
bool SharedEdgeMidpoint(const Polygon2& a, const Polygon2& b, Eigen::Vector2d* mid) {
  double best = 1e-6;
  bool found = false;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d p0 = a[i];
    const Eigen::Vector2d p1 = a[(i + 1) % a.size()];
    const double len = (p1 - p0).norm();
    if (len < 1e-9) continue;
    const Eigen::Vector2d dir = (p1 - p0) / len;
    for (size_t j = 0; j < b.size(); ++j) {
      const Eigen::Vector2d q0 = b[j];
      const Eigen::Vector2d q1 = b[(j + 1) % b.size()];
      auto off_line = [&](const Eigen::Vector2d& q) {
        const Eigen::Vector2d d = q - p0;
        return std::abs(dir.x() * d.y() - dir.y() * d.x());
      };
      if (off_line(q0) > 1e-6 || off_line(q1) > 1e-6) continue;
      const double t0 = std::max(0.0, std::min((q0 - p0).dot(dir), (q1 - p0).dot(dir)));
      const double t1 = std::min(len, std::max((q0 - p0).dot(dir), (q1 - p0).dot(dir)));
      if (t1 - t0 > best) {
        best = t1 - t0;
        *mid = p0 + 0.5 * (t0 + t1) * dir;
        found = true;
      }
    }
  }
  return found;
}

}  // namespace

std::string SweepOptions::Validate() const {
  std::ostringstream err;
  if (!(altitude_m > 0.0 && altitude_m <= 200.0)) {
    err << "altitude_m = " << altitude_m << ", expected (0, 200] m";
  } else if (!(fov_x_rad > 0.0 && fov_x_rad < kPi)) {
    err << "fov_x_rad = " << fov_x_rad << ", expected (0, pi) rad";
  } else if (!(fov_y_rad > 0.0 && fov_y_rad < kPi)) {
    err << "fov_y_rad = " << fov_y_rad << ", expected (0, pi) rad";
  } else if (!(overlap >= 0.0 && overlap < 1.0)) {
    err << "overlap = " << overlap << ", expected [0, 1)";
  } else if (!(inset_m >= 0.0 && inset_m <= 50.0)) {
    err << "inset_m = " << inset_m << ", expected [0, 50] m";
  } else if (!(coverage_resolution_m >= 0.001 && coverage_resolution_m <= 5.0)) {
    err << "coverage_resolution_m = " << coverage_resolution_m << ", expected [0.001, 5] m";
  }
  return err.str();
}

double SweepOptions::FovAcrossRad() const { return std::min(fov_x_rad, fov_y_rad); }
double SweepOptions::FovAlongRad() const { return std::max(fov_x_rad, fov_y_rad); }
double SweepOptions::FootprintAcrossM() const {
  return 2.0 * altitude_m * std::tan(0.5 * FovAcrossRad());
}
double SweepOptions::FootprintAlongM() const {
  return 2.0 * altitude_m * std::tan(0.5 * FovAlongRad());
}
double SweepOptions::LineSpacingM() const {
  return MaxLineSpacing(altitude_m, FovAcrossRad(), overlap);
}

double MaxLineSpacing(double altitude_m, double fov_rad, double overlap) {
  return (1.0 - overlap) * 2.0 * altitude_m * std::tan(0.5 * fov_rad);  // eq. 1
}

SweepPlan PlanSweep(const Region& region, const Eigen::Vector2d& start_W,
                    const SweepOptions& options) {
  SweepPlan plan;
  plan.error = options.Validate();
  if (!plan.error.empty()) {
    plan.error = "options: " + plan.error;
    return plan;
  }
  if (!start_W.allFinite()) {
    plan.error = "start_W is not finite";
    return plan;
  }
  if (region.cells.empty()) {
    plan.error = "region has no cells";
    return plan;
  }
  for (size_t c = 0; c < region.cells.size(); ++c) {
    if (!IsConvex(region.cells[c], 1e-6)) {
      plan.error = "region cell " + std::to_string(c) + " is not a convex CCW polygon";
      return plan;
    }
  }
  plan.line_spacing_m = options.LineSpacingM();
  plan.footprint_across_m = options.FootprintAcrossM();
  plan.footprint_along_m = options.FootprintAlongM();
  plan.cells = region.cells;
  plan.sweep_direction_W.resize(region.cells.size());

  std::vector<std::vector<Line>> lines(region.cells.size());
  std::vector<Frame> frames(region.cells.size());
  for (size_t c = 0; c < region.cells.size(); ++c) {
    const Eigen::Vector2d u = LongestEdgeDirection(region.cells[c]);
    frames[c] = Frame{u, Eigen::Vector2d(-u.y(), u.x())};
    plan.sweep_direction_W[c] = u;
    lines[c] = CellLines(region.cells[c], frames[c], options);
  }

  // Adjacency of the cells (a shared boundary stretch) and the middle of each shared stretch.
  const size_t n_cells = region.cells.size();
  std::vector<std::vector<bool>> adjacent(n_cells, std::vector<bool>(n_cells, false));
  std::vector<std::vector<Eigen::Vector2d>> doors(
      n_cells, std::vector<Eigen::Vector2d>(n_cells, Eigen::Vector2d::Zero()));
  for (size_t a = 0; a < n_cells; ++a) {
    for (size_t b = a + 1; b < n_cells; ++b) {
      Eigen::Vector2d mid;
      if (SharedEdgeMidpoint(region.cells[a], region.cells[b], &mid)) {
        adjacent[a][b] = adjacent[b][a] = true;
        doors[a][b] = doors[b][a] = mid;
      }
    }
  }
  int current = -1;
  std::vector<bool> done(region.cells.size(), false);
  Eigen::Vector2d at = start_W;
  int leg_index = 0;
  for (size_t visited = 0; visited < region.cells.size(); ++visited) {
    // Nearest (cell, order) to the current position; ties keep the first found.
    double best = std::numeric_limits<double>::infinity();
    size_t best_cell = 0;
    int best_order = 0;
    // Prefer cells adjacent to the current one (the path then stays inside the region).
    bool any_adjacent = false;
    for (size_t c = 0; c < region.cells.size() && current >= 0; ++c) {
      any_adjacent = any_adjacent || (!done[c] && !lines[c].empty() && adjacent[current][c]);
    }
    for (size_t c = 0; c < region.cells.size(); ++c) {
      if (done[c] || lines[c].empty()) continue;
      if (any_adjacent && !adjacent[current][c]) continue;
      for (int order = 0; order < 4; ++order) {
        const auto pts = Ordered(lines[c], frames[c], order & 1, order & 2);
        const double dist = (pts.front() - at).norm();
        if (dist < best - 1e-9) {
          best = dist;
          best_cell = c;
          best_order = order;
        }
      }
    }
    if (!std::isfinite(best)) break;
    done[best_cell] = true;
    const Frame& f = frames[best_cell];
    const auto pts = Ordered(lines[best_cell], f, best_order & 1, best_order & 2);
    const double yaw = std::atan2(f.u.y(), f.u.x());
    if (current >= 0) {
      // Through the shared edges of the cells between (breadth-first over adjacency); a straight
      // hop when the cells are not connected.
      const int n = static_cast<int>(region.cells.size());
      std::vector<int> from(static_cast<size_t>(n), -2);
      std::vector<int> queue{current};
      from[static_cast<size_t>(current)] = -1;
      for (size_t q = 0; q < queue.size(); ++q) {
        for (int c = 0; c < n; ++c) {
          if (from[static_cast<size_t>(c)] == -2 && adjacent[queue[q]][c]) {
            from[static_cast<size_t>(c)] = queue[q];
            queue.push_back(c);
          }
        }
      }
      std::vector<int> chain;
      for (int c = static_cast<int>(best_cell); c >= 0 && from[static_cast<size_t>(c)] != -2;
           c = from[static_cast<size_t>(c)]) {
        chain.push_back(c);
      }
      if (!chain.empty() && chain.back() == current) {
        for (size_t k = chain.size() - 1; k > 0; --k) {
          const Eigen::Vector2d door = doors[chain[k]][chain[k - 1]];
          Waypoint wp;
          wp.p_W = Eigen::Vector3d(door.x(), door.y(), options.altitude_m);
          wp.yaw_rad = yaw;
          wp.kind = WaypointKind::kTransit;
          wp.cell = chain[k - 1];
          wp.leg = leg_index;
          plan.waypoints.push_back(wp);
        }
      }
    }
    current = static_cast<int>(best_cell);
    for (size_t i = 0; i + 1 < pts.size(); i += 2) {
      for (int k = 0; k < 2; ++k) {
        Waypoint wp;
        wp.p_W = Eigen::Vector3d(pts[i + k].x(), pts[i + k].y(), options.altitude_m);
        wp.yaw_rad = yaw;
        wp.kind = k == 0 ? WaypointKind::kLegStart : WaypointKind::kLegEnd;
        wp.cell = static_cast<int>(best_cell);
        wp.leg = leg_index;
        plan.waypoints.push_back(wp);
      }
      plan.legs.push_back(SweepLeg{pts[i], pts[i + 1], static_cast<int>(best_cell)});
      ++leg_index;
    }
    at = pts.back();
  }
  Eigen::Vector2d prev = start_W;
  for (size_t i = 0; i < plan.waypoints.size(); ++i) {
    const Eigen::Vector2d p = plan.waypoints[i].p_W.head<2>();
    if (i > 0) plan.length_m += (p - prev).norm();
    prev = p;
  }
  plan.ok = !plan.waypoints.empty();
  if (!plan.ok) plan.error = "no sweep line fits in the region";
  return plan;
}

double CoveredFraction(const SweepPlan& plan, double resolution_m) {
  if (!(resolution_m > 0.0) || plan.cells.empty()) return 0.0;
  const double half_w = 0.5 * plan.footprint_across_m;
  const double half_l = 0.5 * plan.footprint_along_m;
  long total = 0;
  long covered = 0;
  std::vector<std::pair<long, long>> spans;
  for (size_t c = 0; c < plan.cells.size(); ++c) {
    const Polygon2& cell = plan.cells[c];
    const Eigen::Vector2d u = c < plan.sweep_direction_W.size() ? plan.sweep_direction_W[c]
                                                                 : Eigen::Vector2d::UnitX();
    const Frame f{u, Eigen::Vector2d(-u.y(), u.x())};
    double amin = 0.0, amax = 0.0, bmin = 0.0, bmax = 0.0;
    ProjectExtent(cell, f.u, &amin, &amax);
    ProjectExtent(cell, f.w, &bmin, &bmax);
    // Footprint rectangles of this cell's legs in the cell frame.
    struct Rect {
      double a0, a1, b0, b1;
    };
    std::vector<Rect> rects;
    for (const auto& leg : plan.legs) {
      if (leg.cell != static_cast<int>(c)) continue;
      const double s = leg.start_W.dot(f.u);
      const double e = leg.end_W.dot(f.u);
      const double b = 0.5 * (leg.start_W.dot(f.w) + leg.end_W.dot(f.w));
      rects.push_back({std::min(s, e) - half_l, std::max(s, e) + half_l, b - half_w, b + half_w});
    }
    const long rows = static_cast<long>(std::ceil((bmax - bmin) / resolution_m));
    for (long j = 0; j < rows; ++j) {
      const double b = bmin + (static_cast<double>(j) + 0.5) * resolution_m;
      double c0 = 0.0, c1 = 0.0;
      if (!ChordAt(cell, f, b, &c0, &c1)) continue;
      auto first = [&](double a) {
        return static_cast<long>(std::ceil((a - amin) / resolution_m - 0.5));
      };
      auto last = [&](double a) {
        return static_cast<long>(std::floor((a - amin) / resolution_m - 0.5));
      };
      const long i0 = first(c0);
      const long i1 = last(c1);
      if (i1 < i0) continue;
      total += i1 - i0 + 1;
      spans.clear();
      for (const auto& r : rects) {
        if (b < r.b0 || b > r.b1) continue;
        const long s0 = std::max(i0, first(r.a0));
        const long s1 = std::min(i1, last(r.a1));
        if (s1 >= s0) spans.push_back({s0, s1});
      }
      std::sort(spans.begin(), spans.end());
      long reach = i0 - 1;
      for (const auto& s : spans) {
        if (s.second <= reach) continue;
        covered += s.second - std::max(s.first, reach + 1) + 1;
        reach = s.second;
      }
    }
  }
  return total > 0 ? static_cast<double>(covered) / static_cast<double>(total) : 0.0;
}

size_t NearestRemainingWaypoint(const SweepPlan& plan, const SweepProgress& progress,
                                const Eigen::Vector3d& p_W) {
  size_t best = plan.waypoints.size();
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = progress.next_index; i < plan.waypoints.size(); ++i) {
    const double d = (plan.waypoints[i].p_W - p_W).norm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

}  // namespace magpie::planning
