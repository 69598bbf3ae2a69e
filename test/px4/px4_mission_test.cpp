// magpie_mission --fcu px4: the simulator presents each vehicle as a PX4 (px4_msgs on
// rt/px4_<i+1>/fmu/..., the emulated commander) and every agent's container also runs
// px4_bridge. The mission must fly as the direct one does, and a frozen stack (no offboard
// heartbeat) must make the emulated PX4 fail safe without a crash.
#include <gtest/gtest.h>

#include <cstdio>

#include "../mission_runner/mission_test_util.hpp"
#include "magpie/sim/mission_runner.hpp"

namespace magpie::sim {
namespace {
using testing::SmallMission;
using testing::SmallWith;

TEST(Px4Mission, TwoAgentsCompleteASmallMissionThroughThePx4Interface) {
  MissionRunOptions o = SmallMission();
  o.fcu = "px4";
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.objects_delivered, r.objects_total);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  ASSERT_EQ(r.agents.size(), 2u);
  for (const auto& a : r.agents) {
    EXPECT_EQ(a.final_mode, "landed") << a.id;
    EXPECT_GT(a.distance_m, 20.0) << a.id;
    EXPECT_EQ(a.fcu_failsafes, 0) << a.id;  // the heartbeat never stopped
  }
}

// mav2's stack (and its px4_bridge) frozen for 10 s: the offboard heartbeat stops, the emulated
// PX4 holds and lands it (no crash), and the mission still completes.
TEST(Px4Mission, AFrozenStackMakesTheEmulatedPx4FailSafeWithoutACrash) {
  MissionRunOptions o = SmallMission();
  o.fcu = "px4";
  o.scenario_file = SmallWith("px4_freeze", "  - {t_s: 40, agent: mav2, freeze_s: 10}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.crashes, 0);
  EXPECT_EQ(r.collisions, 0);
  ASSERT_EQ(r.agents.size(), 2u);
  EXPECT_GE(r.agents[1].fcu_failsafes, 1);   // PX4 took mav2 (hold, then land)
  EXPECT_EQ(r.agents[0].fcu_failsafes, 0);
  EXPECT_EQ(r.outcome, "all_delivered");
}

}  // namespace
}  // namespace magpie::sim
