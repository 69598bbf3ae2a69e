#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "magpie/position_control/agent_filter.hpp"

namespace magpie::control {
namespace {

constexpr int64_t kMs = 1000000;

AgentObstacle Agent(uint32_t id, int64_t stamp_ns, const Eigen::Vector3d& p,
                    const Eigen::Vector3d& v = Eigen::Vector3d::Zero()) {
  AgentObstacle a;
  a.id = id;
  a.stamp_ns = stamp_ns;
  a.p_W = p;
  a.v_W = v;
  return a;
}

TEST(AgentFilter, AcceptsValidAndExpiresAfterLifespan) {
  AgentFilterOptions o;
  o.lifespan_s = 0.5;
  AgentFilter f(o);
  EXPECT_TRUE(f.Offer(Agent(2, 1000 * kMs, {1, 2, 3}), 1010 * kMs));
  std::vector<AgentObstacle> out;
  f.Valid(1200 * kMs, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 2u);
  f.Valid(1600 * kMs, &out);  // 0.6 s old
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.counters().stale, 1u);
}

TEST(AgentFilter, DropsStaleFutureAndOutOfOrder) {
  AgentFilter f(AgentFilterOptions{});
  EXPECT_FALSE(f.Offer(Agent(2, 0, {0, 0, 1}), 600 * kMs));         // 0.6 s old
  EXPECT_FALSE(f.Offer(Agent(2, 900 * kMs, {0, 0, 1}), 600 * kMs));  // 0.3 s in the future
  EXPECT_EQ(f.counters().stale, 2u);
  EXPECT_TRUE(f.Offer(Agent(2, 600 * kMs, {0, 0, 1}), 600 * kMs));
  EXPECT_FALSE(f.Offer(Agent(2, 550 * kMs, {0, 0, 1}), 610 * kMs));  // older than the last
  EXPECT_FALSE(f.Offer(Agent(2, 600 * kMs, {0, 0, 1}), 610 * kMs));  // duplicate
  EXPECT_EQ(f.counters().stale, 4u);
}

TEST(AgentFilter, DropsNonFiniteAndImplausible) {
  AgentFilter f(AgentFilterOptions{});
  EXPECT_FALSE(f.Offer(Agent(2, 0, {NAN, 0, 1}), 0));
  EXPECT_FALSE(f.Offer(Agent(2, 0, {0, 0, 1}, {0, INFINITY, 0}), 0));
  EXPECT_FALSE(f.Offer(Agent(2, 0, {0, 0, 1}, {40, 0, 0}), 0));  // 40 m/s > 15 m/s
  EXPECT_FALSE(f.Offer(Agent(2, 0, {1e6, 0, 1}), 0));            // 1000 km away
  EXPECT_EQ(f.counters().invalid, 4u);
  std::vector<AgentObstacle> out;
  f.Valid(0, &out);
  EXPECT_TRUE(out.empty());
}

TEST(AgentFilter, DropsSingleJumpButAcceptsConfirmedRelocalisation) {
  AgentFilterOptions o;
  o.jump_confirm_samples = 3;
  AgentFilter f(o);
  int64_t t = 0;
  EXPECT_TRUE(f.Offer(Agent(3, t, {0, 0, 2}), t));
  t += 50 * kMs;
  EXPECT_FALSE(f.Offer(Agent(3, t, {30, 0, 2}), t));  // 30 m in 50 ms
  t += 50 * kMs;
  EXPECT_TRUE(f.Offer(Agent(3, t, {0.05, 0, 2}), t));  // back to normal: accepted
  EXPECT_EQ(f.counters().jump, 1u);
  // A persistent jump (real re-localisation) is accepted on the third consistent sample.
  for (int i = 0; i < 3; ++i) {
    t += 50 * kMs;
    const bool accepted = f.Offer(Agent(3, t, {20.0 + 0.01 * i, 0, 2}), t);
    EXPECT_EQ(accepted, i == 2) << i;
  }
  std::vector<AgentObstacle> out;
  f.Valid(t, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].p_W.x(), 20.02, 1e-9);
  EXPECT_EQ(f.counters().jump, 3u);
}

TEST(AgentFilterOptions, ValidateNamesField) {
  AgentFilterOptions o;
  EXPECT_TRUE(o.IsValid());
  o.lifespan_s = 0.0;
  EXPECT_NE(o.Validate().find("lifespan_s"), std::string::npos);
  o = AgentFilterOptions();
  o.jump_confirm_samples = 0;
  EXPECT_NE(o.Validate().find("jump_confirm_samples"), std::string::npos);
}

TEST(AgentFilter, AFloodOfMadeUpAgentsIsBoundedAndExpiredSlotsAreReused) {
  AgentFilterOptions o;
  o.lifespan_s = 0.5;
  AgentFilter f(o);
  for (uint32_t id = 0; id < 1000; ++id) f.Offer(Agent(id, 1000 * kMs, {1, 2, 3}), 1000 * kMs);
  std::vector<AgentObstacle> out;
  f.Valid(1000 * kMs, &out);
  EXPECT_EQ(out.size(), AgentFilter::kMaxAgents);
  EXPECT_EQ(f.counters().overflow, 1000u - AgentFilter::kMaxAgents);
  // Once they expire, a real agent gets a slot.
  f.Valid(2000 * kMs, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(f.Offer(Agent(5000, 2000 * kMs, {4, 5, 6}), 2000 * kMs));
  f.Valid(2000 * kMs, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 5000u);
}

}  // namespace
}  // namespace magpie::control
