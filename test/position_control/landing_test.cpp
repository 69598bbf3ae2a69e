// The touchdown logic (LandingLogic): when the motors go off after a landing and how, including
// the case that crashed a MAV (motors cut in the air after an odometry loss, mbzirc2017 seed 17).
#include "magpie/position_control/landing.hpp"

#include <gtest/gtest.h>

namespace magpie::control {
namespace {

constexpr int64_t kS = 1'000'000'000;

// Open-loop descent at 0.5 m/s.
LandingLogic Logic(LandingOptions o = {}) {
  return LandingLogic(o, [](double h) { return h > 0 ? h / 0.5 : 0.0; });
}

LandingInputs At(double t_s, double ref_t_s, double ref_z) {
  LandingInputs in;
  in.now_ns = static_cast<int64_t>(t_s * kS);
  in.last_reference_ns = ref_t_s < 0 ? -1 : static_cast<int64_t>(ref_t_s * kS);
  in.last_reference_z_m = ref_z;
  in.mode = ControlMode::kNominal;
  return in;
}

TEST(LandingLogic, FreshReferenceOrNoneYetKeepsTheMotorsOn) {
  LandingLogic l = Logic();
  EXPECT_FALSE(l.Update(At(5.0, -1, 0.0)).motors_off);   // never a reference
  EXPECT_FALSE(l.Update(At(5.0, 4.5, 0.0)).motors_off);  // at the ground but fresh (0.5 s < 1 s)
}

TEST(LandingLogic, StaleGroundReferenceRampsTheMotorsDownLevel) {
  LandingLogic l = Logic();
  LandingDecision d = l.Update(At(11.0, 10.0, 0.2));  // exactly the timeout: not yet
  EXPECT_FALSE(d.motors_off);
  d = l.Update(At(11.01, 10.0, 0.2));
  ASSERT_TRUE(d.motors_off);
  EXPECT_EQ(d.event, LandingEvent::kMotorsOff);
  EXPECT_DOUBLE_EQ(d.hover_fraction, 0.9);
  d = l.Update(At(12.01, 10.0, 0.2));  // half of the 2 s ramp
  EXPECT_EQ(d.event, LandingEvent::kNone);
  EXPECT_NEAR(d.hover_fraction, 0.45, 1e-9);
  d = l.Update(At(20.0, 10.0, 0.2));
  EXPECT_DOUBLE_EQ(d.hover_fraction, 0.0);
  EXPECT_TRUE(l.motors_off());
}

TEST(LandingLogic, StaleReferenceInTheAirHoldsInsteadOfCuttingTheMotors) {
  LandingLogic l = Logic();
  EXPECT_FALSE(l.Update(At(30.0, 10.0, 8.0)).motors_off);  // the mission went quiet at 8 m
}

// Odometry lost during the landing: a stale ground reference is no evidence of touchdown. The
// controller descends open-loop; the motors go off only once that descent can have come down
// from the last known height (8 m at 0.5 m/s = 15.4 s above idle) plus the margin (10 s).
TEST(LandingLogic, OdometryLostTheMotorsWaitForTheOpenLoopDescent) {
  LandingLogic l = Logic();
  LandingInputs in = At(20.0, 10.0, 0.0);
  in.mode = ControlMode::kOdometryLostDescend;
  in.last_odometry_z_m = 8.0;
  const double needed = (8.0 - 0.3) / 0.5 + 10.0;
  in.odometry_lost_s = needed - 0.1;
  EXPECT_FALSE(l.Update(in).motors_off);  // seed 17: cutting here dropped it from the air
  in.mode = ControlMode::kOdometryLostHover;  // not descending yet: never off
  in.odometry_lost_s = needed + 1.0;
  EXPECT_FALSE(l.Update(in).motors_off);
  in.mode = ControlMode::kOdometryLostDescend;
  const LandingDecision d = l.Update(in);
  EXPECT_TRUE(d.motors_off);
  EXPECT_EQ(d.event, LandingEvent::kMotorsOffOpenLoop);
}

TEST(LandingLogic, AnEstimatorDroppingOutOnTheGroundDoesNotSpinThemUpAgain) {
  LandingLogic l = Logic();
  ASSERT_TRUE(l.Update(At(12.0, 10.0, 0.0)).motors_off);  // landed with odometry
  LandingInputs in = At(13.0, 10.0, 0.0);
  in.mode = ControlMode::kOdometryLostHover;  // VIO lost at touchdown
  in.odometry_lost_s = 0.6;
  in.last_odometry_z_m = 0.05;
  const LandingDecision d = l.Update(in);
  EXPECT_TRUE(d.motors_off);
  EXPECT_EQ(d.event, LandingEvent::kNone);
}

TEST(LandingLogic, AFreshReferenceTurnsTheMotorsOnAgain) {
  LandingLogic l = Logic();
  ASSERT_TRUE(l.Update(At(12.0, 10.0, 0.0)).motors_off);
  const LandingDecision d = l.Update(At(30.0, 29.9, 0.0));  // take-off: a new reference
  EXPECT_FALSE(d.motors_off);
  EXPECT_EQ(d.event, LandingEvent::kMotorsOn);
}

TEST(LandingLogic, ZeroRampCutsAtOnceAndOptionsAreValidated) {
  LandingOptions o;
  o.motor_ramp_s = 0.0;
  LandingLogic l = Logic(o);
  const LandingDecision d = l.Update(At(12.0, 10.0, 0.0));
  EXPECT_TRUE(d.motors_off);
  EXPECT_DOUBLE_EQ(d.hover_fraction, 0.0);
  EXPECT_EQ(LandingOptions().Validate(), "");
  o = LandingOptions();
  o.reference_timeout_s = 0.0;
  EXPECT_EQ(o.Validate(), "reference_timeout_s = 0, expected (0, 60] s");
  o = LandingOptions();
  o.motor_ramp_s = -1;
  EXPECT_NE(o.Validate().find("motor_ramp_s"), std::string::npos);
}

}  // namespace
}  // namespace magpie::control
