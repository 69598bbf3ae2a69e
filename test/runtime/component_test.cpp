#include "magpie/runtime/component.hpp"

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <gtest/gtest.h>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/heartbeat.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {
namespace dds = eprosima::fastdds::dds;
using magpie_msgs::msg::Heartbeat;

class Fixture : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ctx_ = Context::Create({"mav1", testing::UniqueDomain(2), testing::QosFile()}, executor_,
                           &error);
    ASSERT_TRUE(ctx_) << error;
  }
  SimClock clock_;
  Executor executor_{clock_};
  std::unique_ptr<Context> ctx_;
};

// A component whose callbacks' results a test chooses.
class Probe : public Component {
 public:
  CallbackReturn configure_result = CallbackReturn::kSuccess;
  CallbackReturn activate_result = CallbackReturn::kSuccess;
  bool throw_in_configure = false;
  int received = 0;
  int ticks = 0;
  std::shared_ptr<Publisher<Heartbeat>> pub;
  std::shared_ptr<Subscription<Heartbeat>> sub;
  std::shared_ptr<Timer> timer;

 protected:
  CallbackReturn OnConfigure() override {
    pub = CreatePublisher<Heartbeat>(AgentTopic("probe"), "command");
    sub = CreateSubscription<Heartbeat>(AgentTopic("probe"), "command",
                                        [this](const Heartbeat&) { ++received; });
    timer = CreateTimer(0.1, [this] { ++ticks; });
    if (throw_in_configure) DeclareParameter<double>("x", -1.0, {"", "m", 0.0, 1.0, {}});
    return configure_result;
  }
  CallbackReturn OnActivate() override { return activate_result; }
};

TEST_F(Fixture, CallbacksAndPublishersOnlyWorkWhileActive) {
  Probe p;
  p.Bind(*ctx_, "probe");
  ASSERT_TRUE(p.Configure());
  EXPECT_EQ(p.state(), LifecycleState::kInactive);
  EXPECT_FALSE(p.pub->Publish(Heartbeat()));  // inactive: dropped and counted
  EXPECT_EQ(p.pub->dropped(), 1u);
  executor_.SpinLockstep(clock_, SToNs(0.35));
  EXPECT_EQ(p.ticks, 0);
  ASSERT_TRUE(p.Activate());
  EXPECT_TRUE(p.pub->Publish(Heartbeat()));
  executor_.SpinLockstep(clock_, SToNs(0.75));
  EXPECT_EQ(p.received, 1);
  EXPECT_EQ(p.ticks, 4);  // 0.4, 0.5, 0.6, 0.7
  ASSERT_TRUE(p.Deactivate());
  EXPECT_FALSE(p.pub->Publish(Heartbeat()));
  executor_.SpinLockstep(clock_, SToNs(1.0));
  EXPECT_EQ(p.ticks, 4);
  ASSERT_TRUE(p.Cleanup());
  EXPECT_EQ(p.state(), LifecycleState::kUnconfigured);
  // Cleanup destroyed the entities even though the component still holds them.
  EXPECT_EQ(p.pub->writer(), nullptr);
  EXPECT_EQ(p.sub->reader(), nullptr);
}

TEST_F(Fixture, ConfigureFailureStaysUnconfiguredAndCanRetry) {
  Probe p;
  p.Bind(*ctx_, "probe");
  p.configure_result = CallbackReturn::kFailure;
  std::string error;
  EXPECT_FALSE(p.Configure(&error));
  EXPECT_EQ(p.state(), LifecycleState::kUnconfigured);
  EXPECT_EQ(p.pub->writer(), nullptr);
  EXPECT_NE(error.find("probe: configure"), std::string::npos) << error;
  p.configure_result = CallbackReturn::kSuccess;
  EXPECT_TRUE(p.Configure(&error)) << error;
  EXPECT_NE(p.pub->writer(), nullptr);
}

TEST_F(Fixture, ErrorOrExceptionFinalizes) {
  Probe p;
  p.Bind(*ctx_, "probe");
  p.throw_in_configure = true;  // a default out of its own range: ParameterError
  std::string error;
  EXPECT_FALSE(p.Configure(&error));
  EXPECT_EQ(p.state(), LifecycleState::kFinalized);
  EXPECT_NE(error.find("expected a number in [0, 1] m"), std::string::npos) << error;
  EXPECT_FALSE(p.Activate(&error));
  EXPECT_NE(error.find("not possible from state finalized"), std::string::npos) << error;

  Probe q;
  q.Bind(*ctx_, "q");
  q.activate_result = CallbackReturn::kError;
  ASSERT_TRUE(q.Configure());
  EXPECT_FALSE(q.Activate());
  EXPECT_EQ(q.state(), LifecycleState::kFinalized);
  EXPECT_EQ(q.pub->writer(), nullptr);
}

TEST_F(Fixture, TwoComponentsShareOneTopicOnOneParticipant) {
  Probe a, b;
  a.Bind(*ctx_, "a");
  b.Bind(*ctx_, "b");
  ASSERT_TRUE(a.Configure());
  ASSERT_TRUE(b.Configure());  // same topic rt/mav1/probe: looked up, not created twice
  ASSERT_TRUE(a.Activate());
  ASSERT_TRUE(b.Activate());
  a.pub->Publish(Heartbeat());
  executor_.SpinSome();
  EXPECT_EQ(a.received, 1);
  EXPECT_EQ(b.received, 1);
  a.Shutdown();
  // b still works after a released its reference to the topic.
  b.pub->Publish(Heartbeat());
  executor_.SpinSome();
  EXPECT_EQ(b.received, 2);
}

TEST_F(Fixture, TopicNamesAreValidatedAndTypedOnce) {
  EXPECT_THROW(PublisherBase(*ctx_, "no_prefix", new magpie_msgs::msg::HeartbeatPubSubType(), "sensor",
                             nullptr),
               std::runtime_error);
}

// Profiles from bringup/qos_profiles.xml are really applied to writers and readers.
class QosProbe : public Component {
 public:
  std::shared_ptr<Publisher<magpie_msgs::msg::AgentState>> w[4];
  std::shared_ptr<Subscription<magpie_msgs::msg::AgentState>> r[4];

 protected:
  CallbackReturn OnConfigure() override {
    const char* profiles[4] = {"sensor", "state", "command", "latched"};
    for (int i = 0; i < 4; ++i) {
      const std::string topic = AgentTopic(std::string("qos_") + profiles[i]);
      w[i] = CreatePublisher<magpie_msgs::msg::AgentState>(topic, profiles[i]);
      r[i] = CreateSubscription<magpie_msgs::msg::AgentState>(
          topic, profiles[i], [](const magpie_msgs::msg::AgentState&) {});
    }
    return CallbackReturn::kSuccess;
  }
};

TEST_F(Fixture, QosProfilesAreAppliedToWritersAndReaders) {
  QosProbe p;
  p.Bind(*ctx_, "qos");
  std::string error;
  ASSERT_TRUE(p.Configure(&error)) << error;
  const dds::DataWriterQos sensor = p.w[0]->writer()->get_qos();
  EXPECT_EQ(sensor.reliability().kind, dds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(sensor.durability().kind, dds::VOLATILE_DURABILITY_QOS);
  EXPECT_EQ(sensor.history().kind, dds::KEEP_LAST_HISTORY_QOS);
  EXPECT_EQ(sensor.history().depth, 1);

  const dds::DataWriterQos state = p.w[1]->writer()->get_qos();
  EXPECT_EQ(state.reliability().kind, dds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(state.history().depth, 1);
  EXPECT_EQ(state.deadline().period, eprosima::fastrtps::Duration_t(0, 500000000));
  EXPECT_EQ(state.lifespan().duration, eprosima::fastrtps::Duration_t(1, 0));
  EXPECT_EQ(state.liveliness().lease_duration, eprosima::fastrtps::Duration_t(2, 0));
  // Only a sample proves an agent alive; and no WLP timer (Fast DDS 2.9's in-process WLP
  // deadlock, bringup/qos_profiles.xml).
  EXPECT_EQ(state.liveliness().kind, dds::MANUAL_BY_TOPIC_LIVELINESS_QOS);
  const dds::DataReaderQos state_r = p.r[1]->reader()->get_qos();
  EXPECT_EQ(state_r.deadline().period, eprosima::fastrtps::Duration_t(0, 500000000));
  EXPECT_EQ(state_r.lifespan().duration, eprosima::fastrtps::Duration_t(1, 0));

  const dds::DataWriterQos command = p.w[2]->writer()->get_qos();
  EXPECT_EQ(command.reliability().kind, dds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(command.history().depth, 10);
  EXPECT_EQ(command.reliable_writer_qos().times.heartbeatPeriod,
            eprosima::fastrtps::Duration_t(0, 100000000));
  EXPECT_EQ(p.r[2]->reader()->get_qos().reliability().kind, dds::RELIABLE_RELIABILITY_QOS);

  const dds::DataWriterQos latched = p.w[3]->writer()->get_qos();
  EXPECT_EQ(latched.reliability().kind, dds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(latched.durability().kind, dds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(p.r[3]->reader()->get_qos().durability().kind, dds::TRANSIENT_LOCAL_DURABILITY_QOS);
}

TEST_F(Fixture, UnknownQosProfileIsAnErrorNamingIt) {
  class Bad : public Component {
    CallbackReturn OnConfigure() override {
      CreatePublisher<Heartbeat>(AgentTopic("x"), "turbo");
      return CallbackReturn::kSuccess;
    }
  } bad;
  bad.Bind(*ctx_, "bad");
  std::string error;
  EXPECT_FALSE(bad.Configure(&error));
  EXPECT_NE(error.find("no data_writer profile 'turbo'"), std::string::npos) << error;
}

}  // namespace
}  // namespace magpie::runtime
