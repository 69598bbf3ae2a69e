#include "magpie/runtime/executor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "magpie/runtime/component.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie_msgs/msg/heartbeat.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {

std::vector<std::string> RunTimers() {
  SimClock clock;
  Executor executor(clock);
  std::vector<std::string> log;
  auto stamp = [&](const std::string& name) {
    return [&, name] { log.push_back(name + "@" + std::to_string(clock.NowNs() / 1000000)); };
  };
  executor.AddTimer(SToNs(0.10), stamp("a"));
  executor.AddTimer(SToNs(0.25), stamp("b"));
  executor.AddTimer(SToNs(0.10), stamp("c"));  // same period as a, created later: fires after a
  executor.SpinLockstep(clock, SToNs(0.5));
  EXPECT_EQ(clock.NowNs(), SToNs(0.5));
  return log;
}

TEST(Executor, LockstepFiresTimersInDeadlineThenCreationOrder) {
  const std::vector<std::string> expected = {"a@100", "c@100", "a@200", "c@200", "b@250",
                                             "a@300", "c@300", "a@400", "c@400", "a@500",
                                             "b@500", "c@500"};
  EXPECT_EQ(RunTimers(), expected);
}

TEST(Executor, LockstepIsDeterministic) { EXPECT_EQ(RunTimers(), RunTimers()); }

TEST(Executor, LockstepStopsWhenNoTimerIsLeftOrStopHolds) {
  SimClock clock;
  Executor executor(clock);
  int fired = 0;
  executor.AddTimer(SToNs(1.0), [&] { ++fired; });
  executor.SpinLockstep(clock, SToNs(100.0), [&] { return fired == 3; });
  EXPECT_EQ(fired, 3);
  EXPECT_EQ(clock.NowNs(), SToNs(3.0));

  SimClock clock2;
  Executor empty(clock2);
  EXPECT_EQ(empty.SpinLockstep(clock2, SToNs(10.0)), 1u);  // one pass, then nothing to wait for
  EXPECT_EQ(clock2.NowNs(), 0);
}

TEST(Executor, PacedLockstepFiresTheSameTimersAndHonoursStop) {
  // A high factor keeps the test short; what is checked is the order, not the wall time.
  SimClock clock;
  Executor executor(clock);
  std::vector<int64_t> fired;
  executor.AddTimer(SToNs(0.01), [&] { fired.push_back(clock.NowNs()); });
  executor.SpinLockstepPaced(clock, SToNs(0.05), 1000.0);
  EXPECT_EQ(fired, (std::vector<int64_t>{SToNs(0.01), SToNs(0.02), SToNs(0.03), SToNs(0.04),
                                         SToNs(0.05)}));
  executor.SpinLockstepPaced(clock, SToNs(1.0), 1000.0, [&] { return fired.size() == 7; });
  EXPECT_EQ(fired.size(), 7u);  // stopped at the instant the predicate held, not later
  EXPECT_EQ(clock.NowNs(), SToNs(0.07));
}

TEST(Executor, CancelledTimerNeverFiresAgain) {
  SimClock clock;
  Executor executor(clock);
  int fired = 0;
  auto t = executor.AddTimer(SToNs(0.1), [&] { ++fired; });
  executor.AddTimer(SToNs(0.25), [&] { executor.RemoveTimer(t); });
  executor.AddTimer(SToNs(1.0), [] {});
  executor.SpinLockstep(clock, SToNs(1.0));
  EXPECT_EQ(fired, 2);
}

TEST(SimClock, NeverGoesBackwards) {
  SimClock clock(SToNs(5.0));
  EXPECT_TRUE(clock.Set(SToNs(6.0)));
  EXPECT_FALSE(clock.Set(SToNs(5.5)));
  EXPECT_EQ(clock.NowNs(), SToNs(6.0));
}

// A chain timer -> topic A -> callback -> topic B -> callback must complete within one simulated
// instant, before the clock moves on.
class Relay : public Component {
 public:
  std::vector<int64_t> a_stamps, b_stamps;

 protected:
  CallbackReturn OnConfigure() override {
    pub_a_ = CreatePublisher<magpie_msgs::msg::Heartbeat>(AgentTopic("a"), "command");
    pub_b_ = CreatePublisher<magpie_msgs::msg::Heartbeat>(AgentTopic("b"), "command");
    sub_a_ = CreateSubscription<magpie_msgs::msg::Heartbeat>(
        AgentTopic("a"), "command", [this](const magpie_msgs::msg::Heartbeat& m) {
          a_stamps.push_back(NowNs());
          pub_b_->Publish(m);
        });
    sub_b_ = CreateSubscription<magpie_msgs::msg::Heartbeat>(
        AgentTopic("b"), "command",
        [this](const magpie_msgs::msg::Heartbeat&) { b_stamps.push_back(NowNs()); });
    timer_ = CreateTimer(0.01, [this] {
      magpie_msgs::msg::Heartbeat m;
      m.count(++count_);
      pub_a_->Publish(m);
    });
    return CallbackReturn::kSuccess;
  }

 private:
  std::shared_ptr<Publisher<magpie_msgs::msg::Heartbeat>> pub_a_, pub_b_;
  std::shared_ptr<Subscription<magpie_msgs::msg::Heartbeat>> sub_a_, sub_b_;
  std::shared_ptr<Timer> timer_;
  uint64_t count_ = 0;
};

TEST(Executor, LockstepRunsPublishChainsWithinTheSameInstant) {
  SimClock clock;
  Executor executor(clock);
  std::string error;
  auto ctx = Context::Create({"mav1", testing::UniqueDomain(1), testing::QosFile()}, executor,
                             &error);
  ASSERT_TRUE(ctx) << error;
  Relay relay;
  relay.Bind(*ctx, "relay");
  ASSERT_TRUE(relay.Configure(&error)) << error;
  ASSERT_TRUE(relay.Activate(&error)) << error;
  executor.SpinLockstep(clock, SToNs(1.0));
  ASSERT_EQ(relay.a_stamps.size(), 100u);
  ASSERT_EQ(relay.b_stamps.size(), 100u);
  for (size_t i = 0; i < 100; ++i) {
    EXPECT_EQ(relay.a_stamps[i], SToNs(0.01) * static_cast<int64_t>(i + 1));
    EXPECT_EQ(relay.b_stamps[i], relay.a_stamps[i]);
  }
  relay.Shutdown();
}

// Wall clock: samples published from a foreign thread (as a DDS receive thread delivers them)
// while the executor also fires a 1 ms timer. Every sample arrives, callbacks never overlap, and
// with inline dispatch some run on the delivering thread (the executor was parked).
struct InlineRun {
  std::atomic<int> received{0};
  std::atomic<int> overlaps{0};  // a callback started while another was running
  uint64_t inline_dispatches = 0;
  std::set<std::thread::id> callback_threads;
  std::thread::id executor_thread;  // the thread that ran Spin()
};

void RunForeignPublisher(bool inline_dispatch, int n, InlineRun& run) {
  WallClock clock;
  Executor executor(clock);
  executor.SetInlineDispatch(inline_dispatch);
  std::string error;
  // Through DDS, as from another container: samples handed over directly within one are queued
  // for the executor, never dispatched inline (intra_process off here).
  ContextOptions options{"mav1", testing::UniqueDomain(inline_dispatch ? 2 : 3), testing::QosFile()};
  options.intra_process = false;
  auto ctx = Context::Create(options, executor, &error);
  ASSERT_TRUE(ctx) << error;
  std::atomic<int> concurrent{0};
  auto enter = [&] {
    if (++concurrent > 1) ++run.overlaps;
    std::this_thread::yield();  // widen the window an overlap would need
  };
  Publisher<magpie_msgs::msg::Heartbeat> pub(*ctx, "rt/mav1/inline", "command", nullptr);
  Subscription<magpie_msgs::msg::Heartbeat> sub(
      *ctx, "rt/mav1/inline", "command", nullptr,
      [&](const magpie_msgs::msg::Heartbeat&, const MessageInfo&) {
        enter();
        run.callback_threads.insert(std::this_thread::get_id());
        if (++run.received == n) executor.Shutdown();
        --concurrent;
      });
  auto timer = executor.AddTimer(SToNs(0.001), [&] {
    enter();
    --concurrent;
  });
  std::atomic<bool> stop{false};
  std::thread producer([&] {
    for (int i = 0; i < n && !stop.load(); ++i) {
      magpie_msgs::msg::Heartbeat m;
      m.count(static_cast<uint64_t>(i));
      pub.Publish(m);
      // One sample in flight at a time (keep-last would drop what is not taken yet).
      while (run.received.load() <= i && !stop.load()) std::this_thread::yield();
    }
  });
  std::thread watchdog([&] {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!stop.load() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    executor.Shutdown();
  });
  run.executor_thread = std::this_thread::get_id();
  executor.Spin();
  stop.store(true);
  producer.join();
  watchdog.join();
  executor.RemoveTimer(timer);
  run.inline_dispatches = executor.inline_dispatches();
}

TEST(Executor, InlineDispatchSerialisesCallbacksAndLosesNothing) {
  const int n = 400;
  InlineRun on, off;
  RunForeignPublisher(true, n, on);
  EXPECT_EQ(on.received.load(), n);
  EXPECT_EQ(on.overlaps.load(), 0);
  EXPECT_GT(on.inline_dispatches, 0u);
  // Some callbacks ran on the delivering thread, not the executor's (whether any also ran on
  // the executor's depends on timing: when every sample finds it parked, none do).
  on.callback_threads.erase(on.executor_thread);
  EXPECT_GE(on.callback_threads.size(), 1u);
  RunForeignPublisher(false, n, off);
  EXPECT_EQ(off.received.load(), n);
  EXPECT_EQ(off.overlaps.load(), 0);
  EXPECT_EQ(off.inline_dispatches, 0u);
  EXPECT_EQ(off.callback_threads, std::set<std::thread::id>{off.executor_thread});
}

}  // namespace
}  // namespace magpie::runtime
