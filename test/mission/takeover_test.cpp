// Region takeover: who is lost, and how a lost member's remainder is split (deterministic, no
// gaps between the pieces, nothing for the lost), then the mission flying it.
#include "magpie/mission/takeover.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "magpie/planning/region_split.hpp"

namespace magpie::mission {
namespace {

constexpr int64_t kS = 1'000'000'000;

std::vector<planning::SweepPlan> TeamPlans(int n) {
  const planning::Polygon2 arena{{0, 0}, {90, 0}, {90, 60}, {0, 60}};
  const planning::RegionSplitResult split = planning::SplitArena(arena, n, {});
  EXPECT_TRUE(split.ok) << split.error;
  planning::SweepOptions so;
  so.altitude_m = 8.0;
  std::vector<planning::SweepPlan> plans;
  for (const auto& r : split.regions) plans.push_back(planning::PlanSweep(r, {45, -4}, so));
  return plans;
}

MemberState Heard(int index, int64_t t_ns, uint32_t next, uint32_t total, bool ground = false) {
  MemberState m;
  m.index = index;
  m.last_heard_ns = t_ns;
  m.sweep_next_index = next;
  m.sweep_waypoints = total;
  m.on_ground = ground;
  return m;
}

TEST(Takeover, LostMeansSilentGroundedWithWorkOrNeverHeard) {
  TakeoverOptions o;
  std::vector<MemberState> m(5);
  m[1] = Heard(1, 100 * kS, 3, 10);                // heard just now
  m[2] = Heard(2, 94 * kS, 3, 10);                 // silent 6 s > 5 s
  m[3] = Heard(3, 100 * kS, 4, 10, true);          // landed with work left
  m[4] = Heard(4, 100 * kS, 10, 10, true);         // landed, its region done: not lost
  EXPECT_EQ(LostMembers(m, 0, 100 * kS, 10.0, o), (std::vector<int>{2, 3}));
  m[4] = MemberState();                            // never heard ...
  EXPECT_EQ(LostMembers(m, 0, 100 * kS, 10.0, o), (std::vector<int>{2, 3}));
  EXPECT_EQ(LostMembers(m, 0, 100 * kS, 31.0, o), (std::vector<int>{2, 3, 4}));  // ... too long
  o.enabled = false;
  EXPECT_TRUE(LostMembers(m, 0, 100 * kS, 31.0, o).empty());
  TakeoverOptions bad;
  bad.lost_timeout_s = -1.0;
  EXPECT_NE(bad.Validate().find("lost_timeout_s"), std::string::npos);
}

// The pieces every alive member computes tile the remainder exactly: no gap, no overlap, each
// starting on a leg, every member a share of about equal length; the lost get nothing.
TEST(Takeover, PiecesTileTheRemainderWithoutGapsAndAreTheSameForEveryone) {
  const std::vector<planning::SweepPlan> plans = TeamPlans(4);
  ASSERT_GE(plans[2].waypoints.size(), 8u);  // four legs or more: one for each of three members
  const std::vector<int> lost = {2};
  std::vector<size_t> next(4, 0);
  next[2] = 1;  // it was on its first leg: the leg is swept again from its start
  std::vector<TakeoverPiece> all;
  for (int me : {0, 1, 3}) {
    const auto pieces = SplitRemainder(plans, lost, next, me);
    ASSERT_EQ(pieces.size(), 1u) << me;
    EXPECT_EQ(pieces[0].region, 2);
    EXPECT_EQ(plans[2].waypoints[pieces[0].begin].kind, planning::WaypointKind::kLegStart);
    all.push_back(pieces[0]);
  }
  EXPECT_TRUE(SplitRemainder(plans, lost, next, 2).empty());
  std::sort(all.begin(), all.end(),
            [](const TakeoverPiece& a, const TakeoverPiece& b) { return a.begin < b.begin; });
  EXPECT_EQ(all.front().begin, 0u);
  for (size_t k = 1; k < all.size(); ++k) EXPECT_EQ(all[k].begin, all[k - 1].end);
  EXPECT_EQ(all.back().end, plans[2].waypoints.size());
  // Deterministic: the same inputs, the same pieces.
  EXPECT_EQ(SplitRemainder(plans, lost, next, 1), SplitRemainder(plans, lost, next, 1));
}

// Covered fraction of the whole arena at the end: the members' own sweeps plus the pieces of
// the lost member's remainder, with what it had flown before it was lost.
TEST(Takeover, TheTeamStillCoversTheWholeArena) {
  const std::vector<planning::SweepPlan> plans = TeamPlans(3);
  std::vector<size_t> next(3, 0);
  next[1] = 7;
  // The whole arena as one plan: every member's cells (cell indices offset per member).
  planning::SweepPlan flown;
  std::vector<int> cell_offset;
  for (const auto& p : plans) {
    cell_offset.push_back(static_cast<int>(flown.cells.size()));
    flown.cells.insert(flown.cells.end(), p.cells.begin(), p.cells.end());
    flown.sweep_direction_W.insert(flown.sweep_direction_W.end(), p.sweep_direction_W.begin(),
                                   p.sweep_direction_W.end());
    flown.footprint_across_m = p.footprint_across_m;
    flown.footprint_along_m = p.footprint_along_m;
  }
  // The legs whose start and end lie in waypoints [begin, end) of member j's plan.
  auto add_legs = [&](int j, size_t begin, size_t end) {
    const planning::SweepPlan& p = plans[j];
    for (size_t k = begin; k + 1 < end; ++k) {
      if (p.waypoints[k].kind != planning::WaypointKind::kLegStart) continue;
      size_t e = k + 1;
      while (e < end && p.waypoints[e].kind != planning::WaypointKind::kLegEnd) ++e;
      if (e < end) {
        flown.legs.push_back({p.waypoints[k].p_W.head<2>(), p.waypoints[e].p_W.head<2>(),
                              cell_offset[j] + p.waypoints[k].cell});
      }
    }
  };
  add_legs(0, 0, plans[0].waypoints.size());
  add_legs(2, 0, plans[2].waypoints.size());
  add_legs(1, 0, next[1]);  // what it flew before it was lost (complete legs only)
  const double before = planning::CoveredFraction(flown, 0.25);
  for (int me : {0, 2}) {
    for (const auto& piece : SplitRemainder(plans, {1}, next, me)) {
      add_legs(piece.region, piece.begin, piece.end);
    }
  }
  EXPECT_LT(before, 0.9);  // the lost member's remainder is a real hole ...
  EXPECT_GE(planning::CoveredFraction(flown, 0.25), 0.99);  // ... that the pieces fill
}

}  // namespace
}  // namespace magpie::mission
