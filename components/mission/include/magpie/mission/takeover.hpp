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
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "magpie/planning/sweep_planner.hpp"

namespace magpie::mission {

struct TakeoverOptions {
  bool enabled = true;
  double lost_timeout_s = 5.0;          // silent this long after being heard: lost, (0, 600] s
  double never_heard_timeout_s = 30.0;  // never heard this long into our flight: lost, (0, 3600] s
  // A lost member's vehicle is a keep-out box this wide around its last position (half width,
  // m; its size plus the drift of a failsafe landing), (0, 20] m.
  double lost_vehicle_radius_m = 1.5;

  std::string Validate() const;
};

// What the caller knows of one team member (from its AgentState).
struct MemberState {
  int index = -1;                // team index (its region); -1: never heard
  int64_t last_heard_ns = -1;    // stamp of its last AgentState
  uint32_t sweep_next_index = 0;  // its own sweep: waypoints flown
  uint32_t sweep_waypoints = 0;   // its own sweep: waypoints in total
  bool on_ground = false;         // landed / idle
};

// A piece of a lost member's region for one agent to sweep: waypoints [begin, end) of
// plans[region].
struct TakeoverPiece {
  int region = -1;
  size_t begin = 0, end = 0;
  bool operator==(const TakeoverPiece& o) const {
    return region == o.region && begin == o.begin && end == o.end;
  }
};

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

}  // namespace magpie::mission
