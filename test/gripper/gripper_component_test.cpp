// The gripper component in one process on the lockstep executor: a probe plays the mission
// (gripper_command) and the MCU (gripper/raw) and records gripper/pulse and gripper/state.
#include "magpie/runtime/domain.hpp"
#include "magpie/gripper/gripper_component.hpp"

#include <unistd.h>

#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"

namespace magpie::gripper {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;
namespace cmd = magpie_msgs::msg::GripperCommand_Constants;
namespace state = magpie_msgs::msg::GripperState_Constants;

// A DDS domain no other concurrently running test process holds (magpie/runtime/domain.hpp).
int UniqueDomain(int offset = 0) { return runtime::ReserveLocalDomain(offset); }
std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }

int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * runtime::kNsPerS + t.nanosec();
}

class Probe : public runtime::Component {
public:
  // Actions to send, by tick (10 ms ticks: tick k at k * 10 ms).
  std::map<int, uint8_t> commands;
  std::vector<std::pair<int64_t, uint8_t>> pulses;  // (receive time, action)
  std::vector<magpie_msgs::msg::GripperState> states;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperCommand>> command;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperState>> raw;
  bool with_timer = true;

protected:
  CallbackReturn OnConfigure() override {
    command =
        CreatePublisher<magpie_msgs::msg::GripperCommand>(AgentTopic("gripper_command"), "command");
    raw = CreatePublisher<magpie_msgs::msg::GripperState>(AgentTopic("gripper/raw"), "sensor");
    pulse_sub_ = CreateSubscription<magpie_msgs::msg::GripperCommand>(
        AgentTopic("gripper/pulse"), "command", [this](const magpie_msgs::msg::GripperCommand& m) {
          EXPECT_EQ(StampNs(m.header().stamp()), NowNs());
          pulses.emplace_back(NowNs(), m.action());
        });
    state_sub_ = CreateSubscription<magpie_msgs::msg::GripperState>(
        AgentTopic("gripper/state"), "sensor",
        [this](const magpie_msgs::msg::GripperState& m) { states.push_back(m); });
    if (with_timer) {
      timer_ = CreateTimer(0.01, [this] {
        ++tick_;
        auto it = commands.find(tick_);
        if (it == commands.end()) return;
        magpie_msgs::msg::GripperCommand c;
        c.action(it->second);
        command->Publish(c);
      });
    }
    return CallbackReturn::kSuccess;
  }

private:
  int tick_ = 0;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperCommand>> pulse_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperState>> state_sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

class GripperComponentTest : public ::testing::Test {
protected:
  void SetUp() override {
    std::string error;
    // The probes stand for publishers elsewhere (a driver process, the network): through DDS,
    // where the receive-side check runs (intra_process off; the direct path: test/runtime).
    runtime::ContextOptions options{"mav1", UniqueDomain(), QosFile()};
    options.intra_process = false;
    context_ = runtime::Context::Create(options, executor_, &error);
    ASSERT_TRUE(context_) << error;
  }
  void TearDown() override {
    probe_.Shutdown();
    gripper_.Shutdown();
  }
  void Start() {
    std::string error;
    gripper_.Bind(*context_, "gripper");
    ASSERT_TRUE(gripper_.Configure(&error)) << error;
    ASSERT_TRUE(gripper_.Activate(&error)) << error;
    probe_.Bind(*context_, "probe");
    ASSERT_TRUE(probe_.Configure(&error)) << error;
    ASSERT_TRUE(probe_.Activate(&error)) << error;
  }
  magpie_msgs::msg::GripperState Raw(uint8_t magnet, std::array<float, 4> hall) {
    magpie_msgs::msg::GripperState m;
    m.header().frame_id("mav1/gripper");
    m.magnet(magnet);
    m.hall(hall);
    m.contact(false);
    return m;
  }

  runtime::SimClock clock_;
  runtime::Executor executor_{clock_};
  std::unique_ptr<runtime::Context> context_;
  GripperComponent gripper_;
  Probe probe_;
};

TEST_F(GripperComponentTest, PulsesAreSpacedByTheMinimumIntervalAndDelayedNotLost) {
  // Magnetize at 0.10 s, then re-magnetize at 0.15 s and demagnetize at 0.16 s (too early:
  // delayed to 0.30 s and 0.50 s), then magnetize at 0.90 s (long after: at once).
  probe_.commands = {{10, cmd::ACTION_MAGNETIZE},
                     {15, cmd::ACTION_REMAGNETIZE},
                     {16, cmd::ACTION_DEMAGNETIZE},
                     {90, cmd::ACTION_MAGNETIZE},
                     {95, 9}};  // not an action: rejected
  Start();
  executor_.SpinLockstep(clock_, SToNs(1.2));
  const std::vector<std::pair<int64_t, uint8_t>> expected = {{SToNs(0.10), cmd::ACTION_MAGNETIZE},
                                                             {SToNs(0.30), cmd::ACTION_REMAGNETIZE},
                                                             {SToNs(0.50), cmd::ACTION_DEMAGNETIZE},
                                                             {SToNs(0.90), cmd::ACTION_MAGNETIZE}};
  EXPECT_EQ(probe_.pulses, expected);
  const GripperCounters c = gripper_.counters();
  EXPECT_EQ(c.commands, 5u);
  EXPECT_EQ(c.rejected_commands, 1u);
  EXPECT_EQ(c.pulses, 4u);
  EXPECT_EQ(c.delayed_pulses, 2u);
  EXPECT_EQ(c.dropped_pulses, 0u);
}

TEST_F(GripperComponentTest, StateCarriesContactInferredFromHallReadings) {
  probe_.with_timer = false;
  Start();
  auto send = [&](uint8_t magnet, std::array<float, 4> hall) {
    probe_.raw->Publish(Raw(magnet, hall));
    executor_.SpinSome();
  };
  send(state::MAGNET_OFF, {0.5f, 0.5f, 0.5f, 0.5f});
  send(state::MAGNET_SWITCHING_ON, {6.0f, 6.0f, 6.0f, 6.0f});
  send(state::MAGNET_ON, {12.0f, 12.0f, 12.0f, 12.0f});
  send(state::MAGNET_ON, {6.2f, 6.1f, 7.0f, 11.8f});            // disc under three sensors
  send(state::MAGNET_SWITCHING_OFF, {3.0f, 3.0f, 3.0f, 3.0f});  // holds the decision
  send(state::MAGNET_OFF, {0.8f, 0.5f, 0.5f, 0.5f});            // one sensor: not enough
  send(state::MAGNET_OFF, {NAN, 0.8f, 0.8f, 0.8f});             // rejected on receipt
  ASSERT_EQ(probe_.states.size(), 6u);
  const std::vector<std::pair<bool, int>> expected = {{false, 0}, {false, 0}, {false, 0},
                                                      {true, 3},  {true, 3},  {false, 1}};
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(probe_.states[i].contact(), expected[i].first) << i;
    EXPECT_EQ(probe_.states[i].hall_contacts(), expected[i].second) << i;
  }
  // The raw sample is passed through otherwise.
  EXPECT_EQ(probe_.states[3].magnet(), state::MAGNET_ON);
  EXPECT_FLOAT_EQ(probe_.states[3].hall()[2], 7.0f);
  EXPECT_EQ(probe_.states[3].header().frame_id(), "mav1/gripper");
  const GripperCounters c = gripper_.counters();
  // The NaN sample never reaches the component: the runtime's check on receipt drops and counts
  // it (guarded_type.hpp); the component's own non-finite rejection is the Hall filter's unit test.
  EXPECT_EQ(c.raw_samples, 6u);
  EXPECT_EQ(c.rejected_samples, 0u);
  EXPECT_EQ(c.states, 6u);
  ASSERT_EQ(context_->rejected().count("rt/mav1/gripper/raw"), 1u);
  EXPECT_EQ(context_->rejected().at("rt/mav1/gripper/raw").malformed, 1u);
  EXPECT_NE(context_->rejected().at("rt/mav1/gripper/raw").last_reason.find("is nan"), std::string::npos);
}

TEST_F(GripperComponentTest, BadHallParametersFailConfigure) {
  runtime::GivenValue zero;
  zero.scalar = "0";
  zero.origin = "test: hall_change_on_mT";
  std::string error;
  gripper_.Bind(*context_, "gripper", {{"hall_change_on_mT", zero}});
  EXPECT_FALSE(gripper_.Configure(&error));
  EXPECT_NE(error.find("hall_change_on_mT: 0"), std::string::npos) << error;
}

}  // namespace
}  // namespace magpie::gripper
