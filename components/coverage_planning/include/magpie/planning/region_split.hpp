// Splitting the arena into one region per agent (paper Sec. "Decentralized Finite State Machine":
// "we separate it into three convex regions").
//
// Supported arenas: any simple counter-clockwise polygon (ENU metres).
//  - Manual regions (the scenario's `arena.regions`): each must be convex, inside the arena,
//    non-overlapping, and together cover the arena; one region per agent.
//  - Automatic split of a convex arena: N-1 cuts perpendicular to the arena's longest axis (the
//    edge direction with the largest extent of the arena), each placed by bisection so that every
//    part has area A/N. Every part is convex (a convex polygon intersected with a slab).
//  - Automatic split of a non-convex arena: a Hertel-Mehlhorn convex decomposition first, then the
//    same slab cuts applied to every convex cell. An agent's region is then a set of convex cells
//    (still exactly A/N in total); a slab through e.g. a U-shaped arena gives one agent two
//    disjoint cells, which the sweep planner visits one after the other.
#pragma once

#include <string>
#include <vector>

#include "magpie/planning/polygon.hpp"

namespace magpie::planning {

// One agent's region: one or more convex cells (exactly one for a convex arena or manual regions).
struct Region {
  std::vector<Polygon2> cells;  // each convex, counter-clockwise, ENU metres
  double area_m2 = 0.0;         // total area of the cells

  Eigen::Vector2d Centroid() const;  // area-weighted centroid of the cells
};

struct RegionSplitOptions {
  double tolerance_m = 0.01;          // manual regions may stick out of the arena / overlap by this
                                      // much (boundary slack), metres, [0, 1]
  double area_rel_tolerance = 1e-6;   // automatic split: |area_i - A/N| <= this * A, (0, 0.01]
  int max_bisection_iterations = 100; // automatic split: cut bisection iterations, [10, 200]
  int max_agents = 64;                // [1, 1000]

  // Empty when valid, else a message naming the field and the expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct RegionSplitResult {
  bool ok = false;
  std::string error;            // why it failed (names the region / check), empty when ok
  std::vector<Region> regions;  // one per agent, in agent order
  Eigen::Vector2d cut_normal_W = Eigen::Vector2d::UnitX();  // automatic split: axis of the cuts
};

// Checks manual regions against the arena: count == num_agents, each simple, CCW and convex,
// inside the arena, pairwise non-overlapping and covering the arena (all within the tolerance,
// areas within tolerance_m times the arena perimeter). Empty string when valid.
std::string ValidateManualRegions(const Polygon2& arena, const std::vector<Polygon2>& regions,
                                  int num_agents, const RegionSplitOptions& options);

// Manual regions when `manual_regions` is not empty (validated), else the automatic split.
RegionSplitResult SplitArena(const Polygon2& arena, int num_agents,
                             const std::vector<Polygon2>& manual_regions,
                             const RegionSplitOptions& options = RegionSplitOptions());

// Area of the intersection of a convex polygon with a simple polygon (via its convex
// decomposition), m^2.
double IntersectionArea(const Polygon2& convex, const std::vector<Polygon2>& convex_cells);

}  // namespace magpie::planning
