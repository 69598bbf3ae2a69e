#include "magpie/mission/servoing.hpp"

#include <random>

#include "magpie/mission/object_memory.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace magpie::mission {
namespace {

ServoOptions Options() {
  ServoOptions o;
  o.p_BG = Eigen::Vector3d(0, 0, -0.3);
  o.cone_half_angle_rad = 0.6;
  o.cone_apex_height_m = 0.5;
  o.ball_height_m = 1.5;
  o.ball_radius_m = 0.2;
  o.latency_s = 0.1;
  o.approach_speed_mps = 2.0;
  o.max_lead_s = 3.0;
  o.max_reference_step_m = 4.0;
  return o;
}

TrackedObject Track(Eigen::Vector3d p, Eigen::Vector3d v = Eigen::Vector3d::Zero(),
                    int64_t stamp = 0) {
  TrackedObject t;
  t.p_WO = p;
  t.v_WO_W = v;
  t.stamp_ns = stamp;
  t.color = "red";
  return t;
}

TEST(Servoing, ConeMinimumHeightFormula) {
  const ServoOptions o = Options();
  EXPECT_DOUBLE_EQ(ConeMinHeight(o, 0.0), 0.5);
  EXPECT_NEAR(ConeMinHeight(o, 2.0), 0.5 + 2.0 / std::tan(0.6), 1e-12);
  const Eigen::Vector3d obj(10, 5, 0.1);
  const double h = ConeMinHeight(o, 3.0);
  EXPECT_TRUE(InCone(o, obj + Eigen::Vector3d(3.0, 0, h + 0.01), obj));
  EXPECT_FALSE(InCone(o, obj + Eigen::Vector3d(3.0, 0, h - 0.01), obj));
  EXPECT_TRUE(InCone(o, obj + Eigen::Vector3d(0, -3.0, h + 0.01), obj));  // rotation symmetric
}

TEST(Servoing, BallAboveObject) {
  const ServoOptions o = Options();
  const Eigen::Vector3d obj(1, 2, 0.0);
  EXPECT_TRUE(InBall(o, obj + Eigen::Vector3d(0, 0, 1.5), obj));
  EXPECT_TRUE(InBall(o, obj + Eigen::Vector3d(0.1, 0.1, 1.6), obj));
  EXPECT_FALSE(InBall(o, obj + Eigen::Vector3d(0.25, 0, 1.5), obj));
  EXPECT_FALSE(InBall(o, obj + Eigen::Vector3d(0, 0, 1.25), obj));
}

TEST(Servoing, GripperOffsetRotatesWithYaw) {
  ServoOptions o = Options();
  o.p_BG = Eigen::Vector3d(0.2, 0, -0.3);
  const Eigen::Vector3d p_WG = GripperPosition(o, Eigen::Vector3d(1, 1, 5), M_PI / 2);
  EXPECT_TRUE(p_WG.isApprox(Eigen::Vector3d(1, 1.2, 4.7)));
  EXPECT_TRUE(BodyForGripper(o, p_WG, M_PI / 2).isApprox(Eigen::Vector3d(1, 1, 5)));
}

TEST(Servoing, ApproachStaysInConeAndCentresAtBallHeight) {
  const ServoOptions o = Options();
  const TrackedObject track = Track({10, 0, 0});
  VehicleState v;
  // Far (6 m horizontally) and high: the reference keeps the cone height for the current offset.
  v.p_WB = Eigen::Vector3d(4, 0, 10);
  PositionReference ref = ServoApproachReference(o, v, track, 0, 9.7, 0.0);
  const Eigen::Vector3d ref_G = GripperPosition(o, ref.p_W, 0.0);
  EXPECT_NEAR(ref_G.z(), std::min(9.7, ConeMinHeight(o, 6.0)), 1e-9);
  EXPECT_NEAR(ref_G.x(), 4 + 4.0, 1e-9);  // horizontal step limited to 4 m
  // Close: the reference height is the ball height over the object.
  v.p_WB = Eigen::Vector3d(10.05, 0, 3);
  ref = ServoApproachReference(o, v, track, 0, 9.7, 0.0);
  const Eigen::Vector3d close_G = GripperPosition(o, ref.p_W, 0.0);
  EXPECT_NEAR(close_G.z(), std::max(1.5, ConeMinHeight(o, 0.05)), 1e-9);
  EXPECT_NEAR(close_G.x(), 10.0, 1e-9);
  // Capped at the sweep altitude: never climbs above max_z_W.
  v.p_WB = Eigen::Vector3d(0, 0, 5);
  ref = ServoApproachReference(o, v, Track({30, 0, 0}), 0, 4.7, 0.0);
  EXPECT_NEAR(GripperPosition(o, ref.p_W, 0.0).z(), 4.7, 1e-9);
  // Every approach reference carries the speed limit (no 4 m/s dive to the ball height).
  EXPECT_DOUBLE_EQ(ref.max_speed_mps, o.approach_max_speed_mps);
}

TEST(Servoing, LeadsMovingTarget) {
  const ServoOptions o = Options();
  const Eigen::Vector3d vel(1.4, 0, 0);  // 5 km/h
  const TrackedObject track = Track({10, 0, 0}, vel, /*stamp=*/0);
  VehicleState v;
  v.p_WB = Eigen::Vector3d(10, -2, 5);
  const int64_t now = 200000000;  // track is 0.2 s old
  const PositionReference ref = ServoApproachReference(o, v, track, now, 9.7, 0.0);
  // Object now (+latency 0.1 s): (10.42, 0). The intercept time t solves
  // |d + v t| = s t with d = (0.42, 2), v = (1.4, 0), s = 2: the aim point is 1.4 t further on and
  // the MAV flying at 2 m/s for t reaches it.
  const Eigen::Vector2d d(0.42, 2.0);
  const Eigen::Vector2d v2(1.4, 0.0);
  const double qa = v2.squaredNorm() - 4.0, qb = 2.0 * d.dot(v2), qc = d.squaredNorm();
  const double t = (qb + std::sqrt(qb * qb - 4 * qa * qc)) / (-2 * qa);
  EXPECT_NEAR((d + v2 * t).norm(), 2.0 * t, 1e-9);
  const double expected_x = 10 + 1.4 * (0.2 + 0.1 + t);
  EXPECT_NEAR(GripperPosition(o, ref.p_W, 0.0).x(), expected_x, 1e-9);
  // Coming towards a gripper that is ahead of it: the lead is shorter than for a gripper behind.
  VehicleState ahead, behind;
  ahead.p_WB = Eigen::Vector3d(12.42, 0, 5);
  behind.p_WB = Eigen::Vector3d(8.42, 0, 5);
  const double lead_ahead =
      GripperPosition(o, ServoApproachReference(o, ahead, track, now, 9.7, 0.0).p_W, 0.0).x() -
      10.42;
  const double lead_behind =
      GripperPosition(o, ServoApproachReference(o, behind, track, now, 9.7, 0.0).p_W, 0.0).x() -
      10.42;
  EXPECT_GT(lead_ahead, 0.0);
  EXPECT_LT(lead_ahead, 2.0);  // never past the gripper
  EXPECT_GT(lead_behind, lead_ahead);
  // Centred over it: no lead beyond the latency.
  VehicleState over;
  over.p_WB = Eigen::Vector3d(10.42, 0, 5.35);
  EXPECT_NEAR(
      GripperPosition(o, ServoApproachReference(o, over, track, now, 9.7, 0.0).p_W, 0.0).x(),
      10.42, 1e-9);
  EXPECT_NEAR(ref.v_W.x(), 1.4, 1e-12);  // velocity feed-forward
  EXPECT_NEAR(ref.v_W.z(), 0.0, 1e-12);
}

TEST(Servoing, DescentRampsAndPausesOffCentre) {
  const ServoOptions o = Options();
  const TrackedObject track = Track({0, 0, 0.1});
  VehicleState v;
  v.p_WB = Eigen::Vector3d(0, 0, 1.9);  // gripper at 1.6, centred
  double z_ref = 1.6;
  bool paused = true;
  PositionReference ref = ServoDescentReference(o, v, track, 0, 0.5, 0.0, &z_ref, &paused);
  EXPECT_FALSE(paused);
  EXPECT_NEAR(z_ref, 1.6 - 0.4 * 0.5, 1e-12);
  EXPECT_NEAR(ref.v_W.z(), -0.4, 1e-12);
  // 1 m off-centre at 1.5 m: outside the descent funnel (0.07 + 1.5 tan 0.3 = 0.53 m): hold.
  v.p_WB = Eigen::Vector3d(1.0, 0, 1.8);
  const double held = z_ref;
  ref = ServoDescentReference(o, v, track, 0, 0.5, 0.0, &z_ref, &paused);
  EXPECT_TRUE(paused);
  EXPECT_DOUBLE_EQ(z_ref, held);
  EXPECT_NEAR(ref.v_W.z(), 0.0, 1e-12);
  EXPECT_NEAR(ref.p_W.x(), 0.0, 1e-12);  // still centring
  // Near the object the funnel is narrow: 0.15 m off at 0.2 m above it (> 0.07 + 0.2 tan 0.3)
  // holds the descent.
  v.p_WB = Eigen::Vector3d(0.15, 0, 0.1 + 0.2 + 0.3);
  z_ref = 0.3;
  ServoDescentReference(o, v, track, 0, 0.5, 0.0, &z_ref, &paused);
  EXPECT_TRUE(paused);
  EXPECT_DOUBLE_EQ(z_ref, 0.3);
  // Never below the object's top minus the push depth.
  v.p_WB = Eigen::Vector3d(0, 0, 0.5);
  for (int i = 0; i < 100; ++i) ServoDescentReference(o, v, track, 0, 0.5, 0.0, &z_ref, &paused);
  EXPECT_NEAR(z_ref, 0.1 - o.push_depth_m, 1e-12);
}

TEST(Servoing, OptionsValidation) {
  ServoOptions o = Options();
  EXPECT_TRUE(o.IsValid());
  o.cone_half_angle_rad = 0.0;
  EXPECT_NE(o.Validate().find("cone_half_angle_rad"), std::string::npos);
  o = Options();
  o.ball_radius_m = std::nan("");
  EXPECT_NE(o.Validate().find("ball_radius_m"), std::string::npos);
}

// A disc at speed s turning at w lies on a circle: the CTRV prediction must be exact on it, hold
// the turn for max_turn_s only and give the rotated velocity.
TEST(Servoing, PredictsTurningObjectOnItsCircle) {
  TrackedObject t = Track({1, 2, 0.05}, {1.2, 0.5, 0}, 0);
  t.turn_rate_radps = -0.4;
  const double s = std::hypot(1.2, 0.5), h0 = std::atan2(0.5, 1.2);
  // Centre of the circle: to the right of the velocity for a right (negative) turn.
  const Eigen::Vector2d centre = Eigen::Vector2d(1, 2) +
                                 (s / t.turn_rate_radps) * Eigen::Vector2d(-std::sin(h0), std::cos(h0));
  for (double dt : {0.3, 1.0, 1.9}) {
    Eigen::Vector3d v;
    const Eigen::Vector3d p = PredictObject(t, 0, dt, 2.0, &v);
    const double h = h0 + t.turn_rate_radps * dt;
    EXPECT_NEAR((p.head<2>() - centre).norm(), std::abs(s / t.turn_rate_radps), 1e-9);
    EXPECT_NEAR(v.x(), s * std::cos(h), 1e-9);
    EXPECT_NEAR(v.y(), s * std::sin(h), 1e-9);
    EXPECT_DOUBLE_EQ(p.z(), 0.05);
  }
  // Beyond max_turn_s: straight on with the velocity reached at max_turn_s.
  Eigen::Vector3d v_turn, v_late;
  const Eigen::Vector3d p_turn = PredictObject(t, 0, 1.0, 1.0, &v_turn);
  const Eigen::Vector3d p_late = PredictObject(t, 0, 3.0, 1.0, &v_late);
  EXPECT_LT((p_late - (p_turn + 2.0 * v_turn)).norm(), 1e-9);
  EXPECT_LT((v_late - v_turn).norm(), 1e-12);
  // No turn rate: the straight line of before.
  t.turn_rate_radps = 0.0;
  EXPECT_LT((PredictObject(t, 0, 2.0) - Eigen::Vector3d(3.4, 3.0, 0.05)).norm(), 1e-12);
}

// The descent's trajectory follows the predicted arc and keeps descending.
TEST(Servoing, DescentTrajectoryFollowsTheTurnAndDescends) {
  const ServoOptions o = Options();
  TrackedObject track = Track({0, 0, 0.1}, {1.39, 0, 0});
  track.turn_rate_radps = 0.3;
  VehicleState v;
  v.p_WB = Eigen::Vector3d(0, 0, 1.9);
  double z_ref = 1.6;
  bool paused = true;
  const PositionReference ref = ServoDescentReference(o, v, track, 0, 0.05, 0.0, &z_ref, &paused);
  ASSERT_FALSE(paused);
  ASSERT_EQ(ref.trajectory.size(), 24u);  // 0 .. 2.3 s every 0.1 s
  for (const ReferencePoint& pt : ref.trajectory) {
    Eigen::Vector3d v_O;
    const Eigen::Vector3d o_p = PredictObject(track, 0, pt.t_s + o.latency_s, 2.0, &v_O);
    EXPECT_NEAR(pt.p_W.x(), o_p.x(), 1e-9);
    EXPECT_NEAR(pt.p_W.y(), o_p.y(), 1e-9);
    EXPECT_NEAR(pt.p_W.z() + o.p_BG.z(), std::max(z_ref - o.descent_speed_mps * pt.t_s, 0.0),
                1e-9);
    EXPECT_NEAR(pt.v_W.head<2>().norm(), 1.39, 1e-9);
  }
  EXPECT_GT(ref.trajectory.back().p_W.y(), 0.5);  // the left turn is anticipated
  EXPECT_LT((ref.trajectory.front().p_W - ref.p_W).norm(), 1e-12);
}

// Turn rate from a noisy track of a disc circling at 5 km/h and 0.4 rad/s, sampled at 10 Hz as
// the tracker publishes: within 0.08 rad/s after 2 s; straight motion reads ~0; a slow disc 0.
TEST(ObjectMemory, EstimatesTheTurnRateOfACirclingDisc) {
  for (double w : {0.4, 0.0, -0.25}) {
    ObjectMemory memory;
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.04);  // m/s per axis
    const double s = 5.0 / 3.6;
    std::vector<double> estimates;
    for (int i = 0; i <= 40; ++i) {
      const double t = 0.1 * i, h = 0.5 + w * t;
      TrackedObject track = Track({std::cos(h), std::sin(h), 0.0},
                                  {s * std::cos(h) + noise(rng), s * std::sin(h) + noise(rng), 0.0},
                                  static_cast<int64_t>(std::llround(t * 1e9)));
      track.track_id = 7;
      memory.Update({track}, track.stamp_ns);
      ASSERT_EQ(memory.objects().size(), 1u);
      if (t >= 2.0) estimates.push_back(memory.objects()[0].last.turn_rate_radps);
    }
    for (double e : estimates) EXPECT_NEAR(e, w, 0.08) << "true turn rate " << w;
  }
  ObjectMemory slow;
  for (int i = 0; i <= 20; ++i) {
    TrackedObject track = Track({0.01 * i, 0, 0}, {0.1, 0.05 * (i % 2), 0}, i * 100'000'000LL);
    slow.Update({track}, track.stamp_ns);
  }
  EXPECT_DOUBLE_EQ(slow.objects()[0].last.turn_rate_radps, 0.0);
  // After 5 s out of sight the heading change (here 3 rad) is no turn rate: straight again.
  ObjectMemory gap;
  TrackedObject a = Track({0, 0, 0}, {1.0, 0, 0}, 0), b = Track({0, 0, 0}, {1.0, 0, 0}, 100'000'000);
  a.track_id = b.track_id = 3;
  gap.Update({a}, a.stamp_ns);
  gap.Update({b}, b.stamp_ns);
  TrackedObject c = Track({5, 0, 0}, {std::cos(3.0), std::sin(3.0), 0}, 5'100'000'000LL);
  c.track_id = 3;
  gap.Update({c}, c.stamp_ns);
  EXPECT_DOUBLE_EQ(gap.objects()[0].last.turn_rate_radps, 0.0);
  ObjectMemoryOptions bad;
  bad.turn_baseline_s = -1.0;
  EXPECT_NE(bad.Validate().find("turn_baseline_s"), std::string::npos);
}

}  // namespace
}  // namespace magpie::mission
