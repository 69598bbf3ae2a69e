#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "magpie/position_control/nmpc.hpp"

namespace magpie::control {
namespace {

constexpr double kControlDt = 0.01;

struct Fixture {
  NmpcOptions options;
  ModelParams params;
  Eigen::Matrix3Xd p_ref, v_ref;

  explicit Fixture(const Eigen::Vector3d& goal) {
    p_ref = goal.replicate(1, options.horizon_nodes + 1);
    v_ref = Eigen::Matrix3Xd::Zero(3, options.horizon_nodes + 1);
  }
};

// Closed loop on the NMPC's own model (exact plant), one control tick per call.
StateVector PlantStep(const ModelParams& p, const StateVector& x, const InputVector& u) {
  StateVector y = x;
  for (int i = 0; i < 10; ++i) y = DiscreteStep(p, y, u, 0.0, Eigen::Vector3d::Zero(), 0.001);
  return y;
}

TEST(NmpcOptions, ValidateNamesField) {
  NmpcOptions o;
  EXPECT_TRUE(o.IsValid()) << o.Validate();
  o.horizon_nodes = 10;
  EXPECT_NE(o.Validate().find("horizon_nodes"), std::string::npos);
  o = NmpcOptions();
  o.node_dt_s = 0.05;  // 20 * 0.05 = 1 s < 1.5 s
  EXPECT_NE(o.Validate().find("horizon_nodes * node_dt_s"), std::string::npos);
  o = NmpcOptions();
  o.r_input.x() = 0.0;
  EXPECT_NE(o.Validate().find("r_input"), std::string::npos);
  o = NmpcOptions();
  o.max_thrust_n = o.min_thrust_n;
  EXPECT_NE(o.Validate().find("min_thrust_n"), std::string::npos);
}

TEST(Nmpc, HoverAtReferenceGivesHoverInput) {
  Fixture f(Eigen::Vector3d(0, 0, 2));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  x[2] = 2.0;
  const InputVector hover(0.0, 0.0, f.params.gravity_mps2);
  NmpcResult r;
  ASSERT_TRUE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, hover, 0.0, &r));
  EXPECT_TRUE(r.ok);
  EXPECT_NEAR(r.u0[0], 0.0, 1e-6);
  EXPECT_NEAR(r.u0[1], 0.0, 1e-6);
  EXPECT_NEAR(r.u0[2], f.params.gravity_mps2, 1e-4);
  EXPECT_TRUE(std::isinf(r.min_distance_m));
}

TEST(Nmpc, CompensatesExternalForceInInput) {
  Fixture f(Eigen::Vector3d(0, 0, 2));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  x[2] = 2.0;
  const Eigen::Vector3d force(0.5, 0.0, -2.0);  // m/s^2: push to +x and down (payload)
  NmpcResult r;
  InputVector u(0, 0, f.params.gravity_mps2);
  for (int i = 0; i < 300; ++i) {
    ASSERT_TRUE(nmpc.Solve(x, 0.0, force, f.p_ref, f.v_ref, {}, u, kControlDt, &r));
    u = r.u0;
  }
  // Thrust must cover gravity plus the downward force; pitch must lean against +x (negative).
  EXPECT_NEAR(u[2], std::hypot(0.5, f.params.gravity_mps2 + 2.0), 0.05);
  EXPECT_LT(u[1], -0.02);
}

TEST(Nmpc, StepStaysWithinInputBoundsAndConverges) {
  Fixture f(Eigen::Vector3d(10, -10, 5));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  x[2] = 2.0;
  InputVector u(0, 0, f.params.gravity_mps2);
  const double t_lo = f.options.min_thrust_n / f.params.mass_kg;
  const double t_hi = f.options.max_thrust_n / f.params.mass_kg;
  NmpcResult r;
  for (int i = 0; i < 1500; ++i) {
    ASSERT_TRUE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, u, kControlDt,
                           &r));
    for (const InputVector& ui : nmpc.predicted_inputs()) {
      ASSERT_LE(std::abs(ui[0]), f.options.max_tilt_rad + 1e-12);
      ASSERT_LE(std::abs(ui[1]), f.options.max_tilt_rad + 1e-12);
      ASSERT_GE(ui[2], t_lo - 1e-12);
      ASSERT_LE(ui[2], t_hi + 1e-12);
    }
    u = r.u0;
    x = PlantStep(f.params, x, u);
  }
  EXPECT_LT((x.head<3>() - Eigen::Vector3d(10, -10, 5)).norm(), 0.05);
}

TEST(Nmpc, KeepsDistanceToStaticObstacleOnTheWay) {
  // Goal behind an obstacle sitting on the straight line: the plant stops short of it.
  Fixture f(Eigen::Vector3d(4, 0, 2));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  x[2] = 2.0;
  NmpcObstacle ob;
  ob.id = 7;
  ob.p_W = Eigen::Vector3d(4, 0, 2);
  ob.distance_m = 1.0;
  InputVector u(0, 0, f.params.gravity_mps2);
  NmpcResult r;
  double min_dist = 1e9;
  for (int i = 0; i < 800; ++i) {
    ASSERT_TRUE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {ob}, u, kControlDt,
                           &r));
    u = r.u0;
    x = PlantStep(f.params, x, u);
    min_dist = std::min(min_dist, (x.head<3>() - ob.p_W).norm());
  }
  EXPECT_GE(min_dist, 0.97);  // soft in transients (augmented Lagrangian)
  // Settled: exactly at the distance (the multiplier makes it hard at equilibrium).
  EXPECT_NEAR((x.head<3>() - ob.p_W).norm(), 1.0, 0.01);
  EXPECT_NEAR(r.min_distance_m, 1.0, 0.01);
}

TEST(Nmpc, InjectedAndNonFiniteFailuresReportFalse) {
  Fixture f(Eigen::Vector3d(0, 0, 2));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  const InputVector u(0, 0, 9.81);
  NmpcResult r;
  nmpc.InjectFailures(1);
  EXPECT_FALSE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, u, 0.01, &r));
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, u, 0.01, &r));
  x[0] = NAN;
  EXPECT_FALSE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, u, 0.01, &r));
  x[0] = 0.0;
  Eigen::Matrix3Xd bad = f.p_ref;
  bad(1, 3) = INFINITY;
  EXPECT_FALSE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), bad, f.v_ref, {}, u, 0.01, &r));
  EXPECT_FALSE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref.leftCols(3), f.v_ref, {}, u,
                          0.01, &r));
}

// An agent constraint that can only be kept by going below the floor: the QP with everything
// hard is infeasible, the static constraints stay hard and the agent's becomes soft.
TEST(Nmpc, StaticConstraintsOutrankAgents) {
  Fixture f(Eigen::Vector3d(0, 0, 1.5));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  x.head<3>() = Eigen::Vector3d(0, 0, 1.5);
  const double hover = f.params.gravity_mps2;
  InputVector u(0, 0, hover);
  NmpcObstacle above;  // 0.5 m above, sinking at 1 m/s, wants 1.1 m
  above.id = 2;
  above.p_W = Eigen::Vector3d(0, 0, 2.0);
  above.v_W = Eigen::Vector3d(0, 0, -1.0);
  above.distance_m = 1.1;
  NmpcStatic floor;
  floor.floor_z_m = 1.2;
  NmpcResult r;
  ASSERT_TRUE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {above}, floor, u, 0.0,
                         &r));
  EXPECT_FALSE(r.hard_constraints);
  EXPECT_TRUE(r.static_hard);
  EXPECT_GE(r.min_static_margin_m, -1e-3);
  for (const auto& xk : nmpc.predicted_states()) EXPECT_GE(xk.z(), 1.2 - 1e-3);
}

// A box: the plan keeps the clearance at every node from one solve; a far box stays out of the
// QP (margin above static_activation_margin_m) and changes nothing.
TEST(Nmpc, StaticBoxKeepsTheClearanceAndAFarBoxChangesNothing) {
  Fixture f(Eigen::Vector3d(6, 0, 2));  // behind the box
  f.options.hard_obstacle_constraints = true;
  StateVector x = StateVector::Zero();
  x.head<3>() = Eigen::Vector3d(0, 0, 2);
  const InputVector u(0, 0, f.params.gravity_mps2);
  NmpcStatic wall;
  wall.clearance_m = 1.0;
  wall.boxes.push_back({7, {Eigen::Vector3d(2, -5, 0), Eigen::Vector3d(3, 5, 10)}});
  Nmpc nmpc(f.options, f.params);
  StateVector xs = x;
  InputVector us = u;
  for (int i = 0; i < 300; ++i) {
    NmpcResult r;
    ASSERT_TRUE(nmpc.Solve(xs, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, wall, us,
                           i == 0 ? 0.0 : kControlDt, &r));
    us = r.u0;
    xs = PlantStep(f.params, xs, us);
    ASSERT_LE(xs.x(), 1.0 + 0.02) << "tick " << i;
  }
  EXPECT_GT(xs.x(), 0.9);  // it went as close as allowed
  // The same solve with a box 30 m away and without statics: identical inputs.
  NmpcStatic far;
  far.boxes.push_back({1, {Eigen::Vector3d(30, -5, 0), Eigen::Vector3d(31, 5, 10)}});
  Nmpc a(f.options, f.params), b(f.options, f.params);
  NmpcResult ra, rb;
  Fixture g(Eigen::Vector3d(1, 0, 2));
  ASSERT_TRUE(a.Solve(x, 0.0, Eigen::Vector3d::Zero(), g.p_ref, g.v_ref, {}, far, u, 0.0, &ra));
  ASSERT_TRUE(b.Solve(x, 0.0, Eigen::Vector3d::Zero(), g.p_ref, g.v_ref, {}, u, 0.0, &rb));
  EXPECT_EQ(ra.u0, rb.u0);
  EXPECT_GT(ra.min_static_margin_m, 1e6);  // left out: no margin reported
}

TEST(Nmpc, RejectsANonFiniteStaticInput) {
  Fixture f(Eigen::Vector3d(0, 0, 2));
  Nmpc nmpc(f.options, f.params);
  StateVector x = StateVector::Zero();
  const InputVector u(0, 0, f.params.gravity_mps2);
  NmpcStatic bad;
  bad.floor_z_m = std::nan("");
  NmpcResult r;
  EXPECT_FALSE(nmpc.Solve(x, 0.0, Eigen::Vector3d::Zero(), f.p_ref, f.v_ref, {}, bad, u, 0.0, &r));
}

}  // namespace
}  // namespace magpie::control
