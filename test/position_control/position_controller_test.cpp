#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "closed_loop.hpp"
#include "magpie/position_control/position_controller.hpp"

namespace magpie::control {
namespace {

constexpr int64_t kMs = 1000000;

Odometry Hovering(int64_t stamp_ns, const Eigen::Vector3d& p = Eigen::Vector3d(0, 0, 2)) {
  Odometry o;
  o.stamp_ns = stamp_ns;
  o.p_WB = p;
  return o;
}

PositionReference Hold(const Eigen::Vector3d& p) {
  PositionReference r;
  r.p_W = p;
  return r;
}

double HoverThrust(const PositionControllerOptions& o) {
  return o.model.mass_kg * o.model.gravity_mps2;
}

TEST(PositionControllerOptions, ValidateNamesFieldAndConstructorThrows) {
  PositionControllerOptions o = DefaultControllerOptions();
  EXPECT_TRUE(o.IsValid()) << o.Validate();
  o.min_distance_m = -1.0;
  EXPECT_NE(o.Validate().find("min_distance_m"), std::string::npos);
  EXPECT_THROW(PositionController c(o), std::invalid_argument);
  o = DefaultControllerOptions();
  o.nmpc.horizon_nodes = 5;
  EXPECT_NE(o.Validate().find("nmpc: horizon_nodes"), std::string::npos);
  o = DefaultControllerOptions();
  o.nmpc.max_thrust_n = 30.0;  // below 1.1 * hover thrust of 3.6 kg
  EXPECT_NE(o.Validate().find("max_thrust_n"), std::string::npos);
}

TEST(PositionController, IdleUntilOdometryAndReference) {
  PositionController c(DefaultControllerOptions());
  ControlOutput out = c.Compute(0);
  EXPECT_EQ(out.status.mode, ControlMode::kIdle);
  EXPECT_EQ(out.command.thrust_n, 0.0);
  ASSERT_TRUE(c.SetOdometry(Hovering(0)));
  EXPECT_EQ(c.Compute(10 * kMs).status.mode, ControlMode::kIdle);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 2})));
  ASSERT_TRUE(c.SetOdometry(Hovering(15 * kMs)));
  out = c.Compute(20 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kNominal);
  EXPECT_TRUE(out.status.solver_ok);
  EXPECT_NEAR(out.command.thrust_n, HoverThrust(c.options()), 0.5);
  EXPECT_NEAR(out.command.roll_rad, 0.0, 1e-3);
}

TEST(PositionController, RejectsAndCountsBadOdometryAndReference) {
  PositionController c(DefaultControllerOptions());
  Odometry bad = Hovering(0);
  bad.p_WB.x() = NAN;
  EXPECT_FALSE(c.SetOdometry(bad));
  bad = Hovering(0);
  bad.q_WB.coeffs().setZero();
  EXPECT_FALSE(c.SetOdometry(bad));
  EXPECT_TRUE(c.SetOdometry(Hovering(10 * kMs)));
  EXPECT_FALSE(c.SetOdometry(Hovering(10 * kMs)));  // not newer
  PositionReference r = Hold({0, 0, 2});
  r.yaw_rad = NAN;
  EXPECT_FALSE(c.SetReference(r));
  r = Hold({0, 0, 2});
  r.trajectory.resize(2);
  r.trajectory[0].stamp_ns = 5;
  r.trajectory[1].stamp_ns = 5;  // not increasing
  EXPECT_FALSE(c.SetReference(r));
  const ControlOutput out = c.Compute(20 * kMs);
  EXPECT_EQ(out.status.odometry_rejected, 3u);
  EXPECT_EQ(out.status.references_rejected, 2u);
  EXPECT_EQ(out.status.mode, ControlMode::kIdle);
}

TEST(PositionController, SolverFailureHoldsLastCommandThenHovers) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.hold_last_command_s = 0.05;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({1.0, 0.0, 2.0})));  // 1 m away: tilted command
  int64_t t = 0;
  ControlOutput out;
  for (int i = 0; i < 5; ++i, t += 10 * kMs) {
    ASSERT_TRUE(c.SetOdometry(Hovering(t)));
    out = c.Compute(t);
  }
  ASSERT_EQ(out.status.mode, ControlMode::kNominal);
  const AttitudeThrustCommand good = out.command;
  ASSERT_GT(good.pitch_rad, 0.05);  // towards +x
  c.InjectSolverFailures(10);
  std::vector<ControlMode> modes;
  for (int i = 0; i < 10; ++i, t += 10 * kMs) {
    ASSERT_TRUE(c.SetOdometry(Hovering(t)));
    out = c.Compute(t);
    modes.push_back(out.status.mode);
    EXPECT_FALSE(out.status.solver_ok);
    if (out.status.mode == ControlMode::kHoldLastCommand) {
      EXPECT_EQ(out.command.pitch_rad, good.pitch_rad);
      EXPECT_EQ(out.command.thrust_n, good.thrust_n);
    } else {
      EXPECT_EQ(out.status.mode, ControlMode::kHoverFallback);
      EXPECT_EQ(out.command.pitch_rad, 0.0);
      EXPECT_EQ(out.command.roll_rad, 0.0);
      EXPECT_NEAR(out.command.thrust_n, HoverThrust(o), 0.5);
    }
  }
  // 50 ms of holding (ticks at 10..50 ms after the last good one), then hover.
  EXPECT_EQ(modes.front(), ControlMode::kHoldLastCommand);
  EXPECT_EQ(modes[4], ControlMode::kHoldLastCommand);
  EXPECT_EQ(modes[5], ControlMode::kHoverFallback);
  EXPECT_EQ(modes.back(), ControlMode::kHoverFallback);
  EXPECT_EQ(out.status.solver_failures, 10u);
  ASSERT_TRUE(c.SetOdometry(Hovering(t)));
  out = c.Compute(t);
  EXPECT_EQ(out.status.mode, ControlMode::kNominal);  // recovers
}

TEST(PositionController, OdometryLossHoversThenHandsOverToTheFcu) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.odometry_timeout_s = 0.1;
  o.odometry_hover_s = 0.5;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 2})));
  ASSERT_TRUE(c.SetOdometry(Hovering(0)));
  EXPECT_TRUE(c.Compute(0).publish);
  ControlOutput out = c.Compute(150 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostHover);
  EXPECT_TRUE(out.publish);
  out = c.Compute(700 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostHandover);
  EXPECT_FALSE(out.publish);
  ASSERT_TRUE(c.SetOdometry(Hovering(710 * kMs)));
  out = c.Compute(710 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kNominal);
  EXPECT_TRUE(out.publish);
}

TEST(PositionController, OdometryLossHoversThenDescendsWithoutHandover) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.hand_over_on_odometry_loss = false;
  o.odometry_timeout_s = 0.1;
  o.odometry_hover_s = 0.5;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 2})));
  ASSERT_TRUE(c.SetOdometry(Hovering(0)));
  EXPECT_EQ(c.Compute(0).status.mode, ControlMode::kNominal);
  EXPECT_EQ(c.Compute(100 * kMs).status.mode, ControlMode::kNominal);  // exactly at the limit
  ControlOutput out = c.Compute(150 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostHover);
  EXPECT_EQ(out.command.roll_rad, 0.0);
  EXPECT_NEAR(out.command.thrust_n, HoverThrust(o), 0.5);
  out = c.Compute(700 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostDescend);
  EXPECT_LT(out.command.thrust_n, HoverThrust(o) - 1.0);
  ASSERT_TRUE(c.SetOdometry(Hovering(710 * kMs)));
  EXPECT_EQ(c.Compute(710 * kMs).status.mode, ControlMode::kNominal);
}

// Open loop, a wrong external-force estimate must not make the vehicle climb: the observer is
// taught a 2 m/s^2 downward "force" (odometry sinking although hover thrust is commanded, as
// when the state estimate goes bad before it is declared degraded), then the odometry stops.
TEST(PositionController, OpenLoopDescentNeverCommandsMoreThanNominalHover) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.hand_over_on_odometry_loss = false;
  o.odometry_timeout_s = 0.1;
  o.odometry_hover_s = 0.5;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 10})));
  const double a = 2.0;
  ControlOutput out;
  int64_t t = 0;
  for (; t <= 3000 * kMs; t += 10 * kMs) {
    const double ts = static_cast<double>(t) * 1e-9;
    Odometry odom = Hovering(t, {0, 0, 10.0 - 0.5 * a * ts * ts});
    odom.v_WB_W.z() = -a * ts;
    ASSERT_TRUE(c.SetOdometry(odom));
    out = c.Compute(t);
  }
  ASSERT_LT(out.status.f_ext_W_n.z(), -0.5 * o.model.mass_kg * a);  // learned the fake force
  const double last_z = 10.0 - 0.5 * a * 9.0;
  out = c.Compute(t + 200 * kMs);
  EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostHover);
  EXPECT_LE(out.command.thrust_n, HoverThrust(o) + 1e-9);
  EXPECT_NEAR(out.status.last_odometry_z_m, last_z, 0.1);
  EXPECT_NEAR(out.status.odometry_lost_s, 0.2 - 0.1 + 0.01, 0.011);
  for (int64_t dt = 1000 * kMs; dt <= 30000 * kMs; dt += 1000 * kMs) {
    out = c.Compute(t + dt);
    EXPECT_EQ(out.status.mode, ControlMode::kOdometryLostDescend);
    EXPECT_LT(out.command.thrust_n, HoverThrust(o) - 0.1) << dt;
  }
}

TEST(PositionController, BadAgentStatesAreDroppedAndCounted) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.own_id = 1;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 2})));
  const int64_t t = 1000 * kMs;
  ASSERT_TRUE(c.SetOdometry(Hovering(t)));
  std::vector<AgentObstacle> agents(5);
  for (size_t i = 0; i < agents.size(); ++i) {
    agents[i].id = static_cast<uint32_t>(i + 1);
    agents[i].stamp_ns = t;
    agents[i].p_W = Eigen::Vector3d(2.0, 0.5 * i, 2.0);
  }
  agents[0].p_W.setConstant(NAN);        // own id: ignored, not counted
  agents[1].p_W.y() = NAN;               // invalid
  agents[2].stamp_ns = t - 2000 * kMs;   // stale (lifespan 0.5 s)
  agents[3].v_W = Eigen::Vector3d(99, 0, 0);  // implausible speed
  c.SetAgentStates(agents);
  const ControlOutput out = c.Compute(t);
  EXPECT_EQ(out.status.agents_dropped_invalid, 2u);
  EXPECT_EQ(out.status.agents_dropped_stale, 1u);
  EXPECT_EQ(out.status.active_obstacles, 1);  // only agent 5
  EXPECT_TRUE(out.status.solver_ok);
  EXPECT_TRUE(std::isfinite(out.status.min_predicted_distance_m));
  EXPECT_FALSE(out.status.separation_violation_predicted);  // agent 5 is 2.8 m away
  EXPECT_TRUE(out.status.obstacles_hard);  // feasible: hard QP constraints
}

TEST(PositionController, FlagsPredictedSeparationViolation) {
  PositionControllerOptions o = DefaultControllerOptions();
  o.own_id = 1;
  PositionController c(o);
  ASSERT_TRUE(c.SetReference(Hold({0, 0, 2})));
  const int64_t t = 1000 * kMs;
  ASSERT_TRUE(c.SetOdometry(Hovering(t)));
  AgentObstacle a;
  a.id = 2;
  a.stamp_ns = t;
  a.p_W = Eigen::Vector3d(0.3, 0, 2);  // already far too close
  c.SetAgentStates({a});
  const ControlOutput out = c.Compute(t);
  EXPECT_TRUE(out.status.solver_ok);
  EXPECT_TRUE(out.status.separation_violation_predicted);
  EXPECT_FALSE(out.status.obstacles_hard);  // infeasible within one node: soft fallback
  EXPECT_LT(out.command.pitch_rad, -0.1);  // gets away from it (towards -x)
}

TEST(PositionController, OutputNeverExceedsBoundsForWildReferences) {
  PositionControllerOptions o = DefaultControllerOptions();
  PositionController c(o);
  int64_t t = 0;
  const Eigen::Vector3d refs[3] = {{100, -50, 30}, {-200, 0, -5}, {0, 0, 2}};
  for (int i = 0; i < 300; ++i, t += 10 * kMs) {
    if (i % 100 == 0) {
      ASSERT_TRUE(c.SetReference(Hold(refs[i / 100])));
    }
    ASSERT_TRUE(c.SetOdometry(Hovering(t)));
    const ControlOutput out = c.Compute(t);
    ASSERT_LE(std::abs(out.command.roll_rad), o.nmpc.max_tilt_rad);
    ASSERT_LE(std::abs(out.command.pitch_rad), o.nmpc.max_tilt_rad);
    ASSERT_GE(out.command.thrust_n, o.nmpc.min_thrust_n);
    ASSERT_LE(out.command.thrust_n, o.nmpc.max_thrust_n);
    ASSERT_LE(std::abs(out.command.yaw_rate_radps), o.max_yaw_rate_radps);
  }
}

TEST(PositionController, TrajectoryReferenceIsInterpolated) {
  PositionController c(DefaultControllerOptions());
  PositionReference r;
  r.stamp_ns = 0;
  r.p_W = Eigen::Vector3d(0, 0, 2);
  for (int i = 0; i <= 10; ++i) {
    TrajectoryPoint pt;
    pt.stamp_ns = i * 100 * kMs;
    pt.p_W = Eigen::Vector3d(0.1 * i, 0, 2);  // 1 m/s along x
    pt.v_W = Eigen::Vector3d(1, 0, 0);
    r.trajectory.push_back(pt);
  }
  ASSERT_TRUE(c.SetReference(r));
  ASSERT_TRUE(c.SetOdometry(Hovering(0)));
  const ControlOutput out = c.Compute(0);
  ASSERT_TRUE(out.status.solver_ok);
  EXPECT_GT(out.command.pitch_rad, 0.01);  // accelerates along +x
  // The plan follows the ramp: the predicted position after 1 s is near x = 1 m.
  const auto& x = c.nmpc().predicted_states();
  EXPECT_NEAR(x[10].x(), 1.0, 0.4);
}

}  // namespace
}  // namespace magpie::control
