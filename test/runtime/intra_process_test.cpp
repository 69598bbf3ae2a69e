// Intra-container delivery (entities.hpp): samples between a publisher and the subscriptions of
// its own context are handed over shared and read-only, without serialisation; DDS carries them
// only to readers elsewhere. Each case compares with the DDS path where the semantics must match.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/guid.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {
using magpie_msgs::msg::AgentState;
using sensor_msgs::msg::Image;

class IntraProcess : public ::testing::Test {
 protected:
  std::unique_ptr<Context> Make(const std::string& id, bool intra = true) {
    ContextOptions o{id, domain_, testing::QosFile()};
    o.intra_process = intra;
    std::string error;
    auto c = Context::Create(o, executor_, &error);
    EXPECT_TRUE(c) << error;
    return c;
  }
  // DDS discovery inside a process runs on its own threads: waits (bounded) until `done`.
  template <class F>
  bool Until(F done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!done()) {
      if (std::chrono::steady_clock::now() > end) return false;
      executor_.SpinSome();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    executor_.SpinSome();
    return true;
  }
  static AgentState State(const std::string& id, double x) {
    AgentState s;
    s.agent_id(id);
    s.position().x(x);
    return s;
  }
  int domain_ = testing::UniqueDomain(21);
  SimClock clock_;
  Executor executor_{clock_};
};

TEST_F(IntraProcess, ASampleIsSharedReadOnlyByEverySubscriptionAndNotCopiedWhenMoved) {
  auto ctx = Make("mav1");
  Publisher<Image> pub(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr);
  std::vector<const Image*> seen_a, seen_b;
  Subscription<Image> a(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr,
                        [&](const Image& m, const MessageInfo&) { seen_a.push_back(&m); });
  Subscription<Image> b(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr,
                        [&](const Image& m, const MessageInfo&) { seen_b.push_back(&m); });
  ASSERT_TRUE(Until([&] { return pub.matched_readers() == 2 && a.matched_writers() == 1 && b.matched_writers() == 1; }));
  auto image = std::make_unique<Image>();
  image->width(2048);
  image->height(1536);
  image->data().assign(2048u * 1536u * 3u, 7);
  const Image* published = image.get();
  EXPECT_TRUE(pub.Publish(std::move(image)));
  executor_.SpinSome();
  ASSERT_EQ(seen_a.size(), 1u);
  ASSERT_EQ(seen_b.size(), 1u);
  EXPECT_EQ(seen_a[0], published) << "moved: the subscriber sees the published object itself";
  EXPECT_EQ(seen_b[0], published) << "shared: both see one object";
  EXPECT_EQ(pub.intra_delivered(), 2u);
  EXPECT_EQ(pub.dds_skipped(), 1u) << "no reader outside the container: no DDS write";
  // Published by reference: one copy, shared by both.
  Image msg;
  msg.width(4);
  EXPECT_TRUE(pub.Publish(msg));
  executor_.SpinSome();
  ASSERT_EQ(seen_a.size(), 2u);
  ASSERT_EQ(seen_b.size(), 2u);
  EXPECT_NE(seen_a[1], &msg);
  EXPECT_EQ(seen_a[1], seen_b[1]);
  EXPECT_EQ(a.received(), 2u);
  EXPECT_EQ(a.intra_received(), 2u);
  // Nothing to send: refused and counted, nothing delivered.
  EXPECT_FALSE(pub.Publish(std::unique_ptr<Image>()));
  EXPECT_FALSE(pub.Publish(Publisher<Image>::Loaned()));
  executor_.SpinSome();
  EXPECT_EQ(pub.dropped(), 2u);
  EXPECT_EQ(a.received(), 2u);
}

TEST_F(IntraProcess, ALoanedSampleKeepsItsBufferFromOnePublicationToTheNext) {
  auto ctx = Make("mav1");
  Publisher<Image> pub(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr);
  std::vector<const uint8_t*> pixels;
  Subscription<Image> sub(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr,
                          [&](const Image& m, const MessageInfo&) { pixels.push_back(m.data().data()); });
  ASSERT_TRUE(Until([&] { return pub.matched_readers() == 1 && sub.matched_writers() == 1; }));
  for (int i = 0; i < 3; ++i) {
    auto loan = pub.Loan();
    loan->data().resize(640u * 480u);  // the first time allocates; later ones reuse
    loan->data()[0] = static_cast<uint8_t>(i);
    EXPECT_TRUE(pub.Publish(std::move(loan)));
    executor_.SpinSome();
  }
  ASSERT_EQ(pixels.size(), 3u);
  EXPECT_EQ(pixels[1], pixels[0]) << "the sample came back to the pool and was lent again";
  EXPECT_EQ(pixels[2], pixels[0]);
}

TEST_F(IntraProcess, LocalAndOutsideSubscribersEachGetEverySampleOnce) {
  auto ctx = Make("mav1");
  auto other = Make("ground");  // another participant: outside the container
  Publisher<AgentState> pub(*ctx, "rt/swarm/agent_state", "command", nullptr);
  std::vector<double> local, outside;
  Subscription<AgentState> mine(*ctx, "rt/swarm/agent_state", "command", nullptr,
                                [&](const AgentState& s, const MessageInfo&) { local.push_back(s.position().x()); });
  Subscription<AgentState> theirs(*other, "rt/swarm/agent_state", "command", nullptr,
                                  [&](const AgentState& s, const MessageInfo&) { outside.push_back(s.position().x()); });
  ASSERT_TRUE(Until([&] { return pub.matched_readers() == 2 && mine.matched_writers() == 1 && theirs.matched_writers() == 1; }));
  for (int i = 0; i < 20; ++i) {
    pub.Publish(State("mav1", i));
    executor_.SpinSome();
  }
  std::vector<double> expected;
  for (int i = 0; i < 20; ++i) expected.push_back(i);
  EXPECT_EQ(local, expected);
  EXPECT_EQ(outside, expected);
  EXPECT_EQ(mine.intra_received(), 20u);
  EXPECT_EQ(mine.dds_duplicates(), 20u) << "the DDS copies the outside reader needed were dropped here";
  EXPECT_EQ(pub.dds_skipped(), 0u);
}

TEST_F(IntraProcess, SamplesFromBothPathsArriveInPublicationOrder) {
  auto ctx = Make("mav1");
  auto other = Make("mav2");
  Publisher<AgentState> own(*ctx, "rt/swarm/agent_state", "command", nullptr);
  Publisher<AgentState> peer(*other, "rt/swarm/agent_state", "command", nullptr);
  std::vector<std::string> order;
  Subscription<AgentState> sub(*ctx, "rt/swarm/agent_state", "command", nullptr,
                               [&](const AgentState& s, const MessageInfo&) {
                                 order.push_back(s.agent_id() + ":" + std::to_string(static_cast<int>(s.position().x())));
                               });
  ASSERT_TRUE(Until([&] { return sub.matched_writers() == 2 && own.matched_readers() == 1 && peer.matched_readers() == 1; }));
  // Same-process DDS delivery is synchronous: both land before the executor takes anything.
  own.Publish(State("mav1", 1));
  peer.Publish(State("mav2", 2));
  own.Publish(State("mav1", 3));
  peer.Publish(State("mav2", 4));
  executor_.SpinSome();
  EXPECT_EQ(order, (std::vector<std::string>{"mav1:1", "mav2:2", "mav1:3", "mav2:4"}));
}

// Keep-last per instance: what waits untaken is bounded as the DDS reader's history bounds it.
TEST_F(IntraProcess, KeepLastDropsTheOldestPerInstanceAsTheDdsPathDoes) {
  std::vector<std::vector<std::string>> got(2);
  for (int intra = 0; intra < 2; ++intra) {
    auto ctx = Make(intra ? "mav1" : "mav1plain", intra == 1);
    const std::string topic = intra ? "rt/swarm/agent_state" : "rt/swarm/agent_state_plain";
    Publisher<AgentState> pub(*ctx, topic, "command", nullptr);  // keep last 10
    Subscription<AgentState> sub(*ctx, topic, "command", nullptr, [&](const AgentState& s, const MessageInfo&) {
      got[intra].push_back(s.agent_id() + ":" + std::to_string(static_cast<int>(s.position().x())));
    });
    ASSERT_TRUE(Until([&] { return pub.matched_readers() == 1 && sub.matched_writers() == 1; }));
    for (int i = 0; i < 15; ++i) pub.Publish(State("mav1", i));  // 15 of one instance
    for (int i = 0; i < 3; ++i) pub.Publish(State("mav2", i));   // 3 of another
    executor_.SpinSome();
    if (intra) {
      EXPECT_EQ(sub.intra_dropped(), 5u);
    }
  }
  EXPECT_EQ(got[1].size(), 13u);  // the last 10 of mav1, all 3 of mav2
  // The same samples kept; in publication order within an instance on both paths (Fast DDS takes
  // the instances of a keyed topic in key order, the direct path in arrival order).
  auto of = [](const std::vector<std::string>& v, const std::string& id) {
    std::vector<std::string> r;
    for (const auto& e : v) {
      if (e.rfind(id + ":", 0) == 0) r.push_back(e);
    }
    return r;
  };
  for (const char* id : {"mav1", "mav2"}) EXPECT_EQ(of(got[1], id), of(got[0], id)) << id;
  EXPECT_EQ(of(got[1], "mav1").front(), "mav1:5");
}

TEST_F(IntraProcess, ALateJoinerGetsTheLatchedSampleAndNothingTwice) {
  auto ctx = Make("mav1");
  Publisher<AgentState> pub(*ctx, "rt/mav1/mission_status_test", "latched", nullptr);
  pub.Publish(State("mav1", 1));  // before anyone listens: kept in the writer's DDS history
  std::vector<int> got;
  Subscription<AgentState> late(*ctx, "rt/mav1/mission_status_test", "latched", nullptr,
                                [&](const AgentState& s, const MessageInfo&) { got.push_back(static_cast<int>(s.position().x())); });
  ASSERT_TRUE(Until([&] { return !got.empty(); }));
  pub.Publish(State("mav1", 2));
  executor_.SpinSome();
  EXPECT_EQ(got, (std::vector<int>{1, 2}));
  EXPECT_EQ(late.intra_received(), 1u);
  EXPECT_EQ(late.dds_duplicates(), 1u);
}

// Someone polling the writer's matched status (the mission runner's wait for matching does)
// resets Fast DDS's count change under the listener: no subscription may be lost for it.
TEST_F(IntraProcess, MatchingPolledConcurrentlyLosesNoSubscription) {
  auto ctx = Make("mav1");
  auto other = Make("mav2");
  Publisher<AgentState> pub(*ctx, "rt/swarm/agent_state", "command", nullptr);
  std::atomic<bool> stop{false};
  std::thread poller([&] {
    while (!stop.load()) pub.matched_readers();
  });
  std::vector<int> got(8, 0);
  std::vector<std::unique_ptr<Subscription<AgentState>>> subs;
  for (size_t i = 0; i < got.size(); ++i) {
    subs.push_back(std::make_unique<Subscription<AgentState>>(
        i % 2 ? *other : *ctx, "rt/swarm/agent_state", "command", nullptr,
        [&got, i](const AgentState&, const MessageInfo&) { ++got[i]; }));
  }
  const bool matched = Until([&] {
    if (pub.matched_readers() != static_cast<int>(subs.size())) return false;
    for (const auto& s : subs) {
      if (s->matched_writers() != 1) return false;
    }
    return true;
  });
  stop.store(true);
  poller.join();
  ASSERT_TRUE(matched);
  pub.Publish(State("mav1", 1));
  executor_.SpinSome();
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], 1) << "subscription " << i;
}

// A publication tap gets the published object itself, for the topics it wants, only from a
// volatile writer, without being a DDS reader (no DDS write for it), and nothing once removed.
// TapReaches says which participants' publishers reach it.
TEST_F(IntraProcess, ATapGetsThePublishedObjectItselfAndMakesNoDdsWrite) {
  struct Tap final : PublicationTap {
    bool Wants(const std::string& topic, const std::string& writer_agent) override {
      asked.push_back(topic + " " + writer_agent);
      return topic != "rt/mav1/not_wanted";
    }
    void Take(const TapSample& s) override {
      taken.push_back(s.sample.get());
      topics.push_back(*s.topic);
      EXPECT_TRUE(s.type);
      EXPECT_NE(s.writer, nullptr);
    }
    std::vector<std::string> asked, topics;
    std::vector<const void*> taken;
  } tap;
  auto ctx = Make("mav1");
  auto other = Make("mav2");
  auto off = Make("mav3", /*intra=*/false);
  Publisher<Image> images(*ctx, "rt/mav1/camera/image_raw", "sensor", nullptr);
  Publisher<AgentState> unwanted(*ctx, "rt/mav1/not_wanted", "sensor", nullptr);
  Publisher<AgentState> latched(*ctx, "rt/mav1/latched_test", "latched", nullptr);
  Publisher<AgentState> elsewhere(*other, "rt/mav2/state_test", "sensor", nullptr);
  ctx->AddTap(&tap, /*groupable=*/false);
  auto image = std::make_unique<Image>();
  image->data().assign(1000, 3);
  const Image* published = image.get();
  EXPECT_TRUE(images.Publish(std::move(image)));
  EXPECT_TRUE(unwanted.Publish(State("mav1", 1.0)));
  EXPECT_TRUE(latched.Publish(State("mav1", 2.0)));
  EXPECT_TRUE(elsewhere.Publish(State("mav2", 3.0)));
  ASSERT_EQ(tap.taken.size(), 1u) << "the image only";
  EXPECT_EQ(tap.taken[0], published) << "no copy";
  EXPECT_EQ(tap.topics[0], "rt/mav1/camera/image_raw");
  EXPECT_EQ(images.dds_skipped(), 1u) << "a tap is not a DDS reader";
  EXPECT_EQ(std::count(tap.asked.begin(), tap.asked.end(), "rt/mav1/camera/image_raw mav1"), 1)
      << "asked once per route, with the writer's agent";
  std::string agent;
  auto prefix_of = [](Context& c) { return PrefixBytes(c.participant()->guid().guidPrefix); };
  EXPECT_TRUE(ctx->TapReaches(prefix_of(*ctx), false, &agent));
  EXPECT_EQ(agent, "mav1");
  EXPECT_FALSE(ctx->TapReaches(prefix_of(*other), true, &agent)) << "another container, no group";
  EXPECT_FALSE(ctx->TapReaches(prefix_of(*off), true, &agent));
  ctx->RemoveTap(&tap);
  EXPECT_TRUE(images.Publish(Image()));
  EXPECT_EQ(tap.taken.size(), 1u) << "removed: nothing more";
}

TEST_F(IntraProcess, OffEverySampleGoesThroughDds) {
  auto ctx = Make("mav1", false);
  Publisher<AgentState> pub(*ctx, "rt/swarm/agent_state", "command", nullptr);
  int got = 0;
  Subscription<AgentState> sub(*ctx, "rt/swarm/agent_state", "command", nullptr,
                               [&](const AgentState&, const MessageInfo&) { ++got; });
  ASSERT_TRUE(Until([&] { return pub.matched_readers() == 1 && sub.matched_writers() == 1; }));
  pub.Publish(State("mav1", 1));
  executor_.SpinSome();
  EXPECT_EQ(got, 1);
  EXPECT_EQ(pub.intra_delivered(), 0u);
  EXPECT_EQ(sub.intra_received(), 0u);
}

TEST_F(IntraProcess, TheWriterOfADirectSampleIsItsParticipant) {
  auto ctx = Make("mav1");
  Publisher<AgentState> pub(*ctx, "rt/swarm/agent_state", "command", nullptr);
  MessageInfo info;
  Subscription<AgentState> sub(*ctx, "rt/swarm/agent_state", "command", nullptr,
                               [&](const AgentState&, const MessageInfo& i) { info = i; });
  ASSERT_TRUE(Until([&] { return pub.matched_readers() == 1 && sub.matched_writers() == 1; }));
  pub.Publish(State("mav1", 1));
  executor_.SpinSome();
  ASSERT_EQ(sub.intra_received(), 1u);
  EXPECT_TRUE(ctx->SentBy(info, "mav1", "rt/swarm/agent_state"));
  const auto& prefix = ctx->participant()->guid().guidPrefix.value;
  for (int i = 0; i < 12; ++i) EXPECT_EQ(info.writer_prefix[i], prefix[i]) << i;
  EXPECT_GT(info.source_timestamp_ns, 0);
}

}  // namespace
}  // namespace magpie::runtime
