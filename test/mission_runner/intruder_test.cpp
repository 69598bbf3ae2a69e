// Intruders against a whole mission (issue 18): participants that are not team members, or
// abuse a member's keys, try all along a secure two_agents_small mission to read mav1's camera
// and to command it (an AgentState saying it is mav1, zero-thrust attitude commands, gripper
// release pulses). Nothing read, nothing accepted, the team completes. The negative control: the
// same intruder against a team without security reads and reaches at once.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "magpie/sim/mission_runner.hpp"
#include "mission_test_util.hpp"

namespace magpie::sim {
namespace {
using testing::SmallMission;
using testing::SmallWith;

const IntruderReport* Find(const MissionReport& r, const std::string& kind) {
  for (const auto& x : r.intruders) {
    if (x.kind == kind) return &x;
  }
  return nullptr;
}

TEST(Intruder, NoneOfFourKindsReadsOrCommandsASecureTeamThatCompletes) {
  MissionRunOptions o = SmallMission();
  o.secure = true;
  o.scenario_file = SmallWith("intruders",
                              "  - {t_s: 1, agent: mav1, intruder: no_certificate}\n"
                              "  - {t_s: 1, agent: mav1, intruder: foreign_certificate}\n"
                              "  - {t_s: 1, agent: mav1, intruder: other_agent}\n"
                              "  - {t_s: 1, agent: mav1, intruder: forged_permissions}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_TRUE(nlohmann::json::accept(r.ToJson()));
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  ASSERT_EQ(r.intruders.size(), 4u);
  for (const auto& x : r.intruders) {
    EXPECT_GT(x.samples_sent, 0u) << x.kind;
    EXPECT_GE(x.end_s, r.sim_time_s - 1.0) << x.kind << ": it tried for the whole mission";
    EXPECT_GT(x.wall_s, 0.0) << x.kind;
    EXPECT_EQ(x.images_read, 0u) << x.kind;
    EXPECT_EQ(x.writers_reached, 0) << x.kind;
  }
  for (const char* kind : {"no_certificate", "foreign_certificate", "forged_permissions"}) {
    const IntruderReport* x = Find(r, kind);
    ASSERT_NE(x, nullptr) << kind;
    EXPECT_EQ(x->readers_reached, 0) << kind << ": its writers were never matched";
    EXPECT_TRUE(x->refused.empty()) << kind << ": its own stack let it try";
  }
  // mav2's genuine enclave: its own permissions refuse mav1's topics; the AgentState it may write
  // reaches the team and is dropped by the key-level check.
  const IntruderReport* other = Find(r, "other_agent");
  ASSERT_NE(other, nullptr);
  EXPECT_EQ(other->refused, (std::vector<std::string>{"rt/mav1/camera/image_raw", "rt/mav1/attitude_thrust_command",
                                                      "rt/mav1/gripper/pulse"}));
  // (A second participant with mav2's certificate may fail its handshake with a peer, and then
  // that peer never hears it: at least one agent heard it and dropped every sample.)
  ASSERT_EQ(r.agents.size(), 2u);
  int dropped_by = 0;
  for (const auto& a : r.agents) {
    bool dropped = false;
    for (const auto& line : a.rejections) {
      dropped |= line.find("rt/swarm/agent_state") == 0 &&
                 line.find("a sample for mav1 written by another enclave") != std::string::npos;
    }
    dropped_by += dropped ? 1 : 0;
  }
  EXPECT_GE(dropped_by, 1);
  // A certificate of another CA fails authentication, and the receivers' DDS Security says so.
  EXPECT_GE(r.agents[0].unauthenticated_participants, 1) << "mav1";
}

TEST(Intruder, WithoutSecurityTheSameIntruderReadsTheCameraAndReachesTheCommandReaders) {
  MissionRunOptions o = SmallMission();
  o.time_limit_s = 3.0;
  o.trace_first_agent = false;
  // On the ground, before the start command: its zero-thrust commands change nothing.
  o.scenario_file = SmallWith("intruder_open", "  - {t_s: 0.5, agent: mav1, intruder: no_certificate}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  ASSERT_EQ(r.intruders.size(), 1u);
  EXPECT_GT(r.intruders[0].images_read, 10u);
  EXPECT_GE(r.intruders[0].writers_reached, 1);
  EXPECT_GE(r.intruders[0].readers_reached, 1);
}

TEST(Intruder, KindsThatAbuseKeysNeedASecureRun) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("intruder_plain", "  - {t_s: 1, agent: mav1, intruder: forged_permissions}\n");
  MissionReport r;
  std::string error;
  EXPECT_FALSE(RunMission(o, &r, &error));
  EXPECT_NE(error.find("intruder intruder1 (forged_permissions against mav1): needs a secure run (--secure)"),
            std::string::npos)
      << error;
}

}  // namespace
}  // namespace magpie::sim
