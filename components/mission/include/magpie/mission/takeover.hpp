// Region takeover: when a team member is lost, the others re-split the unswept remainder of its
// region among themselves and sweep it, with no negotiation round: every agent computes the same
// split from the same inputs (the team's sweep plans, which all agents derive from the same
// arena split and parameters, and each agent's broadcast progress).
//
// Inputs per team member (its AgentState): its team index, when it was last heard, how far it
// has flown its own sweep (sweep_next_index of sweep_waypoints) and whether it is on the ground.
// A member is lost when it was heard before and has been silent for lost_timeout_s, or when it
// is on the ground with part of its sweep left (a landing forced by the battery, the estimator,
// a failsafe). A member never heard is lost once the caller's own flight has lasted
// never_heard_timeout_s (discovery is done long before that). One that is heard again in the
// air is included again: its region leaves the remainder, and it takes part in the splits.
//
// Split of a lost member's remainder (waypoints [next, end) of its plan, next as last heard): the
// remainder's legs are cut into as many contiguous pieces of about equal path length as there
// are members not lost (the caller included), the pieces in flight order going to those members
// in team-index order. Agents that heard different progress values (a sample lost in the last
// moment) compute boundaries that differ by the legs in between: those legs are swept twice or,
// in the worst case, by nobody; in a partition, where one side thinks a member lost and the
// other does not, the one that thinks it lost sweeps its piece in addition (time, never a gap:
// the member itself, or whoever sees it lost, sweeps the rest). Reactive avoidance keeps the
// agents apart either way.
//
// Helping a live member (the same rules, for load balance): an agent with nothing left to do (its
// own sweep, its takeover pieces and its revisits done) offers to sweep the tail [begin, end) of
// a live member's own sweep, the member whose remainder it shortens most; it announces the
// offer in its AgentState (help_region, help_begin_index, help_next_index: its progress on the
// piece). The helped member stops its own sweep at begin while the offer stands and its helper
// is live; once the helper reports the piece done (help_next_index = end), that tail counts as
// flown. One helper per member: of two offers on the same member the one from the smaller team
// index stands, the other is withdrawn. A helper that is lost before it is done gives the tail
// back: the member sweeps it itself. A member that is helping is not helped.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/planning/sweep_planner.hpp"

namespace magpie::mission {

struct TakeoverOptions {
  bool enabled = true;
  double lost_timeout_s = 5.0;          // silent this long after being heard: lost, (0, 600] s
  double never_heard_timeout_s = 30.0;  // never heard this long into our flight: lost, (0, 3600] s
  // A lost member's vehicle is a keep-out box this wide around its last position (half width,
  // m; its size plus the drift of a failsafe landing), (0, 20] m.
  double lost_vehicle_radius_m = 1.5;
  // Helping live members: offer only when it shortens the member's remainder by at least
  // help_min_gain_m of sweep path (the helper's own transit counted at the cruise/transit speed
  // ratio), (0, 1e4] m.
  bool help_enabled = true;
  double help_min_gain_m = 10.0;
  // A cut inside the leg a member flies is at least this far ahead of it, [0, 1e3] m.
  double help_ahead_m = 10.0;

  std::string Validate() const;
};

// What the caller knows of one team member (from its AgentState).
struct MemberState {
  int index = -1;                // team index (its region); -1: never heard
  int64_t last_heard_ns = -1;    // stamp of its last AgentState
  uint32_t sweep_next_index = 0;  // its own sweep: waypoints flown
  uint32_t sweep_waypoints = 0;   // its own sweep: waypoints in total
  uint32_t sweep_end = 0;         // its own sweep ends here (a helper sweeps the rest)
  bool on_ground = false;         // landed / idle
  // Its help offer: it sweeps [help_begin, end) of member help_region's plan and has flown up to
  // help_next (help_region -1: none).
  int help_region = -1;
  uint32_t help_begin = 0;
  uint32_t help_next = 0;
  double help_begin_fraction = 0.0;  // the offer starts inside a leg (TakeoverPiece)
  double sweep_end_fraction = 0.0;   // its own sweep ends inside the leg into sweep_end
  Eigen::Vector2d p_W = Eigen::Vector2d::Constant(std::nan(""));  // last heard position, m
};

// A piece of a lost member's region for one agent to sweep: waypoints [begin, end) of
// plans[region].
struct TakeoverPiece {
  int region = -1;
  size_t begin = 0, end = 0;
  // A help offer may start inside a sweep leg: with begin_fraction f in (0, 1), waypoint begin is
  // a leg's end and the piece starts at CutPoint (f of the way along the leg from waypoint
  // begin - 1); the member stops there. 0: the piece starts at waypoint begin.
  double begin_fraction = 0.0;
  bool operator==(const TakeoverPiece& o) const {
    return region == o.region && begin == o.begin && end == o.end &&
           begin_fraction == o.begin_fraction;
  }
};

// Where a cut (waypoint index, fraction) of `plan` lies: waypoint `index` for fraction 0, else
// fraction of the way from waypoint index - 1 to waypoint index.
Eigen::Vector3d CutPoint(const planning::SweepPlan& plan, size_t index, double fraction);

// Lost members, by the rules above. members[i] describes team index i (the caller's own entry is
// ignored); flight_s: how long the caller has been flying (for never-heard members).
std::vector<int> LostMembers(const std::vector<MemberState>& members, int own_index,
                             int64_t now_ns, double flight_s, const TakeoverOptions& options);

// The pieces of every lost member's remainder that team member `own_index` sweeps, in region
// order. plans[i]: member i's sweep plan; lost: from LostMembers; next[i]: member i's progress as
// heard (0 if never heard). Members in `lost` get nothing.
std::vector<TakeoverPiece> SplitRemainder(const std::vector<planning::SweepPlan>& plans,
                                          const std::vector<int>& lost,
                                          const std::vector<size_t>& next, int own_index);

// The piece of a live member's own sweep that `own_index` (at p_own_W, nothing left to do)
// should offer to sweep: over the members not lost, heard, in the air, flying the plan we hold
// for them, not helping and not helped, the tail [k, end) of the one whose remainder (waypoints
// from its sweep_next_index to its sweep_end) it shortens most, cut at a leg start or inside a
// leg (tenths of it, at least help_ahead_m ahead of the member's heard position when on the leg
// it flies) to minimise max(its part, our part + our transit to the cut x transit_factor).
// Members whose sweep already ends inside a leg are not helped again. region -1 when no offer
// saves help_min_gain_m. transit_factor: cruise speed / transit speed, (0, 1].
TakeoverPiece ChooseHelp(const std::vector<planning::SweepPlan>& plans,
                         const std::vector<MemberState>& members, const std::vector<int>& lost,
                         int own_index, const Eigen::Vector2d& p_own_W, double transit_factor,
                         const TakeoverOptions& options);

// Whether our offer still stands: the member is not lost and has not flown past its begin, and
// no live member with a smaller team index offers on the same member.
bool HelpStands(const TakeoverPiece& offer, const std::vector<MemberState>& members,
                const std::vector<int>& lost, int own_index);

// The helped member's view: the offer on own_index that stands (smallest helper index among
// helpers not lost; one on the ground counts only once its piece is done, i.e. help_next reached
// own_waypoints), or nullptr.
const MemberState* StandingOffer(const std::vector<MemberState>& members,
                                 const std::vector<int>& lost, int own_index,
                                 size_t own_waypoints);

}  // namespace magpie::mission
