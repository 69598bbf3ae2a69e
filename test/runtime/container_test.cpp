#include "magpie/runtime/container.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>

#include "magpie/runtime/examples/heartbeat_listener.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/plugin.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {
namespace dds = eprosima::fastdds::dds;
using testing::TempDir;

std::string Config(int domain, const std::string& components, const std::string& extra = "") {
  return "agent_id: mav1\ndomain_id: " + std::to_string(domain) + "\nqos_profiles: " +
         testing::QosFile() + "\nplugin_path: [" + testing::BinaryDir() + "/lib]\n" + extra +
         "components:\n" + components;
}

std::string LoadError(const TempDir& dir, const std::string& text) {
  const std::string path = dir.Write("bad.yaml", text);
  ContainerConfig config;
  std::string error;
  EXPECT_FALSE(LoadContainerConfig(path, &config, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
  return error;
}

TEST(ContainerConfig, IncludeMergesAndOverrides) {
  TempDir dir;
  dir.Write("common.yaml",
            "domain_id: 7\nqos_profiles: q.xml\ncomponents:\n  talker:\n    plugin: p\n"
            "    parameters: {rate_hz: 5, topic: hb}\n  other:\n    plugin: o\n");
  const std::string path = dir.Write(
      "mav2.yaml",
      "include: common.yaml\nagent_id: mav2\ncomponents:\n  talker:\n    parameters: {rate_hz: 9}\n"
      "  other:\n    enabled: false\n");
  ContainerConfig c;
  std::string error;
  ASSERT_TRUE(LoadContainerConfig(path, &c, &error)) << error;
  EXPECT_EQ(c.agent_id, "mav2");
  EXPECT_EQ(c.domain_id, 7);
  EXPECT_EQ(c.qos_profiles, dir.path() + "/q.xml");  // relative to the file that says it
  ASSERT_EQ(c.components.size(), 2u);
  EXPECT_EQ(c.components[0].plugin, "p");
  EXPECT_EQ(c.components[0].parameters.at("rate_hz").scalar, "9");
  EXPECT_EQ(c.components[0].parameters.at("topic").scalar, "hb");
  EXPECT_NE(c.components[0].parameters.at("rate_hz").origin.find("mav2.yaml"), std::string::npos);
  EXPECT_FALSE(c.components[1].enabled);
}

TEST(ContainerConfig, EachMistakeNamesFileKeyAndExpectation) {
  TempDir dir;
  EXPECT_NE(LoadError(dir, "agent_id: [oops\n").find("malformed YAML"), std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: mav1\nqos_profiles: q\nspeed: 3\n").find("speed: unknown key"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "qos_profiles: q\n").find("agent_id: expected an agent id"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: 1mav\nqos_profiles: q\n").find("agent_id: expected an id"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\ndomain_id: 300\n")
                .find("domain_id: expected an integer in [0, 232], got '300'"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\nagent_id: n\n")
                .find(":3: agent_id: duplicate key; expected each key once"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\ncomponents:\n  t:\n    plugin: x\n"
                           "    parameters:\n      rate_hz: 1\n      rate_hz: 2\n")
                .find(":8: components.t.parameters.rate_hz: duplicate key"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\nclock: sundial\n")
                .find("clock: expected wall or sim"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\nintra_process: maybe\n")
                .find("intra_process: expected true or false, got 'maybe'"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\ncomponents:\n  t:\n    plugn: x\n")
                .find("components.t.plugn: unknown key"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\ncomponents:\n  t:\n    parameters: {}\n")
                .find("components.t.plugin: expected a plugin library name"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "agent_id: m\nqos_profiles: q\ncomponents:\n  t:\n    plugin: x\n"
                           "    parameters: {a: {b: 1}}\n")
                .find("components.t.parameters.a: expected a scalar or a list"),
            std::string::npos);
  EXPECT_NE(LoadError(dir, "include: bad.yaml\nagent_id: m\n").find("cycle"), std::string::npos);
}

TEST(Plugin, LoadsDescriptorThroughDlopen) {
  std::string error;
  const ComponentDescriptor* d =
      LoadComponentPlugin(testing::PluginPath("magpie_example_talker"), &error);
  ASSERT_NE(d, nullptr) << error;
  EXPECT_EQ(d->abi_version, kComponentAbiVersion);
  EXPECT_STREQ(d->class_name, "magpie::runtime::examples::HeartbeatTalker");
  Component* c = d->create();
  ASSERT_NE(c, nullptr);
  d->destroy(c);
}

TEST(Plugin, RefusesMissingFilesAndLibrariesWithoutDescriptor) {
  std::string error;
  EXPECT_EQ(LoadComponentPlugin("/nonexistent/libx.so", &error), nullptr);
  EXPECT_NE(error.find("/nonexistent/libx.so: plugin file not found"), std::string::npos) << error;
  const std::string msgs = testing::BinaryDir() + "/lib/libmagpie_msgs.so";
  EXPECT_EQ(LoadComponentPlugin(msgs, &error), nullptr);
  EXPECT_NE(error.find("expected a magpie component plugin exporting magpie_component_descriptor"),
            std::string::npos)
      << error;
}

// A container with a 20 Hz talker and a listener, on a simulated clock.
struct TalkerListener {
  TempDir dir;
  SimClock clock;
  Executor executor{clock};
  std::unique_ptr<Container> container;
  examples::HeartbeatListener* listener = nullptr;

  explicit TalkerListener(int domain_offset) {
    const std::string path =
        dir.Write("c.yaml", Config(testing::UniqueDomain(domain_offset),
                                   "  talker:\n    plugin: magpie_example_talker\n"
                                   "    parameters: {rate_hz: 20}\n"
                                   "  listener:\n    plugin: magpie_example_listener\n"));
    ContainerConfig config;
    std::string error;
    EXPECT_TRUE(LoadContainerConfig(path, &config, &error)) << error;
    container = Container::Create(config, executor, &error);
    EXPECT_TRUE(container) << error;
    if (container) {
      listener = dynamic_cast<examples::HeartbeatListener*>(container->component("listener"));
    }
  }
};

TEST(Container, TwoComponentsExchangeATopicInProcess) {
  TalkerListener t(3);
  ASSERT_TRUE(t.container);
  ASSERT_EQ(t.container->size(), 2u);
  ASSERT_NE(t.listener, nullptr);
  t.executor.SpinLockstep(t.clock, SToNs(2.0));
  EXPECT_EQ(t.listener->received(), 40u);  // 20 Hz for 2 s of simulated time, none lost
  t.container->Shutdown();
}

// Pause is a frozen process: no callbacks, nothing received; Resume carries on with the state
// kept (the listener's count continues).
TEST(Container, PauseStopsEveryCallbackAndResumeCarriesOn) {
  TalkerListener t(4);
  ASSERT_TRUE(t.container);
  ASSERT_NE(t.listener, nullptr);
  std::string error;
  t.executor.SpinLockstep(t.clock, SToNs(1.0));
  EXPECT_EQ(t.listener->received(), 20u);
  ASSERT_TRUE(t.container->Pause(&error)) << error;
  t.executor.SpinLockstep(t.clock, SToNs(3.0));
  EXPECT_EQ(t.listener->received(), 20u);
  ASSERT_TRUE(t.container->Resume(&error)) << error;
  t.executor.SpinLockstep(t.clock, SToNs(4.0));
  EXPECT_EQ(t.listener->received(), 40u);
  t.container->Shutdown();
}

TEST(Container, UnknownOrWrongTypedParameterFailsStartUp) {
  TempDir dir;
  ContainerConfig config;
  std::string error;
  SimClock clock;
  Executor executor(clock);
  ASSERT_TRUE(LoadContainerConfig(
      dir.Write("u.yaml", Config(testing::UniqueDomain(4),
                                 "  talker:\n    plugin: magpie_example_talker\n"
                                 "    parameters: {rate_hz: 20, colour: red}\n")),
      &config, &error));
  EXPECT_FALSE(Container::Create(config, executor, &error));
  EXPECT_NE(error.find("components.talker.parameters.colour: unknown parameter"),
            std::string::npos)
      << error;
  ASSERT_TRUE(LoadContainerConfig(
      dir.Write("w.yaml", Config(testing::UniqueDomain(4),
                                 "  talker:\n    plugin: magpie_example_talker\n"
                                 "    parameters: {rate_hz: fast}\n")),
      &config, &error));
  EXPECT_FALSE(Container::Create(config, executor, &error));
  EXPECT_NE(error.find("components.talker.parameters.rate_hz: expected a number"),
            std::string::npos)
      << error;
  ASSERT_TRUE(LoadContainerConfig(
      dir.Write("m.yaml", Config(testing::UniqueDomain(4), "  talker:\n    plugin: magpie_nope\n")),
      &config, &error));
  EXPECT_FALSE(Container::Create(config, executor, &error));
  EXPECT_NE(error.find("components.talker.plugin: libmagpie_nope.so not found"),
            std::string::npos)
      << error;
}

// What an unmodified ROS 2 node's participant sees through discovery.
class DiscoveryRecorder : public dds::DomainParticipantListener {
 public:
  void on_publisher_discovery(dds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex_);
    seen_.insert(std::string(info.info.topicName().c_str()) + " | " +
                 info.info.typeName().c_str());
    cv_.notify_all();
  }
  bool WaitFor(const std::string& entry) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(20), [&] { return seen_.count(entry) > 0; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::set<std::string> seen_;
};

TEST(Container, TopicsAndTypesCarryRos2Names) {
  TempDir dir;
  const int domain = testing::UniqueDomain(5);
  ContainerConfig config;
  std::string error;
  ASSERT_TRUE(LoadContainerConfig(
      dir.Write("c.yaml", Config(domain, "  talker:\n    plugin: magpie_example_talker\n")),
      &config, &error));
  WallClock clock;
  Executor executor(clock);
  auto container = Container::Create(config, executor, &error);
  ASSERT_TRUE(container) << error;

  DiscoveryRecorder recorder;
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipant* observer =
      factory->create_participant(domain, dds::PARTICIPANT_QOS_DEFAULT, &recorder);
  ASSERT_NE(observer, nullptr);
  EXPECT_TRUE(recorder.WaitFor("rt/mav1/heartbeat | magpie_msgs::msg::dds_::Heartbeat_"));
  factory->delete_participant(observer);
  container->Shutdown();

  // The generated type supports register ROS 2's names for standard and magpie types.
  EXPECT_EQ(nav_msgs::msg::OdometryPubSubType().getName(), std::string("nav_msgs::msg::dds_::Odometry_"));
  EXPECT_EQ(magpie_msgs::msg::AgentStatePubSubType().getName(),
            std::string("magpie_msgs::msg::dds_::AgentState_"));
  EXPECT_TRUE(magpie_msgs::msg::AgentStatePubSubType().m_isGetKeyDefined);  // keyed by agent_id
}

}  // namespace
}  // namespace magpie::runtime

namespace magpie::runtime {
namespace {
TEST(ContainerConfig, FileParametersResolveRelativeToTheirYaml) {
  testing::TempDir dir;
  const std::string path = dir.Write(
      "c.yaml", "agent_id: m\nqos_profiles: q.xml\ncomponents:\n  t:\n    plugin: p\n"
                "    parameters: {colors_file: config/colors.yaml, abs_file: /etc/x, name: a/b}\n");
  ContainerConfig c;
  std::string error;
  ASSERT_TRUE(LoadContainerConfig(path, &c, &error)) << error;
  EXPECT_EQ(c.components[0].parameters.at("colors_file").scalar, dir.path() + "/config/colors.yaml");
  EXPECT_EQ(c.components[0].parameters.at("abs_file").scalar, "/etc/x");
  EXPECT_EQ(c.components[0].parameters.at("name").scalar, "a/b");
}
}  // namespace
}  // namespace magpie::runtime
