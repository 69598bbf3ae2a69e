// A faulty or malicious team member (an extra participant on the team's domain) must not stop the
// team: each case of issue 18 on two_agents_small, the mission still completes. Before the
// guards: claims for every object 0/5, a fake agent over the drop box 1/5, NaN odometry grounded
// mav1, a 400-character agent id aborted every container, 100 000 tracks ended in a collision.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "magpie/sim/mission_runner.hpp"
#include "mission_test_util.hpp"

namespace magpie::sim {
namespace {
using testing::SmallMission;
using testing::SmallWith;

MissionReport RunWith(const std::string& name, const std::string& event) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith(name, "  - " + event + "\n");
  MissionReport r;
  std::string error;
  EXPECT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  return r;
}

void ExpectTheTeamCompleted(const MissionReport& r) {
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.objects_delivered, r.objects_total);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  EXPECT_EQ(r.faulty_members, 1);
  EXPECT_GT(r.faulty_samples, 0u);
}

// The rejections of `agent` mentioning `topic` and `reason`.
bool Rejected(const MissionReport& r, const std::string& agent, const std::string& topic, const std::string& reason) {
  for (const auto& a : r.agents) {
    if (a.id != agent) continue;
    for (const auto& line : a.rejections) {
      if (line.find(topic) == 0 && line.find(reason) != std::string::npos) return true;
    }
  }
  return false;
}

TEST(FaultyMember, ClaimsForEveryObjectStopCountingAndTheTeamDeliversAll) {
  const MissionReport r = RunWith("fm_claim_all", "{t_s: 5, faulty_member: claim_all}");
  ExpectTheTeamCompleted(r);
}

TEST(FaultyMember, AFakeAgentParkedOverTheDropBoxIsDeliveredAround) {
  const MissionReport r = RunWith("fm_parked", "{t_s: 5, faulty_member: parked_over_drop}");
  ExpectTheTeamCompleted(r);
}

TEST(FaultyMember, NanOdometryOnAnAgentsTopicIsRejectedAndTheAgentFliesOn) {
  const MissionReport r = RunWith("fm_nan_odom", "{t_s: 30, faulty_member: nan_odometry, agent: mav1}");
  ExpectTheTeamCompleted(r);
  EXPECT_TRUE(Rejected(r, "mav1", "rt/mav1/odometry", "field pose.pose.position.x is nan"));
  ASSERT_EQ(r.agents.size(), 2u);
  EXPECT_EQ(r.agents[0].final_mode, "landed");
  EXPECT_GT(r.agents[0].delivered, 0) << "mav1 kept working, it was not grounded";
  // The report stays valid JSON whatever the agents' estimates were.
  EXPECT_TRUE(nlohmann::json::accept(r.ToJson()));
}

TEST(FaultyMember, AnAgentIdTooLongForAKeyIsRejectedByEveryContainer) {
  const MissionReport r = RunWith("fm_long_id", "{t_s: 5, faulty_member: long_agent_id}");
  ExpectTheTeamCompleted(r);
  for (const char* agent : {"mav1", "mav2"}) {
    EXPECT_TRUE(Rejected(r, agent, "rt/swarm/agent_state", "field agent_id (a key) has 400 characters")) << agent;
  }
}

TEST(FaultyMember, AFloodOfTracksOverTheBoundIsRejected) {
  const MissionReport r = RunWith("fm_flood", "{t_s: 30, faulty_member: track_flood, agent: mav1}");
  ExpectTheTeamCompleted(r);
  EXPECT_TRUE(Rejected(r, "mav1", "rt/mav1/object_tracks", "field tracks has 100000 elements, more than its bound 64"));
}

TEST(MissionReport, JsonStaysValidWithNonFiniteNumbersAndQuotesInText) {
  MissionReport r;
  r.scenario = "a \"quoted\" name\\ with a tab\t";
  r.outcome = "aborted";
  r.sim_time_s = 12.5;
  r.min_separation_m = std::nan("");
  r.incidents = {"12 s: mav1: said \"hello\"\n"};
  AgentReport a;
  a.id = "mav1";
  a.estimation_rmse_m = std::nan("");
  a.distance_m = std::numeric_limits<double>::infinity();
  a.rejections = {"rt/mav1/odometry: 3 (last: field pose.pose.position.x is nan)"};
  r.agents = {a};
  const nlohmann::json j = nlohmann::json::parse(r.ToJson());
  EXPECT_EQ(j["scenario"], r.scenario);
  EXPECT_TRUE(j["min_separation_m"].is_null());
  EXPECT_TRUE(j["agents"][0]["estimation_rmse_m"].is_null());
  EXPECT_EQ(j["agents"][0]["estimation_rmse_m_reason"], "no finite state estimate was compared with the truth");
  EXPECT_TRUE(j["agents"][0]["distance_m"].is_null());
  EXPECT_EQ(j["incidents"][0], r.incidents[0]);
  EXPECT_EQ(j["agents"][0]["rejections"][0], a.rejections[0]);
}

}  // namespace
}  // namespace magpie::sim
