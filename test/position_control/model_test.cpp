#include <gtest/gtest.h>

#include <cmath>

#include "magpie/position_control/disturbance_observer.hpp"
#include "magpie/position_control/model.hpp"

namespace magpie::control {
namespace {

TEST(Model, SignConventions) {
  // Positive pitch accelerates towards +x, positive roll towards -y (ENU/FLU, ZYX Euler).
  const Eigen::Vector3d zp = BodyZ(0.0, 0.2, 0.0);
  EXPECT_GT(zp.x(), 0.1);
  const Eigen::Vector3d zr = BodyZ(0.2, 0.0, 0.0);
  EXPECT_LT(zr.y(), -0.1);
  // Yaw by +90 deg turns "pitch forward" into +y.
  const Eigen::Vector3d zy = BodyZ(0.0, 0.2, M_PI / 2);
  EXPECT_GT(zy.y(), 0.1);
  EXPECT_NEAR(zy.x(), 0.0, 1e-12);
}

TEST(Model, JacobiansMatchFiniteDifferences) {
  ModelParams p;
  StateVector x;
  x << 1.0, -2.0, 3.0, 0.5, -0.3, 0.2, 0.1, -0.15;
  InputVector u(0.2, -0.1, 10.5);
  const Eigen::Vector3d f(0.3, -0.2, 0.5);
  const double yaw = 0.7, dt = 0.1;
  StateMatrix A;
  InputMatrix B;
  DiscreteStep(p, x, u, yaw, f, dt, &A, &B);
  const double h = 1e-6;
  for (int i = 0; i < kNx; ++i) {
    StateVector xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const StateVector col =
        (DiscreteStep(p, xp, u, yaw, f, dt) - DiscreteStep(p, xm, u, yaw, f, dt)) / (2 * h);
    EXPECT_LT((col - A.col(i)).norm(), 1e-7) << "A column " << i;
  }
  for (int i = 0; i < kNu; ++i) {
    InputVector up = u, um = u;
    up[i] += h;
    um[i] -= h;
    const StateVector col =
        (DiscreteStep(p, x, up, yaw, f, dt) - DiscreteStep(p, x, um, yaw, f, dt)) / (2 * h);
    EXPECT_LT((col - B.col(i)).norm(), 1e-7) << "B column " << i;
  }
}

TEST(Model, EquilibriumInputHolds) {
  ModelParams p;
  const Eigen::Vector3d f(1.0, -0.5, -2.0);
  double roll = 0, pitch = 0;
  const InputVector u = EquilibriumInput(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.4,
                                         f, &roll, &pitch);
  StateVector x = StateVector::Zero();
  x[6] = roll;
  x[7] = pitch;
  for (int k = 0; k < 50; ++k) x = DiscreteStep(p, x, u, 0.4, f, 0.1);
  EXPECT_LT(x.head<6>().norm(), 1e-9);
  EXPECT_NEAR(x[6], roll, 1e-12);
}

TEST(Model, ValidateNamesBadField) {
  ModelParams p;
  EXPECT_TRUE(p.IsValid());
  p.roll_time_constant_s = -1.0;
  EXPECT_NE(p.Validate().find("roll_time_constant_s"), std::string::npos);
  p = ModelParams();
  p.drag_coefficients_ps.y() = NAN;
  EXPECT_NE(p.Validate().find("drag_coefficients_ps[1]"), std::string::npos);
}

TEST(Model, EulerRoundTrip) {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
  const Eigen::Vector3d rpy = EulerZyx(q);
  EXPECT_NEAR(rpy[0], 0.1, 1e-12);
  EXPECT_NEAR(rpy[1], -0.2, 1e-12);
  EXPECT_NEAR(rpy[2], 0.3, 1e-12);
}

// The observer learns a constant unmodelled force (here the vehicle is 2 m/s^2 heavier than the
// model) when allowed to, and holds its estimate while told the command is saturated, still
// following the measured position and velocity.
TEST(DisturbanceObserver, LearnsAForceAndHoldsItWhileSaturated) {
  ModelParams params;
  const InputVector u(0.0, 0.0, params.gravity_mps2);  // hover command
  const Eigen::Vector3d true_f(0.0, 0.0, -2.0);
  for (bool adapt : {true, false}) {
    DisturbanceObserver obs(DisturbanceObserverOptions(), params);
    StateVector x = StateVector::Zero();
    x[2] = 5.0;
    const double dt = 0.01;
    for (int i = 0; i <= 300; ++i) {
      ASSERT_TRUE(obs.Update(static_cast<int64_t>(i) * 10'000'000, x, 0.0, u, adapt || i == 0));
      x = DiscreteStep(params, x, u, 0.0, true_f, dt);
    }
    if (adapt) {
      EXPECT_NEAR(obs.force_mps2().z(), -2.0, 0.1);
    } else {
      EXPECT_NEAR(obs.force_mps2().norm(), 0.0, 1e-12);
    }
  }
}

}  // namespace
}  // namespace magpie::control
