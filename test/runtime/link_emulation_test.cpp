// WiFi emulation: the decisions (LinkEmulator) and the runtime path (two participants in one
// process, lockstep on a simulated clock), with the configured fraction really dropped and counted.
#include "magpie/runtime/link_emulation.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "magpie/runtime/container.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/heartbeat.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {
using magpie_msgs::msg::Heartbeat;
constexpr int64_t kMs = 1000000;

LinkEmulationOptions Lossy(double loss, double latency_ms = 0.0) {
  LinkEmulationOptions o;
  o.loss = loss;
  o.latency_ms = latency_ms;
  o.seed = 7;
  return o;
}

TEST(LinkEmulator, BestEffortLosesTheConfiguredFractionAndCountsIt) {
  LinkEmulator link(Lossy(0.3), "mav1", "rt/swarm/agent_state", false, 0);
  const int n = 20000;
  int delivered = 0;
  for (int i = 0; i < n; ++i) delivered += link.OnSample(i * kMs, "mav2", 1, i).deliver ? 1 : 0;
  // Binomial(20000, 0.3): sigma = 65 samples; 5 sigma.
  EXPECT_NEAR(n - delivered, 0.3 * n, 5 * std::sqrt(n * 0.3 * 0.7));
  EXPECT_EQ(link.stats().samples, static_cast<uint64_t>(n));
  EXPECT_EQ(link.stats().lost, static_cast<uint64_t>(n - delivered));
}

TEST(LinkEmulator, OwnAgentsSamplesAreNeverTouched) {
  LinkEmulator link(Lossy(1.0, 100.0), "mav1", "rt/swarm/agent_state", false, 0);
  for (int i = 0; i < 100; ++i) {
    const auto v = link.OnSample(i * kMs, "mav1", 1, i);
    EXPECT_TRUE(v.deliver);
    EXPECT_EQ(v.due_ns, i * kMs);
  }
  EXPECT_EQ(link.stats().samples, 0u);
}

TEST(LinkEmulator, LatencyDelaysEverySampleThatGetsThrough) {
  LinkEmulator link(Lossy(0.0, 100.0), "mav1", "rt/swarm/agent_state", false, 0);
  const auto v = link.OnSample(5 * kMs, "mav2", 1, 1);
  EXPECT_TRUE(v.deliver);
  EXPECT_EQ(v.due_ns, 105 * kMs);
  EXPECT_EQ(link.stats().delayed, 1u);
}

TEST(LinkEmulator, ReliableTopicsRepeatLostAttemptsInOrderAndLoseNothing) {
  LinkEmulationOptions o = Lossy(0.5, 10.0);
  o.retry_ms = 100.0;
  LinkEmulator link(o, "mav1", "rt/mav2/mission_status", true, 0);
  int64_t last_due = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const auto v = link.OnSample(i * kMs, "mav2", 42, i);
    ASSERT_TRUE(v.deliver);
    ASSERT_GE(v.due_ns, last_due) << "one writer's samples stay in order";
    ASSERT_GE(v.due_ns, i * kMs + 10 * kMs);
    last_due = v.due_ns;
  }
  EXPECT_EQ(link.stats().lost, 0u);
  // Attempts until one gets through: geometric, mean 1 / (1 - p) = 2, so one retry per sample.
  EXPECT_NEAR(static_cast<double>(link.stats().retried) / n, 1.0, 0.1);
}

TEST(LinkEmulator, OutageDropsTrafficFromAndToTheAgentOnly) {
  LinkEmulationOptions o;
  o.outages = {{"mav2", 10.0, 20.0, 1.0}};
  const int64_t start = 1000 * kMs;  // outage times count from the container's start
  LinkEmulator at_mav1(o, "mav1", "rt/swarm/agent_state", false, start);
  LinkEmulator at_mav2(o, "mav2", "rt/swarm/agent_state", false, start);
  auto at = [start](double t_s) { return start + static_cast<int64_t>(t_s * 1e9); };
  EXPECT_TRUE(at_mav1.OnSample(at(9.9), "mav2", 1, 1).deliver);
  EXPECT_FALSE(at_mav1.OnSample(at(10.0), "mav2", 1, 2).deliver);   // from mav2
  EXPECT_FALSE(at_mav2.OnSample(at(15.0), "mav3", 1, 3).deliver);   // to mav2
  EXPECT_TRUE(at_mav1.OnSample(at(15.0), "mav3", 1, 4).deliver);    // between others
  EXPECT_TRUE(at_mav1.OnSample(at(20.0), "mav2", 1, 5).deliver);    // over
}

TEST(LinkEmulator, ReliableSampleInATotalOutageArrivesWhenItEnds) {
  LinkEmulationOptions o;
  o.outages = {{"mav2", 10.0, 20.0, 1.0}, {"mav2", 20.0, 25.0, 1.0}};
  o.latency_ms = 50.0;
  LinkEmulator link(o, "mav1", "rt/mav2/mission_status", true, 0);
  const auto v = link.OnSample(12 * 1000 * kMs, "mav2", 1, 1);
  EXPECT_TRUE(v.deliver);
  EXPECT_EQ(v.due_ns, 25050 * kMs);  // both outages, back to back, then the latency
}

TEST(LinkEmulator, SameSeedSameDecisionsOtherReaderOtherDraws) {
  auto run = [](const std::string& reader, uint64_t seed) {
    LinkEmulationOptions o = Lossy(0.3);
    o.seed = seed;
    LinkEmulator link(o, reader, "rt/swarm/agent_state", false, 0);
    std::string pattern;
    for (int i = 0; i < 200; ++i) {
      pattern += link.OnSample(i * kMs, "mav9", 1, i).deliver ? '1' : '0';
    }
    return pattern;
  };
  EXPECT_EQ(run("mav1", 3), run("mav1", 3));
  EXPECT_NE(run("mav1", 3), run("mav2", 3));
  EXPECT_NE(run("mav1", 3), run("mav1", 4));
}

TEST(LinkEmulator, ReadersOfOneAgentSeeTheSameFateOfASample) {
  // Two components of one container read the same team topic: one radio, one packet.
  LinkEmulator a(Lossy(0.5), "mav1", "rt/swarm/agent_state", false, 0);
  LinkEmulator b(Lossy(0.5), "mav1", "rt/swarm/agent_state", false, 0);
  for (int i = 0; i < 200; ++i) {
    ASSERT_EQ(a.OnSample(i * kMs, "mav2", 5, i).deliver, b.OnSample(i * kMs, "mav2", 5, i).deliver);
  }
  EXPECT_GT(a.stats().lost, 50u);
}

TEST(LinkEmulator, AppliesOnlyToMatchingTopicsAndWhenEnabled) {
  EXPECT_FALSE(LinkEmulator::Applies(LinkEmulationOptions{}, "rt/swarm/agent_state"));
  EXPECT_TRUE(LinkEmulator::Applies(Lossy(0.1), "rt/swarm/agent_state"));
  EXPECT_FALSE(LinkEmulator::Applies(Lossy(0.1), "rt/mav1/camera/image_raw"));
}

TEST(LinkEmulator, ValidationNamesTheKeyAndTheExpectedValue) {
  EXPECT_EQ(ValidateLinkEmulation(Lossy(0.3, 100)), "");
  EXPECT_NE(ValidateLinkEmulation(Lossy(1.5)).find("loss: expected a probability in [0, 1]"),
            std::string::npos);
  EXPECT_NE(ValidateLinkEmulation(Lossy(0.1, -1)).find("latency_ms"), std::string::npos);
  LinkEmulationOptions o;
  o.topics = "rt/(";
  EXPECT_NE(ValidateLinkEmulation(o).find("topics: expected a regular expression"),
            std::string::npos);
  o = LinkEmulationOptions{};
  o.outages = {{"mav2", 10.0, 5.0, 1.0}};
  EXPECT_NE(ValidateLinkEmulation(o).find("outages[0].end_s: expected a time after start_s"),
            std::string::npos);
}

TEST(LinkEmulation, ContainerConfigIsReadAndCheckedWithFileLineKey) {
  testing::TempDir dir;
  std::string error;
  ContainerConfig config;
  const std::string ok = dir.Write("ok.yaml",
                                   "agent_id: mav1\nqos_profiles: " + testing::QosFile() +
                                       "\nlink_emulation:\n  loss: 0.25\n  latency_ms: 80\n"
                                       "  seed: 9\n  outages:\n"
                                       "    - {agent: mav2, start_s: 5, end_s: 7}\n");
  ASSERT_TRUE(LoadContainerConfig(ok, &config, &error)) << error;
  EXPECT_DOUBLE_EQ(config.link_emulation.loss, 0.25);
  EXPECT_DOUBLE_EQ(config.link_emulation.latency_ms, 80.0);
  EXPECT_EQ(config.link_emulation.seed, 9u);
  ASSERT_EQ(config.link_emulation.outages.size(), 1u);
  EXPECT_EQ(config.link_emulation.outages[0].agent, "mav2");
  EXPECT_DOUBLE_EQ(config.link_emulation.outages[0].loss, 1.0);

  const std::string bad = dir.Write("bad.yaml", "agent_id: mav1\nqos_profiles: x.xml\n"
                                                "link_emulation:\n  loss: 1.2\n");
  EXPECT_FALSE(LoadContainerConfig(bad, &config, &error));
  EXPECT_EQ(error, bad + ":4: link_emulation.loss: expected a probability in [0, 1], got '1.2'");
  const std::string unknown = dir.Write("unknown.yaml", "agent_id: mav1\nqos_profiles: x.xml\n"
                                                        "link_emulation:\n  drop: 0.1\n");
  EXPECT_FALSE(LoadContainerConfig(unknown, &config, &error));
  EXPECT_NE(error.find(":4: link_emulation.drop: unknown key; expected one of loss"),
            std::string::npos)
      << error;
  const std::string order = dir.Write(
      "order.yaml", "agent_id: mav1\nqos_profiles: x.xml\nlink_emulation:\n  outages:\n"
                    "    - {agent: mav2, start_s: 5, end_s: 5}\n");
  EXPECT_FALSE(LoadContainerConfig(order, &config, &error));
  EXPECT_NE(error.find("link_emulation.outages[0].end_s: expected a time after start_s"),
            std::string::npos)
      << error;
}

// Two agents' participants in one process on one lockstep executor, as the in-process mission
// runs them: mav2's reader of a team topic takes samples through the emulation.
class TwoAgents : public ::testing::Test {
 protected:
  void Start(const LinkEmulationOptions& link) {
    std::string error;
    const int domain = testing::UniqueDomain(5);
    writer_ctx_ = Context::Create({"mav1", domain, testing::QosFile(), "magpie_participant_inprocess"},
                                  executor_, &error);
    ASSERT_TRUE(writer_ctx_) << error;
    ContextOptions reader_options{"mav2", domain, testing::QosFile(), "magpie_participant_inprocess"};
    reader_options.link = link;
    reader_ctx_ = Context::Create(reader_options, executor_, &error);
    ASSERT_TRUE(reader_ctx_) << error;
    pub_ = std::make_unique<Publisher<Heartbeat>>(*writer_ctx_, "rt/swarm/link_test", "sensor",
                                                  nullptr);
    sub_ = std::make_unique<Subscription<Heartbeat>>(
        *reader_ctx_, "rt/swarm/link_test", "sensor", nullptr,
        [this](const Heartbeat& h, const MessageInfo&) {
          received_.push_back({h.count(), clock_.NowNs()});
        });
    // Discovery (participants and endpoints) runs on DDS threads: wait for the match.
    // Both sides: a writer delivers only to readers it has matched itself.
    for (int i = 0; i < 500 && (sub_->matched_writers() == 0 || pub_->matched_readers() == 0 ||
                                reader_ctx_->ParticipantName(GuidPrefixOfWriter()).empty());
         ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_EQ(sub_->matched_writers(), 1);
    ASSERT_EQ(pub_->matched_readers(), 1);
  }
  eprosima::fastrtps::rtps::GuidPrefix_t GuidPrefixOfWriter() {
    return writer_ctx_->participant()->guid().guidPrefix;
  }
  // One sample every 10 ms of simulated time for `n` samples, then 1 s to let held ones arrive.
  void Publish(int n) {
    int sent = 0;
    executor_.AddTimer(10 * kMs, [this, &sent, n] {
      if (sent >= n) return;
      Heartbeat h;
      h.count(static_cast<uint64_t>(sent++));
      pub_->Publish(h);
    });
    executor_.SpinLockstep(clock_, (n + 100) * 10 * kMs);
  }
  SimClock clock_;
  Executor executor_{clock_};
  std::unique_ptr<Context> writer_ctx_, reader_ctx_;
  std::unique_ptr<Publisher<Heartbeat>> pub_;
  std::unique_ptr<Subscription<Heartbeat>> sub_;
  std::vector<std::pair<uint64_t, int64_t>> received_;  // (sequence, delivered at)
};

TEST_F(TwoAgents, TeamTopicLosesTheConfiguredFractionCountedInTheContext) {
  Start(Lossy(0.3));
  const int n = 2000;
  Publish(n);
  const LinkStats& s = reader_ctx_->link_stats();
  EXPECT_EQ(s.samples, static_cast<uint64_t>(n));
  EXPECT_EQ(s.lost + received_.size(), static_cast<uint64_t>(n)) << "every sample accounted for";
  EXPECT_NEAR(static_cast<double>(s.lost) / n, 0.3, 5 * std::sqrt(0.3 * 0.7 / n));
  EXPECT_EQ(sub_->received(), received_.size());
}

TEST_F(TwoAgents, LatencyDeliversOnTheSimulatedClockInOrder) {
  Start(Lossy(0.0, 100.0));
  Publish(50);
  ASSERT_EQ(received_.size(), 50u);
  for (size_t i = 0; i < received_.size(); ++i) {
    EXPECT_EQ(received_[i].first, i);
    // Sent at the timer's instant (10 ms x (i + 1)), delivered exactly 100 ms later.
    EXPECT_EQ(received_[i].second, static_cast<int64_t>(i + 1) * 10 * kMs + 100 * kMs);
  }
  EXPECT_EQ(reader_ctx_->link_stats().delayed, 50u);
}

TEST_F(TwoAgents, OffByDefaultNothingIsLookedAt) {
  Start(LinkEmulationOptions{});
  Publish(100);
  EXPECT_EQ(received_.size(), 100u);
  EXPECT_EQ(sub_->link(), nullptr);
  EXPECT_EQ(reader_ctx_->link_stats().samples, 0u);
}

}  // namespace
}  // namespace magpie::runtime
