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

// ---- Helping a live member ----------------------------------------------------------------------

MemberState Live(int index, uint32_t next, const planning::SweepPlan& plan) {
  MemberState m = Heard(index, 100 * kS, next, static_cast<uint32_t>(plan.waypoints.size()));
  m.sweep_end = m.sweep_waypoints;
  return m;
}

// Path length along plan waypoints [a, b).
double PathLength(const planning::SweepPlan& plan, size_t a, size_t b) {
  double s = 0.0;
  for (size_t k = a + 1; k < b; ++k) {
    s += (plan.waypoints[k].p_W - plan.waypoints[k - 1].p_W).head<2>().norm();
  }
  return s;
}

// The offer goes to the member whose remainder it shortens most, starts on a leg and balances the
// two parts (ours with our transit); nobody qualifies when the gain is below help_min_gain_m, or
// the member is on the ground, already helped, helping, or flying a plan we do not hold.
TEST(Help, OffersTheTailOfTheRemainderItShortensMost) {
  const std::vector<planning::SweepPlan> plans = TeamPlans(3);
  TakeoverOptions o;
  std::vector<MemberState> m(3);
  m[1] = Live(1, 0, plans[1]);                                    // its whole sweep left
  m[2] = Live(2, static_cast<uint32_t>(plans[2].waypoints.size()) - 3, plans[2]);  // nearly done
  const Eigen::Vector2d p_own(15, 30);
  const TakeoverPiece offer = ChooseHelp(plans, m, {}, 0, p_own, 0.5, o);
  ASSERT_EQ(offer.region, 1);
  EXPECT_EQ(offer.end, plans[1].waypoints.size());
  EXPECT_GT(offer.begin, 0u);
  const auto& w = plans[1].waypoints;
  if (offer.begin_fraction > 0.0) {  // inside a sweep leg
    EXPECT_LT(offer.begin_fraction, 1.0);
    EXPECT_EQ(w[offer.begin].kind, planning::WaypointKind::kLegEnd);
    EXPECT_EQ(w[offer.begin - 1].kind, planning::WaypointKind::kLegStart);
  } else {
    EXPECT_EQ(w[offer.begin].kind, planning::WaypointKind::kLegStart);
  }
  const Eigen::Vector3d cut = CutPoint(plans[1], offer.begin, offer.begin_fraction);
  const double theirs = PathLength(plans[1], 0, offer.begin) +
                        (cut - w[offer.begin - 1].p_W).head<2>().norm();
  const double ours = PathLength(plans[1], offer.begin, offer.end) +
                      (w[offer.begin].p_W - cut).head<2>().norm() +
                      0.5 * (cut.head<2>() - p_own).norm();
  const double total = PathLength(plans[1], 0, plans[1].waypoints.size());
  EXPECT_LT(std::max(theirs, ours), total - o.help_min_gain_m);
  EXPECT_NEAR(theirs, ours, 0.1 * total + 1.0);  // balanced to a tenth of a leg
  // Its end as it says (a helper swept the rest already): the offer ends there.
  m[1].sweep_end = static_cast<uint32_t>(plans[1].waypoints.size()) - 2;
  EXPECT_EQ(ChooseHelp(plans, m, {}, 0, p_own, 0.5, o).end, m[1].sweep_end);
  m[1] = Live(1, 0, plans[1]);

  auto none = [&](std::vector<MemberState> mm, TakeoverOptions oo, std::vector<int> lost = {}) {
    mm[2] = Live(2, static_cast<uint32_t>(plans[2].waypoints.size()), plans[2]);  // done
    return ChooseHelp(plans, mm, lost, 0, p_own, 0.5, oo).region == -1;
  };
  EXPECT_FALSE(none(m, o));  // the control: member 1 qualifies alone
  TakeoverOptions greedy = o;
  greedy.help_min_gain_m = 1e4;
  EXPECT_TRUE(none(m, greedy));
  TakeoverOptions off = o;
  off.help_enabled = false;
  EXPECT_TRUE(none(m, off));
  EXPECT_TRUE(none(m, o, {1}));  // lost: the takeover splits it instead
  std::vector<MemberState> mm = m;
  mm[1].on_ground = true;
  EXPECT_TRUE(none(mm, o));
  mm = m;
  mm[1].sweep_waypoints += 1;  // another plan than ours
  EXPECT_TRUE(none(mm, o));
  mm = m;
  mm[1].help_region = 2;  // it is helping someone
  EXPECT_TRUE(none(mm, o));
  mm = m;
  mm[2].help_region = 1;  // another helper on it ...
  mm[2].on_ground = false;
  mm[2].help_begin = 4;
  {
    std::vector<MemberState> x = mm;
    EXPECT_EQ(ChooseHelp(plans, x, {}, 0, p_own, 0.5, o).region, -1);
    EXPECT_EQ(ChooseHelp(plans, x, {2}, 0, p_own, 0.5, o).region, 1);  // ... unless it is lost
  }
  mm = m;
  mm[1].sweep_end_fraction = 0.5;  // its sweep already ends inside a leg: not helped again
  EXPECT_TRUE(none(mm, o));
  TakeoverOptions bad = o;
  bad.help_min_gain_m = 0.0;
  EXPECT_NE(bad.Validate().find("help_min_gain_m"), std::string::npos);
  bad = o;
  bad.help_ahead_m = -1.0;
  EXPECT_NE(bad.Validate().find("help_ahead_m"), std::string::npos);
}

// A member on its last leg can still be helped: the cut lies inside that leg, at least
// help_ahead_m ahead of the member's position; no cut when the leg left is shorter than that.
TEST(Help, AMemberOnItsLastLegIsHelpedFromAPointAheadOfIt) {
  const std::vector<planning::SweepPlan> plans = TeamPlans(3);
  const auto& w = plans[1].waypoints;
  const size_t n = w.size();
  ASSERT_EQ(w[n - 1].kind, planning::WaypointKind::kLegEnd);
  ASSERT_EQ(w[n - 2].kind, planning::WaypointKind::kLegStart);
  std::vector<MemberState> m(3);
  m[1] = Live(1, static_cast<uint32_t>(n - 1), plans[1]);  // flying its last leg ...
  m[1].p_W = (w[n - 2].p_W + 0.1 * (w[n - 1].p_W - w[n - 2].p_W)).head<2>();  // ... 10 % along
  m[2] = Live(2, static_cast<uint32_t>(plans[2].waypoints.size()), plans[2]);
  TakeoverOptions o;
  // We wait at the leg's far end: the best cut is past the middle.
  const Eigen::Vector2d p_own = w[n - 1].p_W.head<2>();
  const TakeoverPiece offer = ChooseHelp(plans, m, {}, 0, p_own, 0.5, o);
  ASSERT_EQ(offer.region, 1);
  EXPECT_EQ(offer.begin, n - 1);
  EXPECT_GT(offer.begin_fraction, 0.1 + o.help_ahead_m / (w[n - 1].p_W - w[n - 2].p_W).head<2>().norm() - 1e-9);
  EXPECT_LT(offer.begin_fraction, 1.0);
  // Nearly at the end: nothing to share.
  m[1].p_W = (w[n - 2].p_W + 0.95 * (w[n - 1].p_W - w[n - 2].p_W)).head<2>();
  EXPECT_EQ(ChooseHelp(plans, m, {}, 0, p_own, 0.5, o).region, -1);
}

// One helper per member: of two offers the one from the smaller team index stands; an offer
// falls when its member is lost or has flown past its begin (it did not stop there).
TEST(Help, TheOfferFromTheSmallerIndexStandsAndAMemberPastTheBeginCancelsIt) {
  const std::vector<planning::SweepPlan> plans = TeamPlans(4);
  std::vector<MemberState> m(4);
  for (int i = 0; i < 4; ++i) m[i] = Live(i, 0, plans[i]);
  const TakeoverPiece offer{1, 4, plans[1].waypoints.size()};
  EXPECT_TRUE(HelpStands(offer, m, {}, 2));
  m[3].help_region = 1;  // a larger index on the same member: ours stands
  EXPECT_TRUE(HelpStands(offer, m, {}, 2));
  m[0].help_region = 1;  // a smaller one: ours falls ...
  EXPECT_FALSE(HelpStands(offer, m, {}, 2));
  EXPECT_TRUE(HelpStands(offer, m, {0}, 2));  // ... unless that helper is lost
  m[0].help_region = -1;
  m[1].sweep_next_index = 4;  // at the begin: stopped there
  EXPECT_TRUE(HelpStands(offer, m, {}, 2));
  m[1].sweep_next_index = 5;  // past it
  EXPECT_FALSE(HelpStands(offer, m, {}, 2));
  m[1].sweep_next_index = 0;
  EXPECT_FALSE(HelpStands(offer, m, {1}, 2));  // the member is lost
}

// The helped member follows the standing offer: the smallest helper index, lost helpers and
// helpers on the ground with their piece unfinished do not count.
TEST(Help, TheHelpedMemberSeesOnlyAnOfferThatStands) {
  std::vector<MemberState> m(4);
  for (int i = 0; i < 4; ++i) m[i] = Heard(i, 100 * kS, 8, 8);
  EXPECT_EQ(StandingOffer(m, {}, 1, 8), nullptr);
  m[3].help_region = 1;
  m[3].help_begin = 6;
  m[2].help_region = 1;
  m[2].help_begin = 4;
  ASSERT_NE(StandingOffer(m, {}, 1, 8), nullptr);
  EXPECT_EQ(StandingOffer(m, {}, 1, 8)->index, 2);
  EXPECT_EQ(StandingOffer(m, {2}, 1, 8)->index, 3);  // lost: the next one
  m[3].on_ground = true;
  m[3].help_next = 7;  // landed before its piece's end
  EXPECT_EQ(StandingOffer(m, {2}, 1, 8), nullptr);
  m[3].help_next = 8;  // landed with its piece done: that counts
  EXPECT_EQ(StandingOffer(m, {2}, 1, 8)->index, 3);
}

}  // namespace
}  // namespace magpie::mission
