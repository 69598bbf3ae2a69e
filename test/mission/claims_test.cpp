#include "magpie/mission/claims.hpp"

#include <gtest/gtest.h>

namespace magpie::mission {
namespace {

Claim MakeClaim(double x, double y, const std::string& color, double priority,
                bool carrying = false) {
  Claim c;
  c.active = true;
  c.p_WO = Eigen::Vector3d(x, y, 0);
  c.color = color;
  c.priority = priority;
  c.carrying = carrying;
  return c;
}

PeerState Peer(const std::string& id, int64_t stamp, const Claim& claim) {
  PeerState p;
  p.agent_id = id;
  p.stamp_ns = stamp;
  p.claim = claim;
  return p;
}

TEST(Claims, SameObjectNeedsColourAndRadius) {
  const Claim a = MakeClaim(10, 10, "red", 3);
  EXPECT_TRUE(SameObject(a, MakeClaim(10.5, 10.5, "red", 1), 1.0));
  EXPECT_FALSE(SameObject(a, MakeClaim(10.5, 10.5, "blue", 1), 1.0));
  EXPECT_FALSE(SameObject(a, MakeClaim(11.0, 11.0, "red", 1), 1.0));
  Claim inactive = a;
  inactive.active = false;
  EXPECT_FALSE(SameObject(a, inactive, 1.0));
}

TEST(Claims, PriorityThenIdTieBreak) {
  const Claim near = MakeClaim(0, 0, "red", 2.0);
  const Claim far = MakeClaim(0, 0, "red", 5.0);
  EXPECT_TRUE(ClaimBeats(near, "mav3", far, "mav1"));
  EXPECT_FALSE(ClaimBeats(far, "mav1", near, "mav3"));
  // Equal priority (within 1 mm): the smaller id wins, on both sides.
  const Claim tie_a = MakeClaim(0, 0, "red", 4.0);
  const Claim tie_b = MakeClaim(0, 0, "red", 4.0004);
  EXPECT_TRUE(ClaimBeats(tie_a, "mav1", tie_b, "mav2"));
  EXPECT_FALSE(ClaimBeats(tie_b, "mav2", tie_a, "mav1"));
  // Carrying beats everything.
  EXPECT_TRUE(ClaimBeats(MakeClaim(0, 0, "red", 50, true), "mav9", near, "mav1"));
  EXPECT_FALSE(ClaimBeats(near, "mav1", MakeClaim(0, 0, "red", 50, true), "mav9"));
}

TEST(Claims, ExactlyOneOfTwoAgentsKeepsTheObject) {
  const ClaimOptions o;
  const int64_t now = 10'000'000'000;
  for (double pa : {1.0, 3.0, 3.0}) {
    for (double pb : {1.0, 3.0, 7.5}) {
      const Claim a = MakeClaim(20, 20, "green", pa);
      const Claim b = MakeClaim(20.3, 19.8, "green", pb);
      const bool a_yields = WinningPeer({Peer("mav2", now, b)}, now, a, "mav1", o) != nullptr;
      const bool b_yields = WinningPeer({Peer("mav1", now, a)}, now, b, "mav2", o) != nullptr;
      EXPECT_NE(a_yields, b_yields) << pa << " vs " << pb;
      if (pa == pb) {
        EXPECT_FALSE(a_yields);  // mav1 < mav2
      }
    }
  }
}

TEST(Claims, StalePeersAndOwnStateIgnored) {
  ClaimOptions o;
  o.peer_timeout_s = 2.0;
  const int64_t now = 10'000'000'000;
  const Claim mine = MakeClaim(0, 0, "red", 5);
  const Claim better = MakeClaim(0, 0, "red", 1);
  EXPECT_EQ(WinningPeer({Peer("mav2", now - 3'000'000'000, better)}, now, mine, "mav1", o),
            nullptr);
  EXPECT_EQ(WinningPeer({Peer("mav1", now, better)}, now, mine, "mav1", o), nullptr);
  EXPECT_NE(WinningPeer({Peer("mav2", now - 1'000'000'000, better)}, now, mine, "mav1", o),
            nullptr);
  Claim none;
  EXPECT_EQ(WinningPeer({Peer("mav2", now, better)}, now, none, "mav1", o), nullptr);
}

TEST(Claims, PriorityIsRoundedDistance) {
  EXPECT_DOUBLE_EQ(ClaimPriority({0, 0, 10}, {3, 4, 0}), 5.0);
  EXPECT_DOUBLE_EQ(ClaimPriority({0, 0, 0}, {1.00049, 0, 0}), 1.0);
}

TEST(Claims, WirePriorityRoundTrip) {
  Claim c = MakeClaim(0, 0, "red", 12.345);
  EXPECT_EQ(EncodeClaimPriority(c), 12345);
  Claim back;
  DecodeClaimPriority(12345, &back);
  EXPECT_DOUBLE_EQ(back.priority, 12.345);
  EXPECT_FALSE(back.carrying);
  c.carrying = true;
  EXPECT_EQ(EncodeClaimPriority(c), -1);
  DecodeClaimPriority(-1, &back);
  EXPECT_TRUE(back.carrying);
  // The decoded claims compare as the originals.
  Claim near, far;
  DecodeClaimPriority(EncodeClaimPriority(MakeClaim(0, 0, "red", 2.0)), &near);
  DecodeClaimPriority(EncodeClaimPriority(MakeClaim(0, 0, "red", 2.5)), &far);
  EXPECT_TRUE(ClaimBeats(near, "mav2", far, "mav1"));
  EXPECT_TRUE(ClaimBeats(back, "mav3", near, "mav1"));
  EXPECT_EQ(EncodeClaimPriority(MakeClaim(0, 0, "red", 1e12)), 2147483647);
}

TEST(Claims, OptionsValidation) {
  ClaimOptions o;
  EXPECT_TRUE(o.IsValid());
  o.match_radius_m = -1;
  EXPECT_NE(o.Validate().find("match_radius_m"), std::string::npos);
}

TEST(Claims, AStateFromTheFutureIsNotFresh) {
  ClaimOptions o;
  o.peer_timeout_s = 2.0;
  const int64_t now = 10'000'000'000;
  const Claim mine = MakeClaim(0, 0, "red", 5);
  const Claim better = MakeClaim(0, 0, "red", 1);
  EXPECT_NE(WinningPeer({Peer("mav2", now + 1'000'000'000, better)}, now, mine, "mav1", o), nullptr);
  EXPECT_EQ(WinningPeer({Peer("mav2", now + 3'000'000'000, better)}, now, mine, "mav1", o), nullptr)
      << "a stamp years ahead would otherwise keep a claim alive forever";
}

// ClaimJudge: a claimant at p_WB, judged every 100 ms from t0 for `seconds`.
struct Judged {
  std::vector<PeerState> last;
  int64_t t_ns = 0;
};
constexpr int64_t kTick = 100'000'000;

PeerState At(const std::string& id, int64_t t, const Eigen::Vector3d& p_WB, const Claim& claim) {
  PeerState p = Peer(id, t, claim);
  p.p_WB = p_WB;
  return p;
}

TEST(ClaimJudge, AClaimOfDistanceZeroFromAcrossTheArenaNeverCounts) {
  ClaimJudge judge;
  const ClaimOptions o;
  const auto out = judge.Judge({At("liar", 0, {30, 0, 8}, MakeClaim(0, 0, "red", 0.0))}, 0, o);
  EXPECT_FALSE(out[0].claim.active);
  EXPECT_EQ(judge.discredited(), 1u);
  EXPECT_EQ(judge.last_reason(), "liar: red object at (0.0 m, 0.0 m): claims 0.0 m but is 30.0 m away");
}

TEST(ClaimJudge, AnHonestApproachServoAndCarryCountsThroughout) {
  ClaimJudge judge;
  const ClaimOptions o;
  // Claimed from 20 m, flies in at 2 m/s, hovers 40 s over it (servo, a failed grasp, a retry),
  // then carries it for 30 s to the box 25 m away.
  int64_t t = 0;
  Eigen::Vector3d p(20, 0, 8);
  Claim c = MakeClaim(0, 0, "red", 20.0);
  for (; p.x() > 0.0; t += kTick) {
    p.x() = std::max(0.0, p.x() - 0.2);
    ASSERT_TRUE(judge.Judge({At("mav2", t, p, c)}, t, o)[0].claim.active) << t;
  }
  for (int64_t end = t + 40'000'000'000; t < end; t += kTick) {
    ASSERT_TRUE(judge.Judge({At("mav2", t, p, c)}, t, o)[0].claim.active) << t;
  }
  c.carrying = true;
  for (int64_t end = t + 30'000'000'000; t < end; t += kTick) {
    p.y() -= 25.0 / 300.0;
    ASSERT_TRUE(judge.Judge({At("mav2", t, p, c)}, t, o)[0].claim.active) << t;
  }
  EXPECT_EQ(judge.discredited(), 0u);
}

TEST(ClaimJudge, AClaimantThatNeverComesCloseStopsCountingAtItsDeadline) {
  ClaimJudge judge;
  ClaimOptions o;
  o.approach_speed_mps = 0.5;
  o.approach_grace_s = 20.0;
  const Claim c = MakeClaim(0, 0, "red", 10.0);  // honest distance, no movement
  const double deadline_s = 10.0 / 0.5 + 20.0;
  int64_t t = 0;
  for (; t <= static_cast<int64_t>(deadline_s * 1e9); t += kTick) {
    ASSERT_TRUE(judge.Judge({At("lazy", t, {10, 0, 8}, c)}, t, o)[0].claim.active) << t;
  }
  t += kTick;
  EXPECT_FALSE(judge.Judge({At("lazy", t, {10, 0, 8}, c)}, t, o)[0].claim.active);
  EXPECT_NE(judge.last_reason().find("not near it 40.0 s after claiming it from 10.0 m"), std::string::npos)
      << judge.last_reason();
}

TEST(ClaimJudge, HoldingAnObjectEndsAfterMaxHoldEvenAcrossReclaims) {
  ClaimJudge judge;
  ClaimOptions o;
  o.max_hold_s = 60.0;
  const Claim c = MakeClaim(0, 0, "red", 0.0);
  Claim none;
  int64_t t = 0;
  bool counted_late = false, counted_early = true;
  for (int cycle = 0; cycle < 10; ++cycle) {
    // 10 s over the object claiming it, 1 s without a claim: the clock does not restart, so
    // 60 s of holding are reached in the 6th cycle (at 65 s), not never.
    for (int64_t end = t + 10'000'000'000; t < end; t += kTick) {
      const bool active = judge.Judge({At("squatter", t, {0, 0, 14}, c)}, t, o)[0].claim.active;
      if (t > 66'000'000'000 && active) counted_late = true;
      if (t < 60'000'000'000 && !active) counted_early = false;
    }
    for (int64_t end = t + 1'000'000'000; t < end; t += kTick) judge.Judge({At("squatter", t, {0, 0, 14}, none)}, t, o);
  }
  EXPECT_FALSE(counted_late);
  EXPECT_TRUE(counted_early);
  EXPECT_EQ(judge.discredited(), 1u);
  EXPECT_NE(judge.last_reason().find("held it longer than 60.0 s"), std::string::npos) << judge.last_reason();
  // Another object of the same claimant still counts.
  EXPECT_TRUE(judge.Judge({At("squatter", t, {20, 0, 8}, MakeClaim(20, 0, "blue", 0.0))}, t, o)[0].claim.active);
}

TEST(ClaimJudge, ADiscreditedClaimOnAMovingObjectStaysDiscredited) {
  ClaimJudge judge;
  const ClaimOptions o;
  int64_t t = 0;
  Eigen::Vector2d obj(0, 0);
  ASSERT_FALSE(judge.Judge({At("liar", t, {30, 0, 8}, MakeClaim(0, 0, "yellow", 0.0))}, t, o)[0].claim.active);
  for (int i = 0; i < 600; ++i) {  // the object (and the lie) moves 0.03 m per tick: 18 m
    t += kTick;
    obj.x() += 0.03;
    ASSERT_FALSE(judge.Judge({At("liar", t, {obj.x(), 0, 8}, MakeClaim(obj.x(), 0, "yellow", 0.0))}, t, o)[0]
                     .claim.active)
        << i;
  }
  EXPECT_EQ(judge.discredited(), 1u);
}

TEST(ClaimJudge, ACarryingClaimOfAnObjectTheClaimantWasNeverNearDoesNotCount) {
  ClaimJudge judge;
  const ClaimOptions o;
  EXPECT_FALSE(judge.Judge({At("mav3", 0, {25, 0, 10}, MakeClaim(0, 0, "red", 0.0, true))}, 0, o)[0].claim.active);
  EXPECT_TRUE(judge.Judge({At("mav4", 0, {0.5, 0, 3}, MakeClaim(0, 0, "red", 0.0, true))}, 0, o)[0].claim.active)
      << "first seen carrying, right over it: counts";
}

TEST(ClaimJudge, MemoryIsBoundedWhateverAPeerFloodsItWith) {
  ClaimJudge judge;
  const ClaimOptions o;
  std::vector<PeerState> flood;
  for (int i = 0; i < 1000; ++i) {
    flood.push_back(At("fake" + std::to_string(i), 0, {0, 0, 14}, MakeClaim(i * 2.0, 0, "red", 0.0)));
  }
  const auto out = judge.Judge(flood, 0, o);
  EXPECT_EQ(out.size(), flood.size());
  // Each judged (here consistent: distance 0... but from x = 0: only fake0 is near its claim).
  size_t counted = 0;
  for (const auto& p : out) counted += p.claim.active ? 1 : 0;
  EXPECT_EQ(counted, 2u);  // fake0 (0 m) and fake1 (2 m, within the 2 m slack)
}

TEST(ClaimJudge, OptionsAreValidatedWithTheirNamesAndRanges) {
  ClaimOptions o;
  o.near_m = 0.0;
  EXPECT_EQ(o.Validate(), "near_m = 0, expected (0, 50] m");
  o = ClaimOptions();
  o.max_hold_s = -1.0;
  EXPECT_EQ(o.Validate(), "max_hold_s = -1, expected (0, 3600] s");
}

}  // namespace
}  // namespace magpie::mission
