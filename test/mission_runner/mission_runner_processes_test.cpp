// Scenario tests in --processes mode: one magpie_container process per agent, paced in wall
// time. Registered RUN_SERIAL (nothing else runs meanwhile): a container starved of CPU falls
// behind its sensors, and its estimator rightly declares itself degraded.
#include <gtest/gtest.h>

#include <cstdio>

#include "magpie/sim/mission_runner.hpp"
#include "mission_test_util.hpp"

namespace magpie::sim {
namespace {
using testing::SmallMission;
using testing::SmallWith;

// The same kill in --processes mode: mav2's container gets a real SIGKILL; the runner flies on,
// mav2's FCU lands it and mav1 takes over its region.
TEST(MissionRunner, AKilledContainerInProcessesModeCostsTimeNotObjects) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("kill_processes", "  - {t_s: 44, agent: mav2, kill: true}\n");
  o.processes = true;
  o.speed = 3.0;
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  ASSERT_EQ(r.agents.size(), 2u);
  EXPECT_EQ(r.agents[1].final_mode, "lost");
  bool sigkill = false;
  for (const auto& i : r.incidents) sigkill |= i.find("mav2: stack killed (scenario event, SIGKILL)") != std::string::npos;
  EXPECT_TRUE(sigkill);
  EXPECT_FALSE(r.takeovers.empty());
}

}  // namespace
}  // namespace magpie::sim
