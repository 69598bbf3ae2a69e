// Zig-zag coverage sweep of one agent's region (paper eq. 1 and Fig. "exploration").
//
// Line spacing (paper eq. 1):  d_max = (1 - delta) * 2 * z * tan(alpha / 2)
// with z the altitude above ground, alpha the camera FOV across the sweep direction and delta the
// overlap. The camera looks straight down and the MAV holds its yaw along each leg
// (Waypoint::yaw_rad), so the footprint is a rectangle 2 z tan(fov_across/2) wide across the leg
// and 2 z tan(fov_along/2) long along it. We take the NARROWER of the camera's two FOVs across the
// sweep (fov_across = min(fov_x, fov_y)), so the spacing is safe whichever image axis ends up
// across the track, and the wider one along it.
//
// Per convex cell: the legs run parallel to the cell's longest edge (fewest turns); the first
// line sits d_max/2 inside the cell's extent and the lines follow at exactly d_max, the last one
// clamped to d_max/2 from the far side (so the last gap may be shorter). Each leg spans the cell's
// extent within the strip this line is responsible for, shortened at each end by
// (1 - delta) * footprint_along / 2 since the footprint reaches beyond the MAV, and clipped to stay
// `inset_m` inside the cell: all turns lie inside the (convex) cell. Of the four possible orders
// (first/last line, either end) the one starting nearest the previous position is taken; cells of
// a multi-cell region are visited nearest first, passing through the middle of the shared edge
// when two consecutive cells are adjacent (so the path stays inside the region); the hop between
// non-adjacent cells (e.g. the two arms of a U-shaped arena) is a straight line, to be routed by
// the caller if it must avoid something.
#pragma once

#include <string>
#include <vector>

#include "magpie/planning/polygon.hpp"
#include "magpie/planning/region_split.hpp"

namespace magpie::planning {

struct SweepOptions {
  double altitude_m = 10.0;      // z, flight altitude above the ground (world z), (0, 200] m
  double fov_x_rad = 1.2;        // camera FOV along the image x axis, (0, pi) rad
  double fov_y_rad = 0.95;       // camera FOV along the image y axis, (0, pi) rad
  double overlap = 0.2;          // delta, view overlap between neighbouring lines, [0, 1)
  double inset_m = 0.5;          // waypoints kept this far inside the cell (along a leg), [0, 50] m
  double coverage_resolution_m = 0.05;  // raster cell for CoveredFraction, [0.001, 5] m

  // Empty when valid, else a message naming the field and the expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }

  double FovAcrossRad() const;         // min(fov_x, fov_y)
  double FovAlongRad() const;          // max(fov_x, fov_y)
  double FootprintAcrossM() const;     // 2 z tan(fov_across / 2)
  double FootprintAlongM() const;      // 2 z tan(fov_along / 2)
  double LineSpacingM() const;         // d_max, eq. 1
};

// Paper eq. 1: d_max = (1 - overlap) * 2 * altitude * tan(fov / 2), metres.
double MaxLineSpacing(double altitude_m, double fov_rad, double overlap);

enum class WaypointKind {
  kLegStart,  // start of a sweep leg (camera footprint sweeps from here ...)
  kLegEnd,    // ... to here
  kDetour,    // inserted around an obstacle (see ObstacleMap::RouteAroundObstacles)
  kTransit,   // between two cells of a multi-cell region: the middle of their shared edge
};

struct Waypoint {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // ENU metres
  double yaw_rad = 0.0;   // heading to hold (ENU, from east, counter-clockwise): the leg direction
  WaypointKind kind = WaypointKind::kLegStart;
  int cell = 0;           // index of the region cell
  int leg = 0;            // index of the leg within the whole plan
};

struct SweepLeg {
  Eigen::Vector2d start_W = Eigen::Vector2d::Zero();
  Eigen::Vector2d end_W = Eigen::Vector2d::Zero();
  int cell = 0;
};

struct SweepPlan {
  bool ok = false;
  std::string error;
  std::vector<Waypoint> waypoints;     // in flight order
  std::vector<SweepLeg> legs;          // in flight order
  std::vector<Eigen::Vector2d> sweep_direction_W;  // per cell, unit
  std::vector<Polygon2> cells;         // the region's cells
  double line_spacing_m = 0.0;         // d_max used
  double footprint_across_m = 0.0;
  double footprint_along_m = 0.0;
  double length_m = 0.0;               // horizontal path length through all waypoints
  int skipped_waypoints = 0;           // dropped because inside an obstacle's clearance
};

// Plans the sweep of `region` starting near `start_W` (xy used), at options.altitude_m.
SweepPlan PlanSweep(const Region& region, const Eigen::Vector2d& start_W,
                    const SweepOptions& options);

// Fraction of the region's area (cells in plan.cells) seen by the camera footprint along the sweep
// legs, by rasterising each cell at `resolution_m` (centres of raster cells inside the cell, tested
// against the legs' footprint rectangles). Crossovers between legs are not counted (conservative).
double CoveredFraction(const SweepPlan& plan, double resolution_m);

// Resuming a sweep: `next_index` is the waypoint the MAV is flying to; `resume_W` is where it broke
// off (on the current leg) so that on resumption it first returns there and no strip is skipped.
struct SweepProgress {
  size_t next_index = 0;
  bool has_resume_point = false;
  Eigen::Vector3d resume_W = Eigen::Vector3d::Zero();

  bool Done(const SweepPlan& plan) const { return next_index >= plan.waypoints.size(); }
  // Remembers the current position as the point to come back to.
  void BreakOff(const Eigen::Vector3d& p_W) {
    has_resume_point = true;
    resume_W = p_W;
  }
};

// Index (>= progress.next_index) of the remaining waypoint nearest to p_W (3D distance), or
// plan.waypoints.size() when none remains.
size_t NearestRemainingWaypoint(const SweepPlan& plan, const SweepProgress& progress,
                                const Eigen::Vector3d& p_W);

}  // namespace magpie::planning
