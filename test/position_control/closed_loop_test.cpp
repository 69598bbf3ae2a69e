// Closed loops on the simulator's vehicle model (sim::Multicopter: rigid body, its own attitude
// controller, body drag on the air-relative velocity, rotor saturation): the model mismatch is
// intended.
#include <gtest/gtest.h>

#include <cmath>

#include "scenarios.hpp"

namespace magpie::control {
namespace {

TEST(ClosedLoop, HoverIsStable) {
  ClosedLoop loop(ClosedLoopOptions{});
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(1, 2, 3), DefaultControllerOptions());
  double max_err = 0.0;
  loop.Run(5.0, [&](double) {
    max_err = std::max(max_err, (a.vehicle->state().p_WB - Eigen::Vector3d(1, 2, 3)).norm());
    ASSERT_EQ(a.last.status.mode, ControlMode::kNominal);
  });
  EXPECT_LT(max_err, 0.02);
  EXPECT_LT(a.vehicle->state().v_WB_W.norm(), 0.01);
  EXPECT_FALSE(a.vehicle->state().crashed);
}

TEST(ClosedLoop, StepResponseWithinBoundsAndInputsNeverExceeded) {
  const PositionControllerOptions o = DefaultControllerOptions();
  const StepResult r = RunStep(o, 2.0);
  EXPECT_LE(r.overshoot_pct, 10.0);
  EXPECT_LE(r.settle_s, 4.0);
  EXPECT_LT(r.final_error_m, 0.02);
  EXPECT_LE(r.max_pitch_cmd_rad, o.nmpc.max_tilt_rad);
  EXPECT_LE(r.max_roll_cmd_rad, o.nmpc.max_tilt_rad);
  EXPECT_GE(r.min_thrust_cmd_n, o.nmpc.min_thrust_n);
  EXPECT_LE(r.max_thrust_cmd_n, o.nmpc.max_thrust_n);
  EXPECT_GT(r.max_pitch_cmd_rad, 0.2);  // the step really excites the vehicle
}

TEST(ClosedLoop, ReferenceMaxSpeedLimitsTheApproach) {
  ClosedLoop loop(ClosedLoopOptions{});
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 2), DefaultControllerOptions());
  a.reference.p_W = Eigen::Vector3d(6, 3, 3);
  a.reference.max_speed_mps = 1.0;
  double max_speed = 0.0;
  loop.Run(12.0, [&](double) { max_speed = std::max(max_speed, a.vehicle->state().v_WB_W.norm()); });
  EXPECT_LT(max_speed, 1.15);
  EXPECT_GT(max_speed, 0.9);
  EXPECT_LT((a.vehicle->state().p_WB - a.reference.p_W).norm(), 0.05);
}

TEST(ClosedLoop, MaxSpeedKeepsTheFeedForwardOfAMovingGoal) {
  // A servo reference: a disc driving at 1 km/h, with the approach limit set. The limit applies
  // to the approach relative to the goal; once there, the MAV rides along without lag.
  PositionControllerOptions o = DefaultControllerOptions();
  o.reference_extrapolation_s = 30.0;
  ClosedLoop loop(ClosedLoopOptions{});
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 2), o);
  const Eigen::Vector3d goal0(3, 1, 2), v_goal(0.28, 0.0, 0.0);
  a.reference.p_W = goal0;
  a.reference.v_W = v_goal;
  a.reference.max_speed_mps = 2.5;
  double last_t = 0.0;
  loop.Run(15.0, [&](double t) { last_t = t; });
  const Eigen::Vector3d goal_now = goal0 + v_goal * last_t;
  EXPECT_LT((a.vehicle->state().p_WB - goal_now).norm(), 0.05);
  EXPECT_NEAR(a.vehicle->state().v_WB_W.x(), 0.28, 0.03);
}

TEST(ClosedLoop, OffsetFreeWithObserverUnderWindAndPayload) {
  const OffsetResult r = RunOffset(DefaultControllerOptions(), 0.3, Eigen::Vector3d(3, 0, 0));
  EXPECT_LE(r.offset_error_m, 0.05);
  // The observer sees the extra weight (0.3 * 3.6 kg) and the wind drag along +x.
  EXPECT_NEAR(r.f_ext_n.z(), -0.3 * 3.6 * 9.80665, 0.5);
  EXPECT_GT(r.f_ext_n.x(), 0.5);
}

TEST(ClosedLoop, NotOffsetFreeWithoutObserver) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.enable_disturbance_observer = false;
  const OffsetResult r = RunOffset(o, 0.3, Eigen::Vector3d(3, 0, 0));
  EXPECT_GT(r.offset_error_m, 0.2);
}

TEST(ClosedLoop, SameGoalLowerPriorityHoldsTheDistance) {
  const SameGoalResult r = RunSameGoal(DefaultControllerOptions(), true);
  EXPECT_GE(r.min_separation_m, 1.0);
  EXPECT_LT(r.winner_goal_error_m, 0.1);  // the prioritised MAV reaches the spot
  EXPECT_NEAR(r.loser_final_distance_m, 1.4, 0.05);  // 1.0 + 0.1 safety + 0.3 yield
}

TEST(ClosedLoop, SoftOnlyConstraintsAlsoHoldTheDistance) {
  // The augmented-Lagrangian path alone (what runs when the hard QP is infeasible).
  PositionControllerOptions o = DefaultControllerOptions();
  o.nmpc.hard_obstacle_constraints = false;
  const SameGoalResult r = RunSameGoal(o, true);
  EXPECT_GE(r.min_separation_m, 1.0);
  EXPECT_NEAR(r.loser_final_distance_m, 1.4, 0.05);
  const CrossingResult c = RunCrossing(o, true);
  EXPECT_GE(c.min_separation_m, 1.0);
  EXPECT_LT(c.max_goal_error_m, 0.1);
}

TEST(ClosedLoop, SameGoalWithoutAvoidanceCollides) {
  // Negative control: proves the scenario can fail.
  const SameGoalResult r = RunSameGoal(DefaultControllerOptions(), false);
  EXPECT_LT(r.min_separation_m, 1.0);
}

TEST(ClosedLoop, HigherPriorityDisplacesLowerPriorityFromTheSpot) {
  // The lower-priority MAV is already on the spot when the higher-priority one arrives.
  ClosedLoop loop(ClosedLoopOptions{});
  const Eigen::Vector3d goal(0, 0, 2);
  LoopAgent& low = loop.AddAgent(2, 0, goal, DefaultControllerOptions());
  LoopAgent& high = loop.AddAgent(1, 1, Eigen::Vector3d(-4, 0.3, 2), DefaultControllerOptions());
  high.reference.p_W = goal;
  double min_sep = 1e9;
  loop.Run(15.0, [&](double) { min_sep = std::min(min_sep, loop.MinSeparation()); });
  EXPECT_GE(min_sep, 1.0);
  EXPECT_LT((high.vehicle->state().p_WB - goal).norm(), 0.1);
  EXPECT_NEAR((low.vehicle->state().p_WB - high.vehicle->state().p_WB).norm(), 1.4, 0.05);
}

TEST(ClosedLoop, AvoidanceHoldsInWindWithPayload) {
  ClosedLoopOptions lo;
  lo.wind_W_mps = Eigen::Vector3d(0, 3, 0);
  ClosedLoop loop(lo);
  const Eigen::Vector3d goal(0, 0, 2);
  LoopAgent& high = loop.AddAgent(1, 1, goal, DefaultControllerOptions());
  LoopAgent& low = loop.AddAgent(2, 0, Eigen::Vector3d(4, 0, 2), DefaultControllerOptions());
  low.reference.p_W = goal;
  low.payload_mass_kg = 1.0;
  double min_sep = 1e9;
  loop.Run(15.0, [&](double) { min_sep = std::min(min_sep, loop.MinSeparation()); });
  EXPECT_GE(min_sep, 1.0);
  EXPECT_LT((high.vehicle->state().p_WB - goal).norm(), 0.05);
  EXPECT_FALSE(low.vehicle->state().crashed);
}

TEST(ClosedLoop, FourMavsSwapCornersKeepingDistance) {
  const CrossingResult r = RunCrossing(DefaultControllerOptions(), true);
  EXPECT_GE(r.min_separation_m, 1.0);
  EXPECT_LT(r.max_goal_error_m, 0.1);  // and nobody deadlocks
  const CrossingResult neg = RunCrossing(DefaultControllerOptions(), false);
  EXPECT_LT(neg.min_separation_m, 1.0);
}

TEST(ClosedLoop, DodgesNonCooperativeIntruder) {
  // An agent with avoidance off (and right of way) flies at 4 m/s straight through our hover
  // point: we must get out of its way and come back.
  ClosedLoop loop(ClosedLoopOptions{});
  PositionControllerOptions blind = DefaultControllerOptions();
  blind.enable_avoidance = false;
  LoopAgent& me = loop.AddAgent(2, 0, Eigen::Vector3d(0, 0, 2), DefaultControllerOptions());
  LoopAgent& intruder = loop.AddAgent(1, 5, Eigen::Vector3d(-8, 0, 2), blind);
  intruder.reference.p_W = Eigen::Vector3d(8, 0, 2);
  intruder.reference.max_speed_mps = 4.0;
  double min_sep = 1e9;
  loop.Run(15.0, [&](double) { min_sep = std::min(min_sep, loop.MinSeparation()); });
  EXPECT_GE(min_sep, 1.0);
  EXPECT_LT((me.vehicle->state().p_WB - me.reference.p_W).norm(), 0.05);
  EXPECT_LT((intruder.vehicle->state().p_WB - intruder.reference.p_W).norm(), 0.1);
}

TEST(ClosedLoop, RecoversFromPayloadPickupMidFlight) {
  ClosedLoop loop(ClosedLoopOptions{});
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 2), DefaultControllerOptions());
  loop.Run(3.0);
  a.payload_mass_kg = 0.3 * a.vehicle->params().mass_kg;  // grasps a 1.08 kg object
  double max_err = 0.0;
  loop.Run(5.0, [&](double) {
    max_err = std::max(max_err, (a.vehicle->state().p_WB - a.reference.p_W).norm());
  });
  EXPECT_LT(max_err, 0.25);
  EXPECT_LT((a.vehicle->state().p_WB - a.reference.p_W).norm(), 0.02);
}

TEST(ClosedLoop, NoisyOdometryHoverStaysBounded) {
  ClosedLoopOptions lo;
  lo.odometry_position_noise_m = 0.02;
  lo.odometry_velocity_noise_mps = 0.05;
  lo.seed = 42;
  ClosedLoop loop(lo);
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 2), DefaultControllerOptions());
  double max_err = 0.0;
  loop.Run(10.0, [&](double t) {
    if (t > 2.0) {
      max_err = std::max(max_err, (a.vehicle->state().p_WB - Eigen::Vector3d(0, 0, 2)).norm());
    }
  });
  EXPECT_LT(max_err, 0.15);
}

}  // namespace
}  // namespace magpie::control

namespace magpie::control {
namespace {

// A goal driving at 5 km/h, turning at turn_radps after 10 s, in 2 m/s wind; the reference is
// refreshed at 20 Hz as the mission does. Returns the RMS distance to the goal over 15-30 s.
// with_trajectory: the reference carries the goal's exact path over the next 2.3 s.
double MovingGoalRmsError(double turn_radps, double max_speed_mps, bool with_trajectory) {
  ClosedLoopOptions lo;
  lo.wind_W_mps = Eigen::Vector3d(2.0, 0.0, 0.0);
  ClosedLoop loop(lo);
  LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 2), DefaultControllerOptions());
  const double speed = 5.0 / 3.6;
  auto goal_at = [&](double t, Eigen::Vector3d* v) {
    // heading 0.7 rad, turning from t = 10 s; closed form of the path.
    const double t1 = std::max(0.0, t - 10.0), h0 = 0.7;
    Eigen::Vector3d p = Eigen::Vector3d(0, 0, 2) +
                        std::min(t, 10.0) * speed * Eigen::Vector3d(std::cos(h0), std::sin(h0), 0);
    const double h = h0 + turn_radps * t1;
    if (std::abs(turn_radps) > 1e-9) {
      p += speed / turn_radps *
           Eigen::Vector3d(std::sin(h) - std::sin(h0), std::cos(h0) - std::cos(h), 0.0);
    } else {
      p += t1 * speed * Eigen::Vector3d(std::cos(h0), std::sin(h0), 0);
    }
    *v = speed * Eigen::Vector3d(std::cos(h), std::sin(h), 0.0);
    return p;
  };
  double sum = 0.0;
  int n = 0;
  int64_t last_ref_ns = -1;
  loop.Run(30.0, [&](double t) {
    if (last_ref_ns < 0 || loop.stamp_ns() - last_ref_ns >= 50'000'000) {
      last_ref_ns = loop.stamp_ns();
      PositionReference& r = a.reference;
      r.stamp_ns = loop.stamp_ns();
      r.p_W = goal_at(t, &r.v_W);
      r.max_speed_mps = max_speed_mps;
      r.trajectory.clear();
      for (int i = 0; with_trajectory && i <= 23; ++i) {
        TrajectoryPoint pt;
        pt.stamp_ns = r.stamp_ns + i * 100'000'000LL;
        pt.p_W = goal_at(t + 0.1 * i, &pt.v_W);
        r.trajectory.push_back(pt);
      }
    }
    if (t > 15.0) {
      Eigen::Vector3d v;
      sum += (a.vehicle->state().p_WB - goal_at(t, &v)).squaredNorm();
      ++n;
    }
  });
  return std::sqrt(sum / n);
}

// The max_speed carrot must not make the MAV lag a goal it is already on: a carrot starting at
// the vehicle cut its approach velocity to zero within a node, an acceleration reference away
// from the goal (a steady 0.18 m lag at 5 km/h before max_speed_direct_s).
TEST(ClosedLoop, MaxSpeedDoesNotLagAMovingGoal) {
  const double free = MovingGoalRmsError(0.0, 0.0, false);
  const double limited = MovingGoalRmsError(0.0, 2.5, false);
  EXPECT_LT(free, 0.04);
  EXPECT_LT(limited, 0.04);
  EXPECT_NEAR(limited, free, 0.005);
}

// A goal turning at 0.3 rad/s (0.4 m/s^2 centripetal at 5 km/h): its straight-line reference
// (p + v t) lags the turn; the same goal sent as a trajectory is followed closely. This is why
// the mission sends its CTRV prediction of a moving object as a trajectory.
TEST(ClosedLoop, TrajectoryOfATurningGoalRemovesTheTurnLag) {
  const double straight_line = MovingGoalRmsError(-0.3, 2.5, false);
  const double trajectory = MovingGoalRmsError(-0.3, 2.5, true);
  EXPECT_GT(straight_line, 0.12);
  EXPECT_LT(trajectory, 0.05);
}

// The servo approach from the sweep altitude: 6.5 m down and 3 m across with a 2.5 m/s limit.
// The 3D limit alone lets the NMPC sink at 2.5 m/s (thrust at its lower bound at the start);
// max_vertical_speed_mps 1 keeps the sink rate near 1 m/s (the carrot keeps its straight
// line, so the horizontal part slows in proportion), and the goal is reached either way.
TEST(ClosedLoop, VerticalSpeedLimitTamesTheServoDive) {
  auto fly = [](double vertical_limit, double* max_sink, double* min_thrust, double* max_h) {
    PositionControllerOptions o = DefaultControllerOptions();
    o.max_vertical_speed_mps = vertical_limit;
    ClosedLoop loop(ClosedLoopOptions{});
    LoopAgent& a = loop.AddAgent(1, 0, Eigen::Vector3d(0, 0, 8.0), o);
    a.reference.p_W = Eigen::Vector3d(3.0, 0.0, 1.5);
    a.reference.max_speed_mps = 2.5;
    *max_sink = 0.0;
    *max_h = 0.0;
    loop.Run(12.0, [&](double) {
      *max_sink = std::max(*max_sink, -a.vehicle->state().v_WB_W.z());
      *max_h = std::max(*max_h, a.vehicle->state().v_WB_W.head<2>().norm());
    });
    *min_thrust = a.min_thrust_cmd_n;
    return (a.vehicle->state().p_WB - a.reference.p_W).norm();
  };
  double sink3d, thrust3d, h3d, sink, thrust, h;
  const double err3d = fly(0.0, &sink3d, &thrust3d, &h3d);
  const double err = fly(1.0, &sink, &thrust, &h);
  EXPECT_GT(sink3d, 2.0);
  EXPECT_LT(sink, 1.25);
  EXPECT_GT(thrust, thrust3d + 5.0);
  EXPECT_LT(err3d, 0.05);
  EXPECT_LT(err, 0.05);
  std::printf("sink 3D %.2f m/s (min thrust %.1f N) vs limited %.2f m/s (%.1f N), horizontal %.2f m/s\n",
              sink3d, thrust3d, sink, thrust, h);
}

// Static obstacles are constraints in every mode: a sweep carrot through a 10 m box, a servo
// goal moving at 5 km/h 0.3 m from its wall, a grasp descent 0.3 m from it. With the
// constraints the vehicle keeps the clearance (1 m, less a few cm of transient); the negative
// control (constraints off) comes within the collision radius (0.5 m) in every case.
class StaticObstacleCase : public ::testing::TestWithParam<StaticCase> {};

TEST_P(StaticObstacleCase, KeepsTheClearanceAndTheNegativeControlCollides) {
  const PositionControllerOptions o = DefaultControllerOptions();
  const double collision_radius = DefaultVehicleParams().collision_radius_m;
  const StaticResult on = RunStaticObstacle(o, GetParam(), 1, true);
  const StaticResult off = RunStaticObstacle(o, GetParam(), 1, false);
  EXPECT_GE(on.min_clearance_m, o.static_clearance_m - 0.05) << ToString(GetParam());
  EXPECT_FALSE(on.crashed);
  EXPECT_GT(on.static_hard_fraction, 0.95);  // the rest: soft (AL) ticks, which held it too
  EXPECT_LT(off.min_clearance_m, collision_radius) << ToString(GetParam());
  std::printf("%s: clearance %.3f m with constraints (hard in %.1f %% of the ticks), %.3f m "
              "without\n", ToString(GetParam()), on.min_clearance_m,
              100.0 * on.static_hard_fraction, off.min_clearance_m);
}

INSTANTIATE_TEST_SUITE_P(Modes, StaticObstacleCase,
                         ::testing::Values(StaticCase::kSweepThrough, StaticCase::kServoBeside,
                                           StaticCase::kDescentBeside),
                         [](const auto& p) { return std::string(ToString(p.param)); });

TEST(ClosedLoop, FiveStaticObstaclesInViewKeepTheClearance) {
  const PositionControllerOptions o = DefaultControllerOptions();
  const StaticResult r = RunStaticObstacle(o, StaticCase::kServoBeside, 5, true);
  EXPECT_GE(r.min_clearance_m, o.static_clearance_m - 0.05);
  EXPECT_GE(r.max_static_boxes_in_qp, 3);
  EXPECT_FALSE(r.crashed);
}

// A peer with right of way that broadcasts itself 0.8 m above us and sinking (spoofed, or a
// faulty estimator) pushes through the agent constraint: the ground floor holds the vehicle at
// min_height_m (the static constraint outranks the agent's); without it the vehicle is pushed
// onto the ground.
TEST(ClosedLoop, AgentAboveCannotPushTheVehicleIntoTheGround) {
  const PositionControllerOptions o = DefaultControllerOptions();
  const SpoofResult on = RunSpoofedAgentAbove(o, true);
  const SpoofResult off = RunSpoofedAgentAbove(o, false);
  EXPECT_GE(on.min_z_m, o.ground_z_m + o.min_height_m - 0.1);
  EXPECT_FALSE(on.crashed);
  EXPECT_LT(off.min_z_m, 0.5);
  std::printf("lowest height %.3f m with the floor, %.3f m without\n", on.min_z_m, off.min_z_m);
}

}  // namespace
}  // namespace magpie::control
