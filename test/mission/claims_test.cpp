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

}  // namespace
}  // namespace magpie::mission
