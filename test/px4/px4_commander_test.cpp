// The simulator's emulated PX4 commander (sim/bridge px4_commander.hpp), alone and in a closed
// loop with the companion's OffboardClient and the simulator's vehicle (no DDS): the arming and
// offboard sequence with PX4's acks, take-off and hover through NED/FRD setpoints, the
// offboard-loss failsafe when the heartbeat stops (hold, land, disarm, no crash), PX4's result
// codes, bad setpoints rejected, the land detector's disarm.
#include "magpie/sim/px4_commander.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/offboard_client.hpp"
#include "magpie/px4/px4_defs.hpp"
#include "magpie/sim/hover_controller.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::sim {
namespace {

constexpr int64_t kDtNs = 2'500'000;  // the world's 400 Hz
constexpr double kDt = 0.0025;

px4::ThrustMapping VehicleMapping(const MulticopterParams& p) {
  px4::ThrustMapping m;
  m.hover_thrust_n = p.mass_kg * 9.80665;
  m.hover_thrust = m.hover_thrust_n / (6.0 * p.rotor_max_thrust_n);
  return m;
}

// Companion (HoverController as the stack -> OffboardClient) <-> emulated PX4 <-> vehicle.
struct Loop {
  Multicopter vehicle{MulticopterParams(), MulticopterState{}};
  px4::ThrustMapping mapping = VehicleMapping(MulticopterParams());
  Px4Commander px4 = [this] {
    Px4CommanderOptions o;
    o.thrust = mapping;
    return Px4Commander(o);
  }();
  px4::OffboardClient client{px4::OffboardClientOptions(), mapping};
  HoverController stack;
  int64_t now_ns = 0;
  bool stack_alive = true;
  bool crashed = false;
  double touchdown_speed_mps = 0.0;
  Eigen::Vector3d ref{0, 0, 5};
  std::vector<Px4AckOut> acks;
  std::vector<uint8_t> nav_states;  // each status change

  void Run(double s) {
    for (int i = 0; i < static_cast<int>(std::lround(s / kDt)); ++i) {
      now_ns += kDtNs;
      const MulticopterState& st = vehicle.state();
      if (now_ns % 10'000'000 == 0) {  // 100 Hz: odometry and the stack's command
        client.OnOdometry(now_ns, px4::AttitudeEnuFluToNedFrd(st.q_WB));
        if (stack_alive) {
          // The stand-in stack's integrators wait for control (a real one starts on the ground).
          if (client.phase() != px4::ClientPhase::kOffboard) stack.Reset();
          const AttitudeThrustInput c = stack.Compute(st, vehicle.params().mass_kg, ref, 0.0, 0.01);
          if (auto sp = client.OnStackCommand(now_ns, {c.roll_rad, c.pitch_rad, c.yaw_rate_radps, c.thrust_n})) {
            px4.OnAttitudeSetpoint(now_ns, *sp);
          }
        }
      }
      if (now_ns % 20'000'000 == 0) {  // the client's 50 Hz step
        const px4::OffboardClient::Output out = client.Step(now_ns);
        if (out.heartbeat) px4.OnOffboardControlMode(now_ns, false, false, false, true, false, false, false);
        if (out.command) {
          const px4::CommandOutput& c = *out.command;
          Px4CommandIn in{c.command, c.param1, c.param2, c.param3, c.param4, c.param5, c.param6,
                          c.param7, c.target_system, c.target_component, c.source_system, c.source_component};
          if (auto ack = px4.OnCommand(now_ns, in, st)) {
            acks.push_back(*ack);
            client.OnAck(now_ns, {ack->command, ack->result, ack->result_param1, ack->target_system,
                                  ack->target_component});
          }
        }
      }
      AttitudeThrustInput u;
      px4.Step(now_ns, st, vehicle.params().mass_kg, 0.0, &u);
      const bool changed = px4.TakeStatusChanged();
      if (changed) nav_states.push_back(px4.status().nav_state);
      if (changed || now_ns % 200'000'000 == 0) {  // 5 Hz and on change
        const Px4StatusOut& status = px4.status();
        client.OnStatus(now_ns, {status.arming_state, status.nav_state, status.nav_state_user_intention,
                                 status.failsafe, status.pre_flight_checks_pass});
      }
      const bool airborne = !st.on_ground;
      const double vz = st.v_WB_W.z();
      vehicle.Step(kDt, u, Eigen::Vector3d::Zero(), 0.0);
      if (airborne && vehicle.state().on_ground) touchdown_speed_mps = -vz;
      crashed = crashed || vehicle.state().crashed;
    }
  }
};

TEST(Px4Commander, TheCompanionArmsSwitchesToOffboardAndFliesThroughNedSetpoints) {
  Loop l;
  l.Run(0.5);
  EXPECT_EQ(l.px4.status().arming_state, px4::kArmingStateDisarmed);
  EXPECT_TRUE(l.vehicle.state().on_ground);
  l.Run(29.5);  // the stand-in stack's PID integral settles slowly after the climb
  // Offboard first (DO_SET_MODE), then arm; each acked ACCEPTED, nothing retried.
  ASSERT_EQ(l.acks.size(), 2u);
  EXPECT_EQ(l.acks[0].command, px4::kCmdDoSetMode);
  EXPECT_EQ(l.acks[0].result, px4::kResultAccepted);
  EXPECT_EQ(l.acks[1].command, px4::kCmdComponentArmDisarm);
  EXPECT_EQ(l.acks[1].result, px4::kResultAccepted);
  EXPECT_EQ(l.acks[1].target_system, 1);  // the command's source
  EXPECT_EQ(l.client.phase(), px4::ClientPhase::kOffboard);
  EXPECT_EQ(l.px4.status().nav_state, px4::kNavStateOffboard);
  EXPECT_EQ(l.px4.status().arming_state, px4::kArmingStateArmed);
  EXPECT_GT(l.px4.status().takeoff_time_us, l.px4.status().armed_time_us);
  // Hovering at the reference: the thrust normalisation and the frames are right end to end.
  EXPECT_NEAR(l.vehicle.state().p_WB.z(), 5.0, 0.05);
  EXPECT_LT(l.vehicle.state().p_WB.head<2>().norm(), 0.05);
  EXPECT_NEAR(RollPitchYawOf(l.vehicle.state().q_WB).z(), 0.0, 0.05);
  EXPECT_EQ(l.px4.counters().setpoints_rejected, 0u);
  EXPECT_FALSE(l.crashed);
}

TEST(Px4Commander, TheHeartbeatStoppingMakesPx4HoldThenLandAndDisarm) {
  Loop l;
  l.ref = {2, -1, 8};
  l.Run(30.0);
  ASSERT_EQ(l.client.phase(), px4::ClientPhase::kOffboard);
  const Eigen::Vector3d stopped_at = l.vehicle.state().p_WB;
  l.stack_alive = false;  // the companion dies: no heartbeat, no setpoints
  l.Run(1.2);  // COM_OF_LOSS_T = 1 s
  EXPECT_EQ(l.px4.status().nav_state, px4::kNavStateAutoLoiter);
  EXPECT_TRUE(l.px4.status().failsafe);
  EXPECT_EQ(l.px4.status().nav_state_user_intention, px4::kNavStateOffboard);
  EXPECT_EQ(l.px4.counters().failsafes, 1u);
  l.Run(2.0);
  EXPECT_EQ(l.px4.status().nav_state, px4::kNavStateAutoLand);
  EXPECT_LT((l.vehicle.state().p_WB - stopped_at).norm(), 0.5);  // held where it was
  l.Run(15.0);
  EXPECT_TRUE(l.vehicle.state().on_ground);
  EXPECT_EQ(l.px4.status().arming_state, px4::kArmingStateDisarmed);
  EXPECT_EQ(l.px4.status().latest_disarming_reason, px4::kArmDisarmReasonAutoDisarmLand);
  EXPECT_FALSE(l.px4.status().failsafe);  // cleared once disarmed on the ground
  EXPECT_LT(l.touchdown_speed_mps, 1.2);
  EXPECT_LT((l.vehicle.state().p_WB.head<2>() - stopped_at.head<2>()).norm(), 1.0);
  EXPECT_FALSE(l.crashed);
  // The companion comes back: it arms again and flies (the stack may take off again).
  l.stack_alive = true;
  l.Run(25.0);
  EXPECT_EQ(l.px4.status().arming_state, px4::kArmingStateArmed);
  EXPECT_EQ(l.px4.status().nav_state, px4::kNavStateOffboard);
  EXPECT_NEAR(l.vehicle.state().p_WB.z(), 8.0, 0.1);
}

TEST(Px4Commander, CommandsGetPx4sResultCodes) {
  Px4CommanderOptions o;
  Px4Commander c(o);
  MulticopterState ground;
  ground.on_ground = true;
  MulticopterState air;
  air.p_WB.z() = 5.0;
  auto cmd = [](uint32_t id, float p1, float p2, uint8_t target = 1) {
    Px4CommandIn in;
    in.command = id;
    in.param1 = p1;
    in.param2 = p2;
    in.target_system = target;
    in.target_component = 1;
    in.source_system = 9;
    in.source_component = 190;
    return in;
  };
  // Offboard without the signal: temporarily rejected.
  auto a = c.OnCommand(0, cmd(px4::kCmdDoSetMode, 1, 6), ground);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->result, px4::kResultTemporarilyRejected);
  EXPECT_EQ(a->target_system, 9);
  EXPECT_EQ(a->target_component, 190);
  c.OnOffboardControlMode(1000, false, false, false, true, false, false, false);
  EXPECT_EQ(c.OnCommand(2000, cmd(px4::kCmdDoSetMode, 1, 6), ground)->result, px4::kResultAccepted);
  EXPECT_EQ(c.status().nav_state, px4::kNavStateOffboard);
  // Modes the emulation does not fly, unknown commands: unsupported.
  EXPECT_EQ(c.OnCommand(3000, cmd(px4::kCmdDoSetMode, 1, 3), ground)->result, px4::kResultUnsupported);
  EXPECT_EQ(c.OnCommand(3000, cmd(px4::kCmdNavLand, 0, 0), ground)->result, px4::kResultUnsupported);
  // Arming: param1 must be 0 or 1; non-finite params denied.
  EXPECT_EQ(c.OnCommand(4000, cmd(px4::kCmdComponentArmDisarm, 0.5f, 0), ground)->result, px4::kResultDenied);
  EXPECT_EQ(c.OnCommand(4000, cmd(px4::kCmdComponentArmDisarm, NAN, 0), ground)->result, px4::kResultDenied);
  EXPECT_EQ(c.OnCommand(5000, cmd(px4::kCmdComponentArmDisarm, 1, 0), ground)->result, px4::kResultAccepted);
  EXPECT_EQ(c.status().arming_state, px4::kArmingStateArmed);
  // Disarm in the air: rejected unless forced.
  EXPECT_EQ(c.OnCommand(6000, cmd(px4::kCmdComponentArmDisarm, 0, 0), air)->result,
            px4::kResultTemporarilyRejected);
  EXPECT_EQ(c.status().arming_state, px4::kArmingStateArmed);
  EXPECT_EQ(c.OnCommand(7000, cmd(px4::kCmdComponentArmDisarm, 0, px4::kArmForceMagic), air)->result,
            px4::kResultAccepted);
  EXPECT_EQ(c.status().arming_state, px4::kArmingStateDisarmed);
  // Another vehicle's command: no ack at all.
  EXPECT_FALSE(c.OnCommand(8000, cmd(px4::kCmdComponentArmDisarm, 1, 0, 2), ground));
  EXPECT_EQ(c.counters().commands_ignored, 1u);
  // Crashed: arming refused (pre-flight checks).
  MulticopterState wreck = ground;
  wreck.crashed = true;
  EXPECT_EQ(c.OnCommand(9000, cmd(px4::kCmdComponentArmDisarm, 1, 0), wreck)->result,
            px4::kResultTemporarilyRejected);
}

TEST(Px4Commander, BadSetpointsAreRejectedAndTheLastValidOneHeld) {
  Px4CommanderOptions o;
  o.thrust = VehicleMapping(MulticopterParams());
  Px4Commander c(o);
  MulticopterState ground;
  ground.on_ground = true;
  c.OnOffboardControlMode(0, false, false, false, true, false, false, false);
  Px4CommandIn mode{px4::kCmdDoSetMode, 1, 6, 0, 0, 0, 0, 0, 1, 1, 1, 1};
  Px4CommandIn arm{px4::kCmdComponentArmDisarm, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1};
  ASSERT_EQ(c.OnCommand(0, mode, ground)->result, px4::kResultAccepted);
  ASSERT_EQ(c.OnCommand(0, arm, ground)->result, px4::kResultAccepted);
  // A valid setpoint: 0.1 rad roll, -0.2 rad pitch (ENU), 40 N, facing east.
  const px4::AttitudeSetpoint good = px4::ToAttitudeSetpoint({0.1, -0.2, 0.0, 40.0}, 0.0, o.thrust);
  ASSERT_TRUE(c.OnAttitudeSetpoint(0, good));
  AttitudeThrustInput u;
  c.Step(kDtNs, ground, 3.6, 0.0, &u);
  EXPECT_NEAR(u.roll_rad, 0.1, 1e-5);
  EXPECT_NEAR(u.pitch_rad, -0.2, 1e-5);
  EXPECT_NEAR(u.thrust_n, 40.0, 1e-3);
  EXPECT_NEAR(u.yaw_rate_radps, 0.0, 1e-5);  // facing east, as the vehicle
  px4::AttitudeSetpoint bad = good;
  bad.q_d[0] = NAN;
  EXPECT_FALSE(c.OnAttitudeSetpoint(kDtNs, bad));
  bad = good;
  bad.thrust_body[2] = 0.5f;  // downward thrust
  EXPECT_FALSE(c.OnAttitudeSetpoint(kDtNs, bad));
  bad = px4::ToAttitudeSetpoint({0.0, 0.0, 0.0, 40.0}, 0.0, o.thrust);
  bad.q_d = {0.0f, 1.0f, 0.0f, 0.0f};  // upside down
  EXPECT_FALSE(c.OnAttitudeSetpoint(kDtNs, bad));
  EXPECT_EQ(c.counters().setpoints_rejected, 3u);
  c.Step(2 * kDtNs, ground, 3.6, 0.0, &u);
  EXPECT_NEAR(u.roll_rad, 0.1, 1e-5);  // still the valid one
  EXPECT_NEAR(u.thrust_n, 40.0, 1e-3);
}

TEST(Px4Commander, TheLandDetectorDisarmsAnIdleVehicleOnTheGround) {
  Px4Commander c;
  MulticopterState ground;
  ground.on_ground = true;
  c.OnOffboardControlMode(0, false, false, false, true, false, false, false);
  Px4CommandIn arm{px4::kCmdComponentArmDisarm, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1};
  ASSERT_EQ(c.OnCommand(0, arm, ground)->result, px4::kResultAccepted);
  AttitudeThrustInput u;
  int64_t t = 0;
  for (; t < 1'900'000'000; t += kDtNs) c.Step(t, ground, 3.6, 0.0, &u);
  EXPECT_EQ(c.status().arming_state, px4::kArmingStateArmed);
  for (; t < 2'100'000'000; t += kDtNs) c.Step(t, ground, 3.6, 0.0, &u);
  EXPECT_EQ(c.status().arming_state, px4::kArmingStateDisarmed);
  EXPECT_EQ(c.status().latest_disarming_reason, px4::kArmDisarmReasonAutoDisarmLand);
  EXPECT_EQ(c.counters().auto_disarms, 1u);
}

TEST(Px4Commander, AStreamAskingForAnotherSetpointKindIsNoOffboardSignal) {
  Px4Commander c;
  c.OnOffboardControlMode(0, true, false, false, false, false, false, false);  // position
  EXPECT_FALSE(c.offboard_available(1));
  EXPECT_EQ(c.counters().heartbeats_unsupported, 1u);
  c.OnOffboardControlMode(0, false, false, false, true, false, false, false);
  EXPECT_TRUE(c.offboard_available(1));
  EXPECT_FALSE(c.offboard_available(1'100'000'000));  // COM_OF_LOSS_T later
}

}  // namespace
}  // namespace magpie::sim
