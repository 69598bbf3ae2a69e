#include "magpie/sim/multicopter.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace magpie::sim {
namespace {

constexpr double kDt = 0.0025;  // 400 Hz

MulticopterState Airborne(double z) {
  MulticopterState s;
  s.p_WB = Eigen::Vector3d(0.0, 0.0, z);
  return s;
}

void RunFor(Multicopter& mc, double seconds, const AttitudeThrustInput& u,
            const Eigen::Vector3d& wind = Eigen::Vector3d::Zero(), double payload = 0.0) {
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int i = 0; i < n; ++i) mc.Step(kDt, u, wind, payload);
}

TEST(Multicopter, HoverEquilibrium) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(5.0));
  AttitudeThrustInput u;
  u.thrust_n = params.mass_kg * kGravity;
  RunFor(mc, 10.0, u);
  EXPECT_LT((mc.state().p_WB - Eigen::Vector3d(0, 0, 5)).norm(), 1e-6);
  EXPECT_LT(mc.state().v_WB_W.norm(), 1e-7);
  EXPECT_LT((mc.specific_force_B() - Eigen::Vector3d(0, 0, kGravity)).norm(), 1e-9);
  EXPECT_NEAR(mc.total_thrust_n(), params.mass_kg * kGravity, 1e-9);
  EXPECT_FALSE(mc.state().on_ground);
  EXPECT_FALSE(mc.state().crashed);
  // Momentum theory: each rotor ~5.9 N -> ~77 W per rotor with FM 0.6 and 80 % motors.
  EXPECT_GT(mc.electrical_power_w(), 350.0);
  EXPECT_LT(mc.electrical_power_w(), 600.0);
}

TEST(Multicopter, FreeFallWithoutDragIsParabolic) {
  MulticopterParams params;
  params.drag_coeff_x = params.drag_coeff_y = params.drag_coeff_z = 0.0;
  Multicopter mc(params, Airborne(100.0));
  RunFor(mc, 2.0, AttitudeThrustInput{});
  EXPECT_NEAR(mc.state().p_WB.z(), 100.0 - 0.5 * kGravity * 4.0, 1e-9);
  EXPECT_NEAR(mc.state().v_WB_W.z(), -kGravity * 2.0, 1e-9);
  EXPECT_LT(mc.specific_force_B().norm(), 1e-9);  // an accelerometer in free fall reads zero
}

TEST(Multicopter, FreeFallWithLinearDragMatchesAnalytic) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(100.0));
  const double t = 3.0;
  RunFor(mc, t, AttitudeThrustInput{});
  const double m = params.mass_kg, d = params.drag_coeff_z, g = kGravity;
  const double v_inf = m * g / d;
  const double v = -v_inf * (1.0 - std::exp(-d * t / m));
  const double z = 100.0 - v_inf * (t - m / d * (1.0 - std::exp(-d * t / m)));
  EXPECT_NEAR(mc.state().v_WB_W.z(), v, 1e-7);
  EXPECT_NEAR(mc.state().p_WB.z(), z, 1e-7);
  EXPECT_NEAR(mc.specific_force_B().z(), -d * v / m, 1e-7);  // drag pushes up
}

// Time at which `series` first reaches `fraction` of `final_value` (linear interpolation).
double RiseTime(const std::vector<double>& series, double final_value, double fraction) {
  for (size_t i = 1; i < series.size(); ++i) {
    if (series[i] >= fraction * final_value) {
      const double a = series[i - 1], b = series[i];
      return kDt * (static_cast<double>(i - 1) + (fraction * final_value - a) / (b - a));
    }
  }
  return -1.0;
}

TEST(Multicopter, PitchStepMatchesFirstOrderTau) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(20.0));
  AttitudeThrustInput u;
  u.pitch_rad = 0.1;
  u.thrust_n = params.mass_kg * kGravity / std::cos(0.1);
  std::vector<double> pitch{0.0};
  double max_error_vs_model = 0.0;
  for (int i = 1; i <= 800; ++i) {
    mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
    const double p = RollPitchYawOf(mc.state().q_WB).y();
    pitch.push_back(p);
    const double model = 0.1 * (1.0 - std::exp(-i * kDt / params.roll_pitch_tau_s));
    max_error_vs_model = std::max(max_error_vs_model, std::abs(p - model));
  }
  const double tau = RiseTime(pitch, 0.1, 1.0 - std::exp(-1.0));
  EXPECT_NEAR(tau, params.roll_pitch_tau_s, 0.01);
  EXPECT_NEAR(pitch.back(), 0.1, 2e-4);   // gain 1 after 7.7 tau
  EXPECT_LT(max_error_vs_model, 0.0075);  // whole curve within 7.5 % of the step
  EXPECT_GT(mc.state().v_WB_W.x(), 0.5);  // positive pitch accelerates forward (+x)
  EXPECT_LT(std::abs(mc.state().v_WB_W.y()), 1e-6);
}

TEST(Multicopter, RollStepMatchesTauAndMovesTowardsMinusY) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(20.0));
  AttitudeThrustInput u;
  u.roll_rad = 0.15;
  u.thrust_n = params.mass_kg * kGravity / std::cos(0.15);
  std::vector<double> roll{0.0};
  for (int i = 1; i <= 800; ++i) {
    mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
    roll.push_back(RollPitchYawOf(mc.state().q_WB).x());
  }
  EXPECT_NEAR(RiseTime(roll, 0.15, 1.0 - std::exp(-1.0)), params.roll_pitch_tau_s, 0.01);
  EXPECT_LT(mc.state().v_WB_W.y(), -0.5);
  EXPECT_NEAR(mc.state().p_WB.z(), 20.0, 0.1);
}

TEST(Multicopter, YawRateTracksCommand) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(10.0));
  AttitudeThrustInput u;
  u.yaw_rate_radps = 0.5;
  u.thrust_n = params.mass_kg * kGravity;
  RunFor(mc, 2.0, u);
  const double yaw_rate_w = (mc.state().q_WB * mc.state().w_B).z();
  EXPECT_NEAR(yaw_rate_w, 0.5, 1e-3);
  // Integral of a first-order rate response: 0.5 (t - tau (1 - e^{-t/tau})).
  const double expected_yaw =
      0.5 * (2.0 - params.yaw_rate_tau_s * (1.0 - std::exp(-2.0 / params.yaw_rate_tau_s)));
  EXPECT_NEAR(RollPitchYawOf(mc.state().q_WB).z(), expected_yaw, 0.01);
}

TEST(Multicopter, RestsOnGroundAndTakesOffAboveWeight) {
  const MulticopterParams params;
  Multicopter mc(params, MulticopterState{});  // z = 0: placed on the ground
  EXPECT_TRUE(mc.state().on_ground);
  EXPECT_DOUBLE_EQ(mc.state().p_WB.z(), params.contact_height_m);
  AttitudeThrustInput u;
  u.thrust_n = 0.95 * params.mass_kg * kGravity;
  RunFor(mc, 2.0, u);
  EXPECT_TRUE(mc.state().on_ground);
  EXPECT_DOUBLE_EQ(mc.state().p_WB.z(), params.contact_height_m);  // no sinking
  EXPECT_LT((mc.specific_force_B() - Eigen::Vector3d(0, 0, kGravity)).norm(), 1e-12);
  u.thrust_n = 1.2 * params.mass_kg * kGravity;
  RunFor(mc, 1.0, u);
  EXPECT_FALSE(mc.state().on_ground);
  // Net 0.2 g upwards minus drag: between 0.8 and 1 m after 1 s.
  EXPECT_GT(mc.state().p_WB.z() - params.contact_height_m, 0.8);
  EXPECT_LT(mc.state().p_WB.z() - params.contact_height_m, 0.99);
  EXPECT_FALSE(mc.state().crashed);
}

TEST(Multicopter, GentleLandingIsNotACrash) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(3.0));
  AttitudeThrustInput u;
  u.thrust_n = 0.97 * params.mass_kg * kGravity;  // sinks at < 1 m/s
  RunFor(mc, 10.0, u);
  EXPECT_TRUE(mc.state().on_ground);
  EXPECT_FALSE(mc.state().crashed);
  EXPECT_DOUBLE_EQ(mc.state().p_WB.z(), params.contact_height_m);
}

TEST(Multicopter, HardImpactIsACrash) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(10.0));
  RunFor(mc, 5.0, AttitudeThrustInput{});
  EXPECT_TRUE(mc.state().on_ground);
  EXPECT_TRUE(mc.state().crashed);
  EXPECT_NE(mc.crash_reason().find("impact"), std::string::npos);
  // A crashed vehicle does not take off again.
  AttitudeThrustInput u;
  u.thrust_n = 60.0;
  RunFor(mc, 1.0, u);
  EXPECT_TRUE(mc.state().on_ground);
  EXPECT_DOUBLE_EQ(mc.total_thrust_n(), 0.0);
}

TEST(Multicopter, TouchdownWithHorizontalSpeedSlidesOutUnderFriction) {
  MulticopterParams params;
  MulticopterState s = Airborne(params.contact_height_m + 0.0005);
  s.v_WB_W = Eigen::Vector3d(1.4, 0.0, -0.3);  // chasing a 5 km/h disc, gear touching
  s.q_WB = QuaternionFromRollPitchYaw(0.0, 0.1, 0.0);
  Multicopter mc(params, s);
  AttitudeThrustInput u;
  u.thrust_n = 0.8 * params.mass_kg * kGravity;
  mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
  mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
  ASSERT_TRUE(mc.state().on_ground);
  EXPECT_FALSE(mc.state().crashed);
  EXPECT_GT(mc.state().v_WB_W.x(), 1.3);  // not stopped dead
  double peak_accel = 0.0, peak_rate = 0.0;
  for (int i = 0; i < 400; ++i) {
    mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
    peak_accel = std::max(peak_accel, mc.specific_force_B().norm());
    peak_rate = std::max(peak_rate, mc.state().w_B.norm());
  }
  EXPECT_NEAR(mc.state().v_WB_W.norm(), 0.0, 1e-9);
  // Slid 1.4^2 / (2 * 0.6 g) = 0.17 m; decelerated at 0.6 g; tipped level at the settle rate.
  EXPECT_NEAR(mc.state().p_WB.x(), 0.167, 0.01);
  EXPECT_NEAR(peak_accel, kGravity * std::sqrt(1.0 + 0.36), 0.05);
  EXPECT_NEAR(peak_rate, params.ground_settle_rate_radps, 1e-6);
  EXPECT_NEAR(TiltOf(mc.state().q_WB), 0.0, 1e-9);
}

TEST(Multicopter, PayloadMassNeedsMoreThrust) {
  const MulticopterParams params;
  const double payload = 0.5;
  Multicopter light(params, Airborne(10.0));
  Multicopter loaded(params, Airborne(10.0));
  AttitudeThrustInput u;
  u.thrust_n = params.mass_kg * kGravity;
  RunFor(light, 1.0, u, Eigen::Vector3d::Zero(), payload);
  EXPECT_LT(light.state().v_WB_W.z(), -0.8);  // sinks
  u.thrust_n = (params.mass_kg + payload) * kGravity;
  RunFor(loaded, 3.0, u, Eigen::Vector3d::Zero(), payload);
  EXPECT_LT(loaded.state().v_WB_W.norm(), 1e-7);  // hovers again
}

TEST(Multicopter, MotorsSaturate) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(10.0));
  AttitudeThrustInput u;
  u.thrust_n = 1000.0;
  RunFor(mc, 0.5, u);
  EXPECT_LE(mc.total_thrust_n(), params.max_thrust_n + 1e-9);
  for (double f : mc.rotor_thrusts_n()) EXPECT_LE(f, params.rotor_max_thrust_n + 1e-12);
  // Full thrust plus a large tilt demand saturates rotors; attitude is kept, thrust is lost.
  u.thrust_n = params.max_thrust_n;
  u.roll_rad = 0.6;
  mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_TRUE(mc.saturated());
  RunFor(mc, 2.0, u);
  EXPECT_NEAR(RollPitchYawOf(mc.state().q_WB).x(), 0.6, 0.01);
}

TEST(Multicopter, WindPushesDownwind) {
  const MulticopterParams params;
  Multicopter mc(params, Airborne(10.0));
  AttitudeThrustInput u;
  u.thrust_n = params.mass_kg * kGravity;
  RunFor(mc, 10.0, u, Eigen::Vector3d(3.0, 0.0, 0.0));
  // Linear drag: v = w (1 - exp(-D t / m)) towards the wind speed.
  const double tc = params.mass_kg / params.drag_coeff_x;
  EXPECT_NEAR(mc.state().v_WB_W.x(), 3.0 * (1.0 - std::exp(-10.0 / tc)), 1e-6);
  RunFor(mc, 150.0, u, Eigen::Vector3d(3.0, 0.0, 0.0));
  EXPECT_NEAR(mc.state().v_WB_W.x(), 3.0, 1e-4);
}

TEST(Multicopter, RejectsBadInputAndParams) {
  MulticopterParams bad;
  bad.mass_kg = -1.0;
  EXPECT_NE(bad.Validate().find("mass_kg"), std::string::npos);
  bad = MulticopterParams();
  bad.roll_pitch_tau_s = std::nan("");
  EXPECT_NE(bad.Validate().find("roll_pitch_tau_s"), std::string::npos);
  EXPECT_TRUE(MulticopterParams().Validate().empty());
  Multicopter invalid(bad, Airborne(5.0));
  EXPECT_FALSE(invalid.params_valid());

  const MulticopterParams params;
  Multicopter mc(params, Airborne(5.0));
  AttitudeThrustInput u;
  u.thrust_n = params.mass_kg * kGravity;
  mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
  AttitudeThrustInput nan_input = u;
  nan_input.roll_rad = std::nan("");
  RunFor(mc, 1.0, nan_input);
  EXPECT_EQ(mc.rejected_inputs(), 400);
  EXPECT_TRUE(mc.state().p_WB.allFinite());
  EXPECT_LT((mc.state().p_WB - Eigen::Vector3d(0, 0, 5)).norm(), 1e-6);  // held last input
  mc.Step(-1.0, u, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_EQ(mc.rejected_inputs(), 401);
}

}  // namespace
}  // namespace magpie::sim

namespace magpie::sim {
namespace {

// The yaw loop of position control (rate = 1.5 x yaw error, at most 1 rad/s) around the FCU
// after the mixer starved yaw: 1.5 s of full thrust with roll and pitch swinging at the tilt
// limit while the loop asks to turn. With the yaw reference held within
// yaw_reference_limit_rad of the yaw (a rate controller's anti-windup) the yaw settles on its
// target without overshooting far; an unbounded reference runs ahead during the starvation and
// the same loop swings past the target by more (the negative control).
double WorstYawErrorAfterStarvation(double limit_rad) {
  MulticopterParams p;
  p.yaw_reference_limit_rad = limit_rad;
  Multicopter mc(p, Airborne(20.0));
  const double target = 1.0;
  double worst_after = 0.0;
  for (int i = 0; i < static_cast<int>(8.0 / kDt); ++i) {
    const double t = i * kDt;
    const double yaw = RollPitchYawOf(mc.state().q_WB).z();
    AttitudeThrustInput u;
    u.yaw_rate_radps = std::clamp(1.5 * std::remainder(target - yaw, 2.0 * M_PI), -1.0, 1.0);
    u.thrust_n = p.mass_kg * kGravity;
    if (t < 1.5) {
      u.thrust_n = p.max_thrust_n;
      u.roll_rad = (static_cast<int>(t / 0.25) % 2 ? 0.6 : -0.6);
      u.pitch_rad = -u.roll_rad;
    }
    mc.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
    if (t > 3.0) worst_after = std::max(worst_after, std::abs(std::remainder(target - yaw, 2.0 * M_PI)));
  }
  return worst_after;
}

TEST(Multicopter, TheYawReferenceDoesNotWindUpWhileTheMixerStarvesYaw) {
  const double bounded = WorstYawErrorAfterStarvation(MulticopterParams().yaw_reference_limit_rad);
  const double unbounded = WorstYawErrorAfterStarvation(M_PI);
  std::printf("yaw error after 3 s: %.3f rad with the limit, %.3f rad without\n", bounded, unbounded);
  EXPECT_LT(bounded, 0.05);
  EXPECT_GT(unbounded, 2.0 * bounded);
}

TEST(Multicopter, TheYawReferenceLimitIsValidated) {
  MulticopterParams p;
  p.yaw_reference_limit_rad = 0.0;
  EXPECT_NE(p.Validate().find("yaw_reference_limit_rad"), std::string::npos) << p.Validate();
  p.yaw_reference_limit_rad = 4.0;
  EXPECT_NE(p.Validate().find("yaw_reference_limit_rad"), std::string::npos) << p.Validate();
}

}  // namespace
}  // namespace magpie::sim
