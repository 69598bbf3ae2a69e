// The companion's offboard client on a fake clock: the arming/offboard sequence with the real
// command ids and params, ack timeout -> retry -> give up with a reason, rejections, heartbeat
// continuity, PX4 failsafes, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/offboard_client.hpp"
#include "magpie/px4/px4_defs.hpp"

namespace magpie::px4 {
namespace {

constexpr int64_t kMs = 1'000'000;

// Drives a client on a fake clock: stack commands at 100 Hz, Step at 50 Hz, odometry at 100 Hz,
// status from a scripted "PX4" (or none).
struct Harness {
  OffboardClientOptions options;
  ThrustMapping mapping;
  OffboardClient client{options, mapping};
  int64_t now = 0;
  double thrust_n = 10.0;  // below arm_thrust_fraction x hover
  bool stack_on = true;
  bool px4_on = true;
  StatusInput status{kArmingStateDisarmed, kNavStatePosctl, kNavStatePosctl, false, true};
  std::vector<CommandOutput> commands;  // every command sent, in order
  std::vector<int64_t> heartbeat_ns;
  int setpoints = 0;
  Eigen::Quaterniond fcu_q = AttitudeEnuFluToNedFrd(Eigen::Quaterniond::Identity());  // level, east

  explicit Harness(OffboardClientOptions o = {}) : options(o), client(o, mapping) {}

  // Runs for duration_s; `px4` (optional) reacts to each command at once.
  template <class Px4>
  void Run(double duration_s, Px4&& px4) {
    const int64_t end = now + static_cast<int64_t>(duration_s * 1e9);
    while (now < end) {
      now += 10 * kMs;
      client.OnOdometry(now, fcu_q);
      if (stack_on && client.OnStackCommand(now, {0.0, 0.0, 0.0, thrust_n})) ++setpoints;
      if (px4_on && now % (200 * kMs) == 0) client.OnStatus(now, status);
      if (now % (20 * kMs) == 0) {
        const OffboardClient::Output out = client.Step(now);
        if (out.heartbeat) heartbeat_ns.push_back(now);
        if (out.command) {
          commands.push_back(*out.command);
          px4(*out.command);
        }
      }
    }
  }
  void Run(double duration_s) {
    Run(duration_s, [](const CommandOutput&) {});
  }
  void Ack(const CommandOutput& c, uint8_t result) {
    client.OnAck(now, {c.command, result, 0, c.source_system, c.source_component});
  }
};

// A PX4 that accepts everything and shows it in its next status.
auto AcceptingPx4(Harness& h) {
  return [&h](const CommandOutput& c) {
    h.Ack(c, kResultAccepted);
    if (c.command == kCmdDoSetMode) h.status.nav_state = h.status.nav_state_user_intention = kNavStateOffboard;
    if (c.command == kCmdComponentArmDisarm) {
      h.status.arming_state = c.param1 > 0.5f ? kArmingStateArmed : kArmingStateDisarmed;
    }
  };
}

TEST(Px4OffboardClient, StreamsThenSwitchesToOffboardThenArmsWhenTheStackWantsThrust) {
  Harness h;
  h.Run(0.5, AcceptingPx4(h));
  EXPECT_EQ(h.client.phase(), ClientPhase::kStreaming);
  EXPECT_TRUE(h.commands.empty());  // not before stream_before_switch_s
  h.Run(1.0, AcceptingPx4(h));
  ASSERT_EQ(h.commands.size(), 1u);
  const CommandOutput& mode = h.commands[0];
  EXPECT_EQ(mode.command, 176u);       // VEHICLE_CMD_DO_SET_MODE
  EXPECT_EQ(mode.param1, 1.0f);        // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
  EXPECT_EQ(mode.param2, 6.0f);        // PX4_CUSTOM_MAIN_MODE_OFFBOARD
  EXPECT_EQ(mode.target_system, 1);
  EXPECT_EQ(mode.target_component, 1);
  EXPECT_TRUE(mode.from_external);
  EXPECT_EQ(mode.confirmation, 0);
  EXPECT_EQ(h.client.phase(), ClientPhase::kReady);  // offboard; the stack asks for 10 N only
  h.thrust_n = 40.0;
  h.Run(0.5, AcceptingPx4(h));
  ASSERT_EQ(h.commands.size(), 2u);
  EXPECT_EQ(h.commands[1].command, 400u);  // VEHICLE_CMD_COMPONENT_ARM_DISARM
  EXPECT_EQ(h.commands[1].param1, 1.0f);   // arm
  EXPECT_EQ(h.commands[1].param2, 0.0f);   // not forced
  h.Run(0.5, AcceptingPx4(h));
  EXPECT_EQ(h.client.phase(), ClientPhase::kOffboard);
  EXPECT_EQ(h.commands.size(), 2u);  // nothing more once there
  EXPECT_EQ(h.client.counters().acks_accepted, 2u);
  EXPECT_EQ(h.client.counters().retries, 0u);
  EXPECT_EQ(h.client.gave_up_reason(), "");
}

TEST(Px4OffboardClient, AckTimeoutRetriesThenGivesUpWithAReason) {
  Harness h;
  h.Run(3.0);  // a PX4 that publishes status but never acks
  ASSERT_EQ(h.client.phase(), ClientPhase::kGaveUp);
  ASSERT_EQ(h.commands.size(), 5u);  // max_attempts
  for (size_t k = 0; k < h.commands.size(); ++k) {
    EXPECT_EQ(h.commands[k].command, 176u);
    EXPECT_EQ(h.commands[k].confirmation, k) << "retransmissions count up";
  }
  EXPECT_EQ(h.client.counters().retries, 4u);
  EXPECT_EQ(h.client.gave_up_reason(), "offboard mode (DO_SET_MODE): no ack after 5 attempts");
  // Given up: nothing more is asked while the stack keeps going ...
  h.Run(2.0);
  EXPECT_EQ(h.commands.size(), 5u);
  // ... but heartbeats go on (PX4 may still be flying on them) ...
  EXPECT_GT(h.heartbeat_ns.back(), h.now - 200 * kMs);
  // ... and a new start of the stack is a new attempt.
  h.stack_on = false;
  h.Run(0.5);
  EXPECT_EQ(h.client.phase(), ClientPhase::kIdle);
  h.stack_on = true;
  h.Run(1.5, AcceptingPx4(h));
  EXPECT_EQ(h.commands.size(), 6u);
  EXPECT_EQ(h.client.phase(), ClientPhase::kReady);
}

TEST(Px4OffboardClient, ARejectedCommandIsRetriedAfterTheIntervalAndThenGivenUp) {
  Harness h;
  int rejections = 0;
  h.Run(4.0, [&](const CommandOutput& c) {
    ++rejections;
    h.Ack(c, kResultTemporarilyRejected);
  });
  EXPECT_EQ(rejections, 5);
  EXPECT_EQ(h.client.phase(), ClientPhase::kGaveUp);
  EXPECT_EQ(h.client.gave_up_reason(), "offboard mode (DO_SET_MODE): TEMPORARILY_REJECTED after 5 attempts");
  EXPECT_EQ(h.client.counters().acks_rejected, 5u);
  // Spaced by retry_interval_s, not by the ack timeout.
  ASSERT_EQ(h.commands.size(), 5u);
}

TEST(Px4OffboardClient, AnUnsupportedCommandGivesUpAtOnce) {
  Harness h;
  h.Run(2.0, [&](const CommandOutput& c) { h.Ack(c, kResultUnsupported); });
  EXPECT_EQ(h.commands.size(), 1u);
  EXPECT_EQ(h.client.phase(), ClientPhase::kGaveUp);
  EXPECT_EQ(h.client.gave_up_reason(), "offboard mode (DO_SET_MODE): UNSUPPORTED by the FCU");
}

TEST(Px4OffboardClient, AcceptedButNeverShownInTheStatusIsSentAgain) {
  Harness h;
  h.Run(8.0, [&](const CommandOutput& c) { h.Ack(c, kResultAccepted); });  // status never changes
  EXPECT_EQ(h.client.phase(), ClientPhase::kGaveUp);
  EXPECT_EQ(h.commands.size(), 5u);
  EXPECT_EQ(h.client.gave_up_reason(),
            "offboard mode (DO_SET_MODE): accepted but VehicleStatus never showed it after 5 attempts");
}

TEST(Px4OffboardClient, AcksForCommandsNotSentAreCountedAndIgnored) {
  Harness h;
  h.client.OnAck(0, {400, kResultAccepted, 0, 1, 1});  // nothing outstanding
  h.Run(1.1);  // the mode request goes out, unanswered so far
  ASSERT_EQ(h.commands.size(), 1u);
  h.client.OnAck(h.now, {400, kResultAccepted, 0, 1, 1});  // another command
  h.client.OnAck(h.now, {176, kResultAccepted, 0, 7, 1});  // for another system
  EXPECT_EQ(h.client.counters().acks_unexpected, 3u);
  EXPECT_EQ(h.client.counters().acks_accepted, 0u);
  EXPECT_EQ(h.client.phase(), ClientPhase::kSwitching);
}

TEST(Px4OffboardClient, HeartbeatIsContinuousWhileTheStackCommandsAndStopsWithIt) {
  Harness h;
  h.thrust_n = 40.0;
  h.Run(10.0, AcceptingPx4(h));
  ASSERT_GE(h.heartbeat_ns.size(), 99u);
  EXPECT_EQ(h.heartbeat_ns.front(), 20 * kMs);  // from the first Step on
  int64_t max_gap = 0;
  for (size_t k = 1; k < h.heartbeat_ns.size(); ++k) {
    max_gap = std::max(max_gap, h.heartbeat_ns[k] - h.heartbeat_ns[k - 1]);
  }
  EXPECT_LE(max_gap, 100 * kMs);  // 10 Hz, never below PX4's 2 Hz
  EXPECT_EQ(h.client.phase(), ClientPhase::kOffboard);
  EXPECT_EQ(h.setpoints, 1000);  // one setpoint per stack command
  // The stack stops: heartbeats stop within stack_timeout_s (PX4 then fails safe).
  const size_t before = h.heartbeat_ns.size();
  const int64_t stop_ns = h.now;
  h.stack_on = false;
  h.Run(2.0, AcceptingPx4(h));
  for (size_t k = before; k < h.heartbeat_ns.size(); ++k) {
    EXPECT_LE(h.heartbeat_ns[k] - stop_ns, 200 * kMs);
  }
  EXPECT_EQ(h.client.phase(), ClientPhase::kIdle);
}

TEST(Px4OffboardClient, Px4FailsafeIsReportedAndWaitedOutThenControlIsTakenBack) {
  Harness h;
  h.thrust_n = 40.0;
  h.Run(2.0, AcceptingPx4(h));
  ASSERT_EQ(h.client.phase(), ClientPhase::kOffboard);
  h.client.TakeEvents();
  // PX4 holds (e.g. its offboard signal was lost for a moment).
  h.status.failsafe = true;
  h.status.nav_state = kNavStateAutoLoiter;
  h.Run(2.0, AcceptingPx4(h));
  EXPECT_EQ(h.client.phase(), ClientPhase::kFcuFailsafe);
  EXPECT_TRUE(h.client.fcu_failsafe());
  EXPECT_EQ(h.client.counters().failsafes, 1u);
  EXPECT_EQ(h.commands.size(), 2u);  // nothing asked during the failsafe
  bool reported = false;
  for (const auto& e : h.client.TakeEvents()) {
    reported = reported || e == "PX4 failsafe: nav_state AUTO_LOITER, user intention OFFBOARD";
  }
  EXPECT_TRUE(reported);
  // It landed and disarmed; the failsafe clears, back in offboard (user intention): re-arm.
  h.status.failsafe = false;
  h.status.nav_state = kNavStateOffboard;
  h.status.arming_state = kArmingStateDisarmed;
  h.Run(1.0, AcceptingPx4(h));
  ASSERT_EQ(h.commands.size(), 3u);
  EXPECT_EQ(h.commands[2].command, 400u);
  EXPECT_EQ(h.client.phase(), ClientPhase::kOffboard);
  // A failsafe that leaves PX4 in Hold: the client asks for offboard again.
  h.status.nav_state = kNavStateAutoLoiter;
  h.Run(2.0, AcceptingPx4(h));
  ASSERT_EQ(h.commands.size(), 4u);
  EXPECT_EQ(h.commands[3].command, 176u);
  EXPECT_EQ(h.client.phase(), ClientPhase::kOffboard);
}

TEST(Px4OffboardClient, NoStatusMeansNoFcuAndNoCommands) {
  Harness h;
  h.px4_on = false;
  h.Run(3.0);
  EXPECT_EQ(h.client.phase(), ClientPhase::kNoFcu);
  EXPECT_TRUE(h.commands.empty());
  EXPECT_FALSE(h.heartbeat_ns.empty());  // the heartbeat announces the companion anyway
}

TEST(Px4OffboardClient, BadInputIsRejectedAndCounted) {
  Harness h;
  OffboardClient& c = h.client;
  EXPECT_FALSE(c.OnStackCommand(0, {0, 0, 0, 30}));  // no FCU attitude yet: no yaw reference
  c.OnOdometry(0, Eigen::Quaterniond(std::nan(""), 0, 0, 0));
  c.OnOdometry(0, Eigen::Quaterniond(2, 0, 0, 0));
  EXPECT_EQ(c.counters().odometry_rejected, 2u);
  c.OnOdometry(0, Eigen::Quaterniond::Identity());
  EXPECT_FALSE(c.OnStackCommand(10, {std::nan(""), 0, 0, 30}));
  EXPECT_FALSE(c.OnStackCommand(20, {0, 0, 0, -3}));
  EXPECT_FALSE(c.OnStackCommand(30, {0, 0, INFINITY, 3}));
  EXPECT_EQ(c.counters().stack_commands_rejected, 3u);
  EXPECT_TRUE(c.OnStackCommand(40, {0, 0, 0, 30}));
  c.OnStatus(50, {7, kNavStateOffboard, kNavStateOffboard, false, true});  // unknown arming state
  c.OnStatus(50, {kArmingStateArmed, 200, kNavStateOffboard, false, true});
  EXPECT_EQ(c.counters().status_rejected, 2u);
  EXPECT_EQ(c.counters().status_received, 0u);
}

TEST(Px4OffboardClient, TheSetpointYawIsTheFcuYawAndTheRateIsFeedForward) {
  Harness h;
  h.thrust_n = 40.0;
  // The FCU faces north (ENU yaw pi/2, NED yaw 0).
  h.fcu_q = AttitudeEnuFluToNedFrd(QuaternionFromEulerZyx(0, 0, M_PI_2));
  h.Run(2.0, AcceptingPx4(h));
  ASSERT_EQ(h.client.phase(), ClientPhase::kOffboard);
  // A command 20 ms after the last odometry: q_d's yaw is the FCU's, propagated by the
  // commanded 0.2 rad/s (counter-clockwise: NED yaw decreases); the rate is the feed-forward.
  h.client.OnOdometry(h.now, h.fcu_q);
  const std::optional<AttitudeSetpoint> s = h.client.OnStackCommand(h.now + 20 * kMs, {0.1, 0, 0.2, 40});
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->yaw_body, -0.2 * 0.02, 1e-6);
  EXPECT_NEAR(s->roll_body, 0.1, 1e-6);
  EXPECT_NEAR(s->yaw_sp_move_rate, -0.2f, 1e-6);
}

}  // namespace
}  // namespace magpie::px4

namespace magpie::px4 {
namespace {

// The link px4_bridge publishes as rt/<a>/fcu/status: unknown before any VehicleStatus,
// then what the newest says, and not connected once it is older than status_timeout_s.
TEST(Px4OffboardClient, TheLinkIsTheNewestStatusWhileItIsFresh) {
  OffboardClientOptions o;
  OffboardClient c(o, ThrustMapping());
  OffboardClient::Link l = c.link(0);
  EXPECT_FALSE(l.status_known);
  EXPECT_FALSE(l.connected);
  c.OnStatus(100 * kMs, {kArmingStateArmed, kNavStateOffboard, kNavStateOffboard, false, true});
  l = c.link(200 * kMs);
  EXPECT_TRUE(l.status_known && l.connected && l.armed && l.offboard && l.fcu_preflight_pass);
  EXPECT_FALSE(l.failsafe);
  c.OnStatus(300 * kMs, {kArmingStateArmed, kNavStateAutoLoiter, kNavStateOffboard, true, true});
  l = c.link(400 * kMs);
  EXPECT_TRUE(l.connected && l.failsafe);
  EXPECT_FALSE(l.offboard);
  EXPECT_EQ(l.nav_state, kNavStateAutoLoiter);
  EXPECT_TRUE(c.link(300 * kMs + static_cast<int64_t>(o.status_timeout_s * 1e9)).connected);
  EXPECT_FALSE(c.link(300 * kMs + static_cast<int64_t>(o.status_timeout_s * 1e9) + 1).connected);
}

}  // namespace
}  // namespace magpie::px4
