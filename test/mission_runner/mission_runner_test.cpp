// Scenario tests of the whole system: the simulator and every agent's flight stack (the plugins
// of bringup/common.yaml, loaded through the real container code) in one process.
#include "magpie/runtime/domain.hpp"
#include "magpie/sim/mission_runner.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDescription.hpp>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "magpie/runtime/container.hpp"
#include "magpie/runtime/executor.hpp"
#include "mission_test_util.hpp"

namespace magpie::sim {
namespace {
using testing::Scenario;
using testing::SmallMission;
using testing::SmallWith;

TEST(MissionRunner, TwoAgentsCompleteASmallMissionWithoutCollision) {
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(SmallMission(), &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.objects_delivered, r.objects_total);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  // A bound below the run, and every agent's time accounted for.
  EXPECT_GT(r.lower_bound_s, 30.0);
  EXPECT_GT(r.efficiency, 0.0);
  EXPECT_LE(r.efficiency, 1.0);
  ASSERT_EQ(r.agents.size(), 2u);
  for (const auto& a : r.agents) {
    EXPECT_NEAR(a.time_budget.total(), r.sim_time_s, 0.5) << a.id;  // from its first status on
    EXPECT_GT(a.time_budget.sweep_s, 0.0) << a.id;
    EXPECT_EQ(a.final_mode, "landed") << a.id;
    EXPECT_GT(a.distance_m, 20.0) << a.id;
    EXPECT_LT(a.estimation_rmse_m, 0.5) << a.id;  // GPS faults are scheduled in this scenario
  }
}

// Ten agents on a small field (issue 19): the automatic split into ten regions, a crowd at the
// drop box; every object delivered, no collision, no crash. Before the flight controller's yaw
// reference had its anti-windup (sim.md "Motors"), mav8 crashed here at 99 s.
TEST(MissionRunner, TenAgentsCompleteASmallMissionWithoutCollisionOrCrash) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = Scenario("ten_agents_small");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.objects_delivered, r.objects_total);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  ASSERT_EQ(r.agents.size(), 10u);
  for (const auto& a : r.agents) EXPECT_EQ(a.final_mode, "landed") << a.id;
}

// Each agent's region is on the far side: both cross the arena head-on at the same altitude
// right after take-off, and come back across to the drop box. The separation must hold.
TEST(MissionRunner, AgentsWhoseRegionsForceThemToCrossKeepTheirSeparation) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = Scenario("crossing");
  o.trace_first_agent = false;
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  // They really crossed: each swept the far side (its path reaches x beyond the middle).
  ASSERT_EQ(r.agents.size(), 2u);
  double mav1_min_x = 1e9, mav2_max_x = -1e9;
  for (const auto& p : r.agents[0].path) mav1_min_x = std::min(mav1_min_x, p.x());
  for (const auto& p : r.agents[1].path) mav2_max_x = std::max(mav2_max_x, p.x());
  EXPECT_LT(mav1_min_x, 10.0);
  EXPECT_GT(mav2_max_x, 20.0);
}

TEST(TimeBudget, AttemptsThatEndInRecoverCountAsFailedGraspsTheOthersAsServoAndGrasp) {
  const std::vector<std::pair<double, std::string>> modes = {
      {0.0, "idle"},     {2.0, "take_off"},      {9.0, "explore"},  {10.0, "servo"},
      {19.0, "grasp"},   {20.0, "verify_grasp"}, {21.0, "recover"}, {22.0, "servo"},
      {24.0, "grasp"},   {26.0, "verify_grasp"}, {28.0, "deliver"}, {37.0, "release"},
      {38.0, "explore"}, {40.0, "servo"},        {43.0, "explore"}, {50.0, "land"},
      {60.0, "landed"}};
  const TimeBudget b = ComputeTimeBudget(modes, 65.0);
  EXPECT_DOUBLE_EQ(b.idle_s, 2.0 + 5.0);              // before the start, landed before the end
  EXPECT_DOUBLE_EQ(b.take_off_land_s, 7.0 + 10.0);
  EXPECT_DOUBLE_EQ(b.sweep_s, 1.0 + 2.0 + 7.0);
  EXPECT_DOUBLE_EQ(b.failed_grasps_s, 9.0 + 1.0 + 1.0 + 1.0);  // servo, grasp, verify, recover
  EXPECT_DOUBLE_EQ(b.servo_s, 2.0 + 3.0);             // the successful approach, one given up
  EXPECT_DOUBLE_EQ(b.grasp_s, 2.0 + 2.0);
  EXPECT_DOUBLE_EQ(b.deliver_s, 9.0 + 1.0);
  EXPECT_DOUBLE_EQ(b.total(), 65.0);
  // An attempt under way when the run ends: servo and grasp so far.
  const TimeBudget open = ComputeTimeBudget({{0.0, "explore"}, {5.0, "servo"}, {8.0, "grasp"}}, 10.0);
  EXPECT_DOUBLE_EQ(open.servo_s, 3.0);
  EXPECT_DOUBLE_EQ(open.grasp_s, 2.0);
  EXPECT_TRUE(ComputeTimeBudget({}, 10.0).total() == 0.0);
}

TEST(LowerBound, SumsClimbsSweepAndTripsPerRegionAndTakesTheLargest) {
  planning::Region a, b;
  using V = Eigen::Vector2d;
  a.cells = {{V(0, 0), V(20, 0), V(20, 10), V(0, 10)}};
  b.cells = {{V(20, 0), V(40, 0), V(40, 10), V(20, 10)}};
  ObjectSpec still, moving, elsewhere;
  still.position = V(10, 5);
  moving.kind = ObjectKind::kMoving;
  moving.position = V(5, 5);
  elsewhere.position = V(30, 5);
  const Eigen::Vector2d drop(0, -5);
  BoundLimits l;
  l.sweep.altitude_m = 8.0;
  const LowerBound bound = ComputeLowerBound({still, moving, elsewhere}, drop, {a, b}, {2.0, 2.0}, {l, l});
  ASSERT_EQ(bound.agent_s.size(), 2u);
  const double sweep_a = planning::PlanSweep(a, drop, l.sweep).length_m / 3.0;
  const double pick = 2.0 * 7.0 / 1.0;  // sink to 1 m and climb back at 1 m/s
  EXPECT_NEAR(bound.agent_s[0], 2.0 + 16.0 + sweep_a + 2 * pick + 2.0 * std::hypot(10.0, 10.0) / 3.0, 1e-9);
  const double sweep_b = planning::PlanSweep(b, drop, l.sweep).length_m / 3.0;
  EXPECT_NEAR(bound.agent_s[1], 2.0 + 16.0 + sweep_b + pick + 2.0 * std::hypot(30.0, 10.0) / 3.0, 1e-9);
  EXPECT_EQ(bound.total_s, std::max(bound.agent_s[0], bound.agent_s[1]));
}

// Two lockstep runs that must be the same run: every outcome figure equal, to the last bit.
void ExpectSameRun(const MissionReport& a, const MissionReport& b) {
  EXPECT_EQ(a.sim_time_s, b.sim_time_s);
  EXPECT_EQ(a.objects_delivered, b.objects_delivered);
  EXPECT_EQ(a.min_separation_m, b.min_separation_m);
  ASSERT_EQ(a.agents.size(), b.agents.size());
  for (size_t i = 0; i < a.agents.size(); ++i) {
    EXPECT_EQ(a.agents[i].distance_m, b.agents[i].distance_m) << a.agents[i].id;
    EXPECT_EQ(a.agents[i].final_mode, b.agents[i].final_mode) << a.agents[i].id;
    EXPECT_EQ(a.agents[i].failed_grasps, b.agents[i].failed_grasps) << a.agents[i].id;
    EXPECT_EQ(a.agents[i].estimation_rmse_m, b.agents[i].estimation_rmse_m) << a.agents[i].id;
  }
}

TEST(MissionRunner, SameSeedSameOutcome) {
  MissionRunOptions o = SmallMission();
  o.time_limit_s = 60.0;
  MissionReport a, b;
  std::string error;
  ASSERT_TRUE(RunMission(o, &a, &error)) << error;
  ASSERT_TRUE(RunMission(o, &b, &error)) << error;
  ExpectSameRun(a, b);
}

// Components of one container hand samples to each other directly (docs/architecture.md
// "Intra-container delivery"); through DDS instead, the lockstep run is the same run.
TEST(MissionRunner, TheDirectPathChangesNoOutcome) {
  MissionRunOptions o = SmallMission();
  o.time_limit_s = 60.0;
  o.trace_first_agent = false;
  MissionReport direct, dds;
  std::string error;
  ASSERT_TRUE(RunMission(o, &direct, &error)) << error;
  o.intra_process = false;
  ASSERT_TRUE(RunMission(o, &dds, &error)) << error;
  ExpectSameRun(direct, dds);
}

// mav2's stack killed at 44 s (the components stopped; in --processes mode a SIGKILL): its FCU
// lands it, mav1 takes over the rest of its region, and every object is still delivered.
TEST(MissionRunner, AKilledAgentIsLandedByItsFcuAndItsRegionTakenOver) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("kill", "  - {t_s: 44, agent: mav2, kill: true}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  ASSERT_EQ(r.agents.size(), 2u);
  EXPECT_EQ(r.agents[1].final_mode, "lost");
  ASSERT_FALSE(r.takeovers.empty());
  EXPECT_NE(r.takeovers.front().find("mav1: team: mav2 lost; taking over mav2's waypoints"),
            std::string::npos)
      << r.takeovers.front();
}

// mav2's stack frozen for 10 s (SIGSTOP / SIGCONT in --processes mode): no ground impact, the FCU
// holds and lands it, and the mission still completes.
TEST(MissionRunner, AFrozenStacksVehicleIsLandedWithoutACrash) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("freeze", "  - {t_s: 40, agent: mav2, freeze_s: 10}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  EXPECT_EQ(r.crashes, 0);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.outcome, "all_delivered");
}

// WiFi emulation: 30 % of the team traffic lost on every link, 100 ms latency, and mav2 cut off
// entirely for 20 s (long enough for mav1 to judge it lost and start on its region; it is
// included again when it is heard). Every object is still delivered, apart.
TEST(MissionRunner, ALossyLinkAndAnOutageCostTimeNotObjects) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("link", "  - {t_s: 60, agent: mav2, link_loss: 1.0, duration_s: 20}\n");
  o.link_loss = 0.3;
  o.link_latency_ms = 100.0;
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.outcome, "all_delivered");
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  EXPECT_GE(r.min_separation_m, 1.0);
  ASSERT_TRUE(r.link.enabled && r.link.counted);
  EXPECT_EQ(r.link.outages, 1);
  ASSERT_GT(r.link.samples, 1000u);
  // 30 % everywhere, plus every sample to and from mav2 for 20 s of the run.
  const double measured = static_cast<double>(r.link.lost) / r.link.samples;
  EXPECT_GT(measured, 0.3);
  EXPECT_LT(measured, 0.45);
  EXPECT_EQ(r.link.delayed, r.link.samples - r.link.lost);
}

// SIGINT to magpie_mission: the run stops, the report is written (outcome interrupted), exit 130.
// The ground station's commands (scenario events, published on rt/swarm/mission_command like the
// operator page's): every addressed agent answers in its MissionStatus within a second of
// simulated time, pauses and resumes, lands on its own command, and returns home on the last.
TEST(MissionRunner, OperatorCommandsReachEveryAgentWithinASecond) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = SmallWith("commands",
                              "  - {t_s: 40, operator_command: pause}\n"
                              "  - {t_s: 50, operator_command: resume}\n"
                              "  - {t_s: 60, agent: mav2, operator_command: land}\n"
                              "  - {t_s: 70, operator_command: return_and_land}\n");
  MissionReport r;
  std::string error;
  ASSERT_TRUE(RunMission(o, &r, &error)) << error;
  std::fprintf(stderr, "%s", r.ToJson().c_str());
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.crashes, 0);
  ASSERT_EQ(r.commands.size(), 4u);
  for (const CommandReport& c : r.commands) {
    ASSERT_EQ(c.answers.size(), c.target.empty() ? 2u : 1u) << c.command;
    for (const auto& a : c.answers) {
      EXPECT_GE(a.delay_s, 0.0) << c.command << " " << a.agent << ": never answered";
      EXPECT_LE(a.delay_s, 1.0) << c.command << " " << a.agent;
    }
  }
  for (const auto& a : r.commands[0].answers) {
    EXPECT_EQ(a.state, "paused") << a.agent << ": " << a.result;
    EXPECT_EQ(a.result.rfind("accepted: ", 0), 0u) << a.result;
  }
  for (const auto& a : r.commands[1].answers) {
    EXPECT_EQ(a.result.rfind("accepted: paused -> ", 0), 0u) << a.agent << ": " << a.result;
  }
  EXPECT_EQ(r.commands[2].answers[0].state, "land") << r.commands[2].answers[0].result;
  // mav1 flies home and lands there; mav2 was already landing.
  const CommandReport::Answer& home = r.commands[3].answers[0];
  EXPECT_EQ(home.agent, "mav1");
  EXPECT_TRUE(home.state == "return" ||
              home.result == "accepted: return after the delivery in hand")
      << home.state << ": " << home.result;
  EXPECT_EQ(r.commands[3].answers[1].result.rfind("ignored: ", 0), 0u)
      << r.commands[3].answers[1].result;
  for (const auto& a : r.agents) EXPECT_EQ(a.final_mode, "landed") << a.id;
  ASSERT_FALSE(r.agents[0].path.empty());
  EXPECT_LT((r.agents[0].path.back() - r.agents[0].path.front()).head<2>().norm(), 2.0);
}

TEST(MissionRunner, SigintStopsTheRunAndStillWritesTheReport) {
  const std::string report =
      std::string(MAGPIE_BINARY_DIR) + "/tmp_interrupted_" + std::to_string(getpid()) + ".json";
  std::remove(report.c_str());
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    const std::string exe = std::string(MAGPIE_BINARY_DIR) + "/bin/magpie_mission";
    const std::string scenario = Scenario("two_agents_small");
    ::execl(exe.c_str(), exe.c_str(), "--scenario", scenario.c_str(), "--report", report.c_str(),
            "--log-level", "warn", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  // Interrupt once the mission is under way (its first progress line, at 10 s simulated).
  FILE* f = ::fdopen(out[0], "r");
  char line[512];
  bool flying = false;
  while (!flying && std::fgets(line, sizeof line, f) != nullptr) {
    flying = std::string(line).find("[   10.0 s]") != std::string::npos;
  }
  ASSERT_TRUE(flying);
  ::kill(pid, SIGINT);
  while (std::fgets(line, sizeof line, f) != nullptr) {
  }
  std::fclose(f);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  std::ifstream in(report);
  std::stringstream json;
  json << in.rdbuf();
  EXPECT_NE(json.str().find("\"outcome\": \"interrupted\""), std::string::npos) << json.str();
}

TEST(MissionRunner, BadScenarioIsAnErrorNamingTheFile) {
  MissionRunOptions o = SmallMission();
  o.scenario_file = std::string(MAGPIE_BINARY_DIR) + "/tmp_bad_scenario.yaml";
  std::ofstream(o.scenario_file) << "name: x\nagents: 3\n";
  MissionReport r;
  std::string error;
  EXPECT_FALSE(RunMission(o, &r, &error));
  EXPECT_NE(error.find("tmp_bad_scenario.yaml"), std::string::npos) << error;
}

// Ground truth is for evaluation only: no component of an agent's container subscribes to it.
TEST(MissionRunner, NoAgentComponentReadsGroundTruth) {
  const std::string cfg = std::string(MAGPIE_BINARY_DIR) + "/tmp_truth_check.yaml";
  std::ofstream(cfg) << "include: " << MAGPIE_SOURCE_DIR << "/bringup/common.yaml\nagent_id: mav1\n";
  runtime::ContainerConfig config;
  std::string error;
  ASSERT_TRUE(runtime::LoadContainerConfig(cfg, &config, &error)) << error;
  config.domain_id = runtime::ReserveLocalDomain(1);
  config.clock = "wall";
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  auto container = runtime::Container::Create(config, executor, &error);
  ASSERT_TRUE(container) << error;
  std::vector<eprosima::fastdds::dds::DataReader*> readers;
  container->context().dds_subscriber()->get_datareaders(readers);
  ASSERT_GT(readers.size(), 5u);
  for (auto* r : readers) {
    const std::string topic = r->get_topicdescription()->get_name();
    EXPECT_EQ(topic.rfind("rt/truth/", 0), std::string::npos) << topic;
  }
  container->Shutdown();
}

}  // namespace
}  // namespace magpie::sim
