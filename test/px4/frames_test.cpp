// ENU/FLU <-> NED/FRD on every axis, AttitudeThrustCommand <-> VehicleAttitudeSetpoint, the
// thrust normalisation and the yaw reference.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/setpoint.hpp"

namespace magpie::px4 {
namespace {

void ExpectVec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << a.transpose() << " vs " << b.transpose();
}

TEST(Px4Frames, WorldVectorsEastNorthUpBecomeNorthEastDown) {
  ExpectVec(EnuToNed({1, 0, 0}), {0, 1, 0});   // east
  ExpectVec(EnuToNed({0, 1, 0}), {1, 0, 0});   // north
  ExpectVec(EnuToNed({0, 0, 1}), {0, 0, -1});  // up
  ExpectVec(NedToEnu(EnuToNed({1.5, -2.0, 3.0})), {1.5, -2.0, 3.0});
}

TEST(Px4Frames, BodyVectorsForwardLeftUpBecomeForwardRightDown) {
  ExpectVec(FluToFrd({1, 0, 0}), {1, 0, 0});   // forward
  ExpectVec(FluToFrd({0, 1, 0}), {0, -1, 0});  // left = -right
  ExpectVec(FluToFrd({0, 0, 1}), {0, 0, -1});  // up = -down
  ExpectVec(FrdToFlu(FluToFrd({0.3, -0.7, 2.0})), {0.3, -0.7, 2.0});
}

// The defining property: a body vector rotated into the world is the same vector whichever
// convention, for any attitude.
TEST(Px4Frames, AttitudeConversionCommutesWithTheVectorConversions) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Quaterniond q_enu = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
    const Eigen::Vector3d v_flu(n(rng), n(rng), n(rng));
    const Eigen::Quaterniond q_ned = AttitudeEnuFluToNedFrd(q_enu);
    ExpectVec(EnuToNed(q_enu * v_flu), q_ned * FluToFrd(v_flu), 1e-12);
    EXPECT_NEAR(AttitudeNedFrdToEnuFlu(q_ned).angularDistance(q_enu), 0.0, 1e-9);
  }
}

TEST(Px4Frames, LevelFacingEastIsNedYawPlusNinetyDegrees) {
  const Eigen::Vector3d e = EulerZyxOf(AttitudeEnuFluToNedFrd(Eigen::Quaterniond::Identity()));
  EXPECT_NEAR(e.x(), 0.0, 1e-12);
  EXPECT_NEAR(e.y(), 0.0, 1e-12);
  EXPECT_NEAR(e.z(), M_PI_2, 1e-12);
}

TEST(Px4Frames, YawAngles) {
  EXPECT_NEAR(YawEnuToNed(0.0), M_PI_2, 1e-12);          // east
  EXPECT_NEAR(YawEnuToNed(M_PI_2), 0.0, 1e-12);          // north
  EXPECT_NEAR(std::abs(YawEnuToNed(-M_PI_2)), M_PI, 1e-12);  // south
  EXPECT_NEAR(YawEnuToNed(M_PI), -M_PI_2, 1e-12);        // west
  for (double y = -3.0; y <= 3.0; y += 0.25) {
    EXPECT_NEAR(WrapPi(YawNedToEnu(YawEnuToNed(y)) - y), 0.0, 1e-12) << y;
    // The same heading from the attitude conversion.
    const Eigen::Vector3d e = EulerZyxOf(AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(0, 0, y)));
    EXPECT_NEAR(WrapPi(e.z() - YawEnuToNed(y)), 0.0, 1e-12) << y;
  }
  // Counter-clockwise seen from above is clockwise-negative about down.
  EXPECT_EQ(YawRateEnuToNed(0.4), -0.4);
  EXPECT_EQ(YawRateNedToEnu(-0.4), 0.4);
}

// Roll: magpie's + roll tilts the thrust towards -y_B (right): PX4's + roll (right wing down),
// same sign. Pitch: magpie's + pitch tilts the thrust forward (nose down): PX4's - pitch.
TEST(Px4Frames, RollAndPitchSigns) {
  for (double yaw : {0.0, 0.7, -2.0}) {
    const Eigen::Vector3d roll = EulerZyxOf(AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(0.2, 0, yaw)));
    EXPECT_NEAR(roll.x(), 0.2, 1e-12);
    EXPECT_NEAR(roll.y(), 0.0, 1e-12);
    const Eigen::Vector3d pitch = EulerZyxOf(AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(0, 0.2, yaw)));
    EXPECT_NEAR(pitch.x(), 0.0, 1e-12);
    EXPECT_NEAR(pitch.y(), -0.2, 1e-12);
    EXPECT_NEAR(WrapPi(pitch.z() - YawEnuToNed(yaw)), 0.0, 1e-12);
    const Eigen::Vector3d both = EulerZyxOf(AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(-0.3, 0.25, yaw)));
    EXPECT_NEAR(both.x(), -0.3, 1e-12);
    EXPECT_NEAR(both.y(), -0.25, 1e-12);
  }
  // Thrust direction: facing east, + pitch: PX4's thrust (-z_FRD) points north-east-up with an
  // east component (NED y > 0).
  const Eigen::Quaterniond q_ned = AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(0, 0.2, 0));
  const Eigen::Vector3d thrust_ned = q_ned * Eigen::Vector3d(0, 0, -1);
  EXPECT_GT(thrust_ned.y(), 0.15);
  EXPECT_NEAR(thrust_ned.x(), 0.0, 1e-12);
  EXPECT_LT(thrust_ned.z(), -0.9);
}

TEST(Px4Setpoint, ThrustIsNormalisedByTheHoverThrust) {
  ThrustMapping m;
  m.hover_thrust = 0.4;
  m.hover_thrust_n = 40.0;
  ASSERT_EQ(m.Validate(), "");
  EXPECT_NEAR(m.Normalise(40.0), 0.4, 1e-12);
  EXPECT_NEAR(m.Normalise(20.0), 0.2, 1e-12);
  EXPECT_EQ(m.Normalise(0.0), 0.0);
  EXPECT_EQ(m.Normalise(500.0), 1.0);   // clamped
  EXPECT_EQ(m.Normalise(-5.0), 0.0);
  EXPECT_NEAR(m.Newtons(0.4), 40.0, 1e-12);
  EXPECT_NEAR(m.Newtons(1.0), 100.0, 1e-12);
  m.hover_thrust = 0.99;
  EXPECT_NE(m.Validate(), "");
}

TEST(Px4Setpoint, CommandBecomesAPx4AttitudeSetpointAndBack) {
  ThrustMapping m;  // 0.5 at 35.304 N
  const AttitudeThrust c{0.1, -0.2, 0.3, 35.304};
  const AttitudeSetpoint s = ToAttitudeSetpoint(c, 1.0, m);
  EXPECT_NEAR(s.roll_body, 0.1, 1e-6);
  EXPECT_NEAR(s.pitch_body, 0.2, 1e-6);
  EXPECT_NEAR(s.yaw_body, YawEnuToNed(1.0), 1e-6);
  EXPECT_NEAR(s.yaw_sp_move_rate, -0.3, 1e-6);
  EXPECT_EQ(s.thrust_body[0], 0.0f);
  EXPECT_EQ(s.thrust_body[1], 0.0f);
  EXPECT_NEAR(s.thrust_body[2], -0.5, 1e-6);
  const Eigen::Quaterniond q_d = FromPx4Quaternion(s.q_d);
  EXPECT_NEAR(q_d.norm(), 1.0, 1e-6);
  const DecodedSetpoint d = FromAttitudeSetpoint(s, m);
  ASSERT_TRUE(d.valid);
  EXPECT_NEAR(d.roll_rad, 0.1, 1e-6);
  EXPECT_NEAR(d.pitch_rad, -0.2, 1e-6);
  EXPECT_NEAR(d.yaw_rad, 1.0, 1e-6);
  EXPECT_NEAR(d.yaw_rate_ff_radps, 0.3, 1e-6);
  EXPECT_NEAR(d.thrust_n, 35.304, 1e-4);
}

TEST(Px4Setpoint, BadSetpointsAreRejected) {
  ThrustMapping m;
  EXPECT_FALSE(IsValid(AttitudeThrust{std::nan(""), 0, 0, 30}));
  EXPECT_FALSE(IsValid(AttitudeThrust{0, 0, 0, -1}));
  EXPECT_FALSE(IsValid(AttitudeThrust{0, 2.0, 0, 30}));
  EXPECT_FALSE(IsValid(AttitudeThrust{0, 0, INFINITY, 30}));
  EXPECT_TRUE(IsValid(AttitudeThrust{0, 0, 0, 0}));
  AttitudeSetpoint s = ToAttitudeSetpoint({0, 0, 0, 30}, 0.0, m);
  ASSERT_TRUE(FromAttitudeSetpoint(s, m).valid);
  AttitudeSetpoint bad = s;
  bad.q_d[2] = std::nanf("");
  EXPECT_FALSE(FromAttitudeSetpoint(bad, m).valid);
  bad = s;
  bad.q_d = {2, 0, 0, 0};  // not a rotation
  EXPECT_FALSE(FromAttitudeSetpoint(bad, m).valid);
  bad = s;
  bad.thrust_body[2] = 0.3f;  // downwards
  EXPECT_FALSE(FromAttitudeSetpoint(bad, m).valid);
  bad = s;
  bad.yaw_sp_move_rate = INFINITY;
  EXPECT_FALSE(FromAttitudeSetpoint(bad, m).valid);
}

TEST(Px4Setpoint, YawReferenceIsTheFcuYawPropagatedByTheRate) {
  EXPECT_NEAR(YawReference(1.0, 0.0, 0.5), 1.0, 1e-12);
  EXPECT_NEAR(YawReference(1.0, 0.02, 0.5), 1.01, 1e-12);
  EXPECT_NEAR(YawReference(1.0, 5.0, 0.5), 1.05, 1e-12);   // stale: at most max_age_s (0.1 s)
  EXPECT_NEAR(YawReference(1.0, -1.0, 0.5), 1.0, 1e-12);   // from the future: not propagated
  EXPECT_NEAR(YawReference(3.1, 0.1, 1.0), 3.2 - 2 * M_PI, 1e-12);  // wrapped
}

}  // namespace
}  // namespace magpie::px4
