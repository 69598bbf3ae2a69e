// Release points over the drop box: the centre first, another free point of the box when a
// peer occupies it.
#include "magpie/mission/drop_point.hpp"

#include <gtest/gtest.h>

namespace magpie::mission {
namespace {

PeerState PeerAt(const std::string& id, int64_t stamp, const Eigen::Vector3d& p_WB) {
  PeerState p;
  p.agent_id = id;
  p.stamp_ns = stamp;
  p.p_WB = p_WB;
  return p;
}

TEST(DropPoint, CandidatesAreTheCentreThenCornersThenEdgesInsideTheBox) {
  DropPointOptions o;  // 3 x 3 m, margin 0.5 m
  const auto c = DropCandidates({15, -3}, o);
  ASSERT_EQ(c.size(), 9u);
  EXPECT_TRUE(c[0].isApprox(Eigen::Vector2d(15, -3)));
  EXPECT_TRUE(c[1].isApprox(Eigen::Vector2d(14, -4)));
  EXPECT_TRUE(c[3].isApprox(Eigen::Vector2d(16, -2)));
  EXPECT_TRUE(c[5].isApprox(Eigen::Vector2d(15, -4)));
  for (const auto& p : c) EXPECT_LE((p - Eigen::Vector2d(15, -3)).cwiseAbs().maxCoeff(), 1.0 + 1e-12);
  o.box_size_m = {0.8, 0.8};
  EXPECT_EQ(DropCandidates({15, -3}, o).size(), 1u) << "too small for the margin: the centre only";
}

TEST(DropPoint, AFakeAgentParkedOverTheCentreLeavesTheCorners) {
  const DropPointOptions o;
  const ClaimOptions fresh;
  const auto c = DropCandidates({15, -3}, o);
  const int64_t now = 50'000'000'000;
  const std::vector<PeerState> parked = {PeerAt("faulty1", now, {15, -3, 2.8})};
  EXPECT_TRUE(DropPointOccupied(c[0], 0.5, parked, now, fresh, o));
  const size_t i = ChooseDropPoint(c, 0.5, parked, now, fresh, o);
  EXPECT_EQ(i, 1u);
  EXPECT_GT((c[i] - Eigen::Vector2d(15, -3)).norm(), o.occupied_radius_m);
  // A second agent already at that corner: the next one.
  auto two = parked;
  two.push_back(PeerAt("mav1", now, {14, -4, 2.8}));
  EXPECT_EQ(ChooseDropPoint(c, 0.5, two, now, fresh, o), 2u);
}

// Two agents waiting together at the centre move at the same instant, each seeing the other at
// the centre: with their team indices they start at different corners.
TEST(DropPoint, AgentsWaitingTogetherPickDifferentCornersByTeamIndex) {
  const DropPointOptions o;
  const ClaimOptions fresh;
  const auto c = DropCandidates({15, -3}, o);
  const int64_t now = 50'000'000'000;
  const std::vector<PeerState> other_at_centre = {PeerAt("mav9", now, {15, -3, 2.8})};
  EXPECT_EQ(ChooseDropPoint(c, 0.5, other_at_centre, now, fresh, o, 0), 1u);
  EXPECT_EQ(ChooseDropPoint(c, 0.5, other_at_centre, now, fresh, o, 2), 3u);
  EXPECT_EQ(ChooseDropPoint(c, 0.5, other_at_centre, now, fresh, o, 5), 2u) << "5 mod 4";
  // The centre free: the centre, whatever the index.
  EXPECT_EQ(ChooseDropPoint(c, 0.5, {}, now, fresh, o, 3), 0u);
  // Its corner taken too: the next one from there.
  auto two = other_at_centre;
  two.push_back(PeerAt("mav1", now, {c[3].x(), c[3].y(), 2.8}));
  EXPECT_EQ(ChooseDropPoint(c, 0.5, two, now, fresh, o, 2), 4u);
}

TEST(DropPoint, StaleHighOrLandedPeersOccupyNothing) {
  const DropPointOptions o;
  const ClaimOptions fresh;
  const int64_t now = 50'000'000'000;
  const Eigen::Vector2d centre(15, -3);
  EXPECT_FALSE(DropPointOccupied(centre, 0.5, {PeerAt("old", now - 10'000'000'000, {15, -3, 2.8})}, now, fresh, o));
  EXPECT_FALSE(DropPointOccupied(centre, 0.5, {PeerAt("high", now, {15, -3, 10.0})}, now, fresh, o));
  PeerState landed = PeerAt("landed", now, {15, -3, 0.6});
  landed.on_ground = true;
  EXPECT_FALSE(DropPointOccupied(centre, 0.5, {landed}, now, fresh, o));
}

TEST(DropPoint, EverythingOccupiedPicksThePointFarthestFromItsOccupant) {
  DropPointOptions o;
  o.occupied_radius_m = 5.0;
  const ClaimOptions fresh;
  const auto c = DropCandidates({0, 0}, o);
  const int64_t now = 1;
  const size_t i = ChooseDropPoint(c, 0.0, {PeerAt("p", now, {-1, -1, 2})}, now, fresh, o);
  EXPECT_TRUE(c[i].isApprox(Eigen::Vector2d(1, 1))) << c[i].transpose();
}

TEST(DropPoint, OptionsNameTheirKeyAndRange) {
  DropPointOptions o;
  o.wait_s = -1.0;
  EXPECT_EQ(o.Validate(), "drop wait_s = -1, expected [0, 120] s");
}

}  // namespace
}  // namespace magpie::mission
