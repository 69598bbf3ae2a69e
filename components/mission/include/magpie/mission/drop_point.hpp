// Where over the drop box to release. The box's centre first; when a peer occupies it (a real
// agent releasing, or one that only says it is there: a faulty or malicious member parked over the
// box) for longer than wait_s, another point of the box that nobody occupies: the four corners,
// then the four edge midpoints, inset by margin_m so that the object falls inside.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "magpie/mission/claims.hpp"
#include "magpie/mission/types.hpp"

namespace magpie::mission {

struct DropPointOptions {
  Eigen::Vector2d box_size_m = Eigen::Vector2d(3.0, 3.0);  // x, y extents, each (0, 100] m
  double margin_m = 0.5;             // release points this far inside the walls, [0, size / 2) m
  double occupied_radius_m = 1.2;    // a peer this close (horizontally) occupies a point, (0, 20] m
  double occupied_height_m = 6.0;    // ... if it is lower than this above the box top, (0, 100] m
  double wait_s = 5.0;               // occupied this long before moving to another point, [0, 120] s

  std::string Validate() const;
};

// Release points of a box centred at `center_W`: the centre, then the corners, then the edge
// midpoints (counter-clockwise from -x -y), inset by margin_m. Only the centre for a box too
// small for the margin.
std::vector<Eigen::Vector2d> DropCandidates(const Eigen::Vector2d& center_W, const DropPointOptions& options);

// Whether a fresh peer occupies release point `p_W` (box top at `box_top_z`).
bool DropPointOccupied(const Eigen::Vector2d& p_W, double box_top_z, const std::vector<PeerState>& peers,
                       int64_t now_ns, const ClaimOptions& freshness, const DropPointOptions& options);

// The first candidate nobody occupies; when every one is occupied, the one farthest from its
// nearest occupying peer. Index into `candidates`. After the centre the search starts at corner
// `rotate` mod 4 (then the edge midpoints from the same side): agents that wait at the centre
// together and move at the same instant (each sees the other at the centre, not at a corner)
// pick different corners when they pass their team index.
size_t ChooseDropPoint(const std::vector<Eigen::Vector2d>& candidates, double box_top_z,
                       const std::vector<PeerState>& peers, int64_t now_ns, const ClaimOptions& freshness,
                       const DropPointOptions& options, size_t rotate = 0);

}  // namespace magpie::mission
