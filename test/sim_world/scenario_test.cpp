#include "magpie/sim/scenario.hpp"

#include <filesystem>

#include <gtest/gtest.h>

namespace magpie::sim {
namespace {

const std::string kDir = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/";

const char* kBase = R"(name: t
arena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]}
drop_zone: {center: [2, 2], size: [2, 2]}
agents: [{id: mav1, start: [5, 2, 0]}]
objects: [{kind: static, color: red, diameter_m: 0.2, position: [10, 10]}]
)";

// Loads kBase with `extra` appended (later keys of the same name are not allowed by YAML, so
// tests replace whole lines with `Replace`).
ScenarioLoadResult Load(const std::string& yaml) { return LoadScenarioString(yaml, "test.yaml"); }

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

// The single error mentions the file, the key path and what was expected.
void ExpectError(const ScenarioLoadResult& r, const std::string& path, const std::string& what) {
  ASSERT_FALSE(r.ok());
  ASSERT_FALSE(r.errors.empty());
  bool found = false;
  for (const auto& e : r.errors) {
    if (e.find("test.yaml") == 0 && e.find(path) != std::string::npos &&
        e.find("expected") != std::string::npos && e.find(what) != std::string::npos) {
      found = true;
    }
  }
  EXPECT_TRUE(found) << "wanted path '" << path << "' and '" << what << "' in:\n" << r.ErrorText();
}

TEST(Scenario, ShippedMbzircScenarioLoads) {
  const auto r = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  const Scenario& s = *r.scenario;
  EXPECT_EQ(s.name, "mbzirc2017");
  EXPECT_EQ(s.agents.size(), 3u);
  EXPECT_EQ(s.regions.size(), 3u);
  int static_count = 0, moving = 0;
  std::set<std::string> colors;
  for (const auto& o : s.objects) {
    if (o.kind == ObjectKind::kStatic) {
      ++static_count;
      colors.insert(o.color);
    } else {
      ++moving;
    }
    EXPECT_TRUE(Contains(s.boundary, o.position));
  }
  EXPECT_GE(static_count, 10);
  EXPECT_EQ(colors.size(), 3u);
  EXPECT_EQ(moving, 3);
  EXPECT_EQ(s.cylinders.size(), 3u);
  EXPECT_EQ(s.boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(s.wind.mean_mps.x(), 2.0);
  EXPECT_DOUBLE_EQ(s.agents[0].gripper.paint_failure_probability, 0.2);
  ASSERT_EQ(s.distractors.size(), 32u);
  EXPECT_EQ(s.distractors[0].kind, DistractorKind::kStripe);
  for (const auto& d : s.distractors) EXPECT_TRUE(Contains(s.boundary, d.position));
}

TEST(Scenario, SmallScenariosLoad) {
  const auto a = LoadScenarioFile(kDir + "single_static.yaml");
  ASSERT_TRUE(a.ok()) << a.ErrorText();
  EXPECT_EQ(a.scenario->agents.size(), 1u);
  const auto b = LoadScenarioFile(kDir + "two_agents_small.yaml");
  ASSERT_TRUE(b.ok()) << b.ErrorText();
  EXPECT_EQ(b.scenario->objects.size(), 5u);
  ASSERT_EQ(b.scenario->events.size(), 4u);
  EXPECT_EQ(b.scenario->events[3].type, ScenarioEvent::Type::kVioDivergence);
  EXPECT_DOUBLE_EQ(b.scenario->events[3].duration_s, 5.0);
  EXPECT_DOUBLE_EQ(b.scenario->agents[1].sensors.gps.rate_hz, 5.0);  // per-agent override
  EXPECT_DOUBLE_EQ(b.scenario->agents[0].sensors.gps.rate_hz, 10.0);
}

TEST(Scenario, EveryShippedScenarioLoads) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kDir)) {
    if (entry.path().extension() != ".yaml") continue;
    const auto r = LoadScenarioFile(entry.path().string());
    EXPECT_TRUE(r.ok()) << r.ErrorText();
    ++count;
  }
  EXPECT_GE(count, 6);
}

TEST(Scenario, SeedPlacesRandomObjectsAndOverrideChangesThem) {
  const auto a = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  const auto b = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  const auto c = LoadScenarioFile(kDir + "mbzirc2017.yaml", 99);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(c.scenario->seed, 99u);
  ASSERT_EQ(a.scenario->objects.size(), c.scenario->objects.size());
  bool any_different = false;
  for (size_t i = 0; i < a.scenario->objects.size(); ++i) {
    EXPECT_EQ(a.scenario->objects[i].position, b.scenario->objects[i].position);
    any_different |= a.scenario->objects[i].position != c.scenario->objects[i].position;
  }
  EXPECT_TRUE(any_different);
}

TEST(Scenario, MinimalBaseIsValid) {
  const auto r = Load(kBase);
  EXPECT_TRUE(r.ok()) << r.ErrorText();
}

TEST(ScenarioErrors, UnknownTopLevelKey) {
  ExpectError(Load(std::string(kBase) + "colour: red\n"), "colour", "expected one of");
}

TEST(ScenarioErrors, UnknownNestedKey) {
  ExpectError(Load(Replace(kBase, "diameter_m: 0.2", "diametre_m: 0.2")), "objects[0].diametre_m",
              "one of: kind, color, diameter_m");
}

TEST(ScenarioErrors, MissingRequiredKey) {
  ExpectError(Load(Replace(kBase, "drop_zone: {center: [2, 2], size: [2, 2]}\n", "")), "drop_zone",
              "missing required key");
}

TEST(ScenarioErrors, WrongTypeNumberExpected) {
  ExpectError(Load(Replace(kBase, "diameter_m: 0.2", "diameter_m: big")), "objects[0].diameter_m",
              "a number");
}

TEST(ScenarioErrors, NumberOutOfRange) {
  ExpectError(Load(Replace(kBase, "diameter_m: 0.2", "diameter_m: -0.2")), "objects[0].diameter_m",
              "a number in [0.02, 3]");
}

TEST(ScenarioErrors, WrongVectorLength) {
  ExpectError(Load(Replace(kBase, "start: [5, 2, 0]", "start: [5, 2]")), "agents[0].start",
              "a list of 3 numbers");
}

TEST(ScenarioErrors, UnknownEnumValue) {
  ExpectError(Load(Replace(kBase, "color: red", "color: purple")), "objects[0].color",
              "one of: red, green, blue, yellow, orange");
  ExpectError(Load(Replace(kBase, "kind: static", "kind: flying")), "objects[0].kind",
              "one of: static, moving");
}

TEST(ScenarioErrors, ClockwiseBoundary) {
  ExpectError(Load(Replace(kBase, "[[0, 0], [20, 0], [20, 20], [0, 20]]",
                           "[[0, 0], [0, 20], [20, 20], [20, 0]]")),
              "arena.boundary", "counter-clockwise");
}

TEST(ScenarioErrors, SelfIntersectingBoundary) {
  ExpectError(Load(Replace(kBase, "[[0, 0], [20, 0], [20, 20], [0, 20]]",
                           "[[0, 0], [20, 20], [20, 0], [0, 20]]")),
              "arena.boundary", "simple");
}

TEST(ScenarioErrors, ObjectOutsideArena) {
  ExpectError(Load(Replace(kBase, "position: [10, 10]", "position: [25, 10]")),
              "objects[0].position", "inside");
}

TEST(ScenarioErrors, DuplicateAgentId) {
  ExpectError(Load(Replace(kBase, "agents: [{id: mav1, start: [5, 2, 0]}]",
                           "agents: [{id: mav1, start: [5, 2, 0]}, {id: mav1, start: [9, 2, 0]}]")),
              "agents[1].id", "unique");
}

TEST(ScenarioErrors, AgentsStartInContact) {
  ExpectError(
      Load(Replace(kBase, "agents: [{id: mav1, start: [5, 2, 0]}]",
                   "agents: [{id: mav1, start: [5, 2, 0]}, {id: mav2, start: [5.5, 2, 0]}]")),
      "agents[1].start", "at least 1 m");
}

TEST(ScenarioErrors, AgentStartsInsideAnObstacle) {
  ExpectError(Load(std::string(kBase) +
                   "obstacles: [{box: {center: [5, 2, 1], size: [2, 2, 2]}}]\n"),
              "agents[0].start", "from every obstacle");
  ExpectError(Load(std::string(kBase) +
                   "obstacles: [{cylinder: {center: [5.6, 2], radius_m: 0.15, height_m: 6}}]\n"),
              "agents[0].start", "(the collision radius)");
  EXPECT_TRUE(Load(std::string(kBase) +
                   "obstacles: [{cylinder: {center: [8, 2], radius_m: 0.15, height_m: 6}}]\n")
                  .ok());
}

TEST(ScenarioErrors, MovingObjectWithoutSpeed) {
  ExpectError(Load(Replace(kBase, "kind: static", "kind: moving")), "objects[0].speed_mps",
              "(0, 5]");
}

TEST(ScenarioErrors, SpeedOnStaticObject) {
  ExpectError(Load(Replace(kBase, "position: [10, 10]", "position: [10, 10], speed_mps: 1")),
              "objects[0].speed_mps", "only with kind: moving");
}

TEST(ScenarioErrors, OptionOverrideOutOfRange) {
  ExpectError(Load(std::string(kBase) + "sensors: {gps: {rate_hz: 0}}\n"), "sensors.gps.rate_hz",
              "a number in [0.5, 100]");
  ExpectError(
      Load(Replace(kBase, "start: [5, 2, 0]}", "start: [5, 2, 0], vehicle: {mass_kg: -3}}")),
      "agents[0].vehicle.mass_kg", "(0, 50]");
}

TEST(ScenarioErrors, UnknownOptionField) {
  ExpectError(Load(std::string(kBase) + "environment: {wind: {mean: [1, 0, 0]}}\n"),
              "environment.wind.mean", "one of: mean_mps");
}

TEST(ScenarioErrors, RandomObjectsDoNotFit) {
  ExpectError(Load(Replace(kBase, "objects: [",
                           "objects: [{random: {count: 500, colors: [red], min_separation_m: "
                           "5}}, ")),
              "objects[0].random.count", "fewer objects");
}

TEST(ScenarioErrors, EventForUnknownAgent) {
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav9, gps_mode: float}]\n"),
              "events[0].agent", "one of: mav1");
}

TEST(ScenarioErrors, EventWithTwoFaults) {
  ExpectError(Load(std::string(kBase) +
                   "events: [{t_s: 1, agent: mav1, gps_mode: float, vio_outage_s: 2}]\n"),
              "events[0]", "exactly one of");
}

TEST(Scenario, AgentFaultEventsLoad) {
  const auto r = Load(std::string(kBase) +
                      "events:\n"
                      "  - {t_s: 120, agent: mav1, kill: true}\n"
                      "  - {t_s: 40, agent: mav1, freeze_s: 10}\n"
                      "  - {t_s: 60, agent: mav1, gripper_failure: true, duration_s: 30}\n");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  ASSERT_EQ(r.scenario->events.size(), 3u);  // sorted by time
  EXPECT_EQ(r.scenario->events[0].type, ScenarioEvent::Type::kFreeze);
  EXPECT_DOUBLE_EQ(r.scenario->events[0].duration_s, 10.0);
  EXPECT_EQ(r.scenario->events[1].type, ScenarioEvent::Type::kGripperFailure);
  EXPECT_DOUBLE_EQ(r.scenario->events[1].duration_s, 30.0);
  EXPECT_EQ(r.scenario->events[2].type, ScenarioEvent::Type::kKill);
}

TEST(ScenarioErrors, AgentFaultEventsAreValidated) {
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, kill: false}]\n"),
              "events[0].kill", "one of: true");
  ExpectError(
      Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, kill: true, duration_s: 5}]\n"),
      "events[0].duration_s", "freeze_s");
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, freeze_s: -2}]\n"),
              "events[0].freeze_s", "[0.01, 1e+06]");
  ExpectError(Load(std::string(kBase) +
                   "events: [{t_s: 1, agent: mav1, kill: true, gripper_failure: true}]\n"),
              "events[0]", "exactly one of");
}

TEST(Scenario, LinkLossEventLoads) {
  const auto r = Load(std::string(kBase) +
                      "events: [{t_s: 60, agent: mav1, link_loss: 0.5, duration_s: 20}]\n");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  ASSERT_EQ(r.scenario->events.size(), 1u);
  EXPECT_EQ(r.scenario->events[0].type, ScenarioEvent::Type::kLinkLoss);
  EXPECT_DOUBLE_EQ(r.scenario->events[0].link_loss, 0.5);
  EXPECT_DOUBLE_EQ(r.scenario->events[0].duration_s, 20.0);
}

TEST(ScenarioErrors, LinkLossEventIsValidated) {
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, link_loss: 1.5, duration_s: 2}]\n"),
              "events[0].link_loss", "[1e-06, 1]");
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, link_loss: 0.3}]\n"),
              "events[0].duration_s", "missing, expected how long the link is lossy");
  ExpectError(Load(std::string(kBase) +
                   "events: [{t_s: 1, agent: mav1, link_loss: 0.3, duration_s: 0}]\n"),
              "events[0].duration_s", "got 0");
}

TEST(Scenario, OperatorCommandEventLoadsForOneOrEveryAgent) {
  const auto r = Load(std::string(kBase) +
                      "events: [{t_s: 60, operator_command: return_and_land},\n"
                      "         {t_s: 30, agent: mav1, operator_command: pause}]\n");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  ASSERT_EQ(r.scenario->events.size(), 2u);
  EXPECT_EQ(r.scenario->events[0].type, ScenarioEvent::Type::kOperatorCommand);
  EXPECT_EQ(r.scenario->events[0].agent, 0);
  EXPECT_EQ(r.scenario->events[0].command, 2);  // MissionCommand COMMAND_PAUSE
  EXPECT_EQ(r.scenario->events[1].agent, -1);   // every agent
  EXPECT_EQ(r.scenario->events[1].command, 4);  // COMMAND_RETURN_AND_LAND
}

TEST(ScenarioErrors, OperatorCommandEventIsValidated) {
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, operator_command: jump}]\n"),
              "events[0].operator_command", "expected one of: start, pause, resume, return_and_land, land");
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, operator_command: land, duration_s: 3}]\n"),
              "events[0].duration_s", "a command is an instant");
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, kill: true}]\n"),
              "events[0].agent", "missing, expected the id of the agent");
}

TEST(Scenario, IntruderEventLoads) {
  const auto r = Load(std::string(kBase) + "events: [{t_s: 5, agent: mav1, intruder: foreign_certificate, duration_s: 60}]\n");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  ASSERT_EQ(r.scenario->events.size(), 1u);
  EXPECT_EQ(r.scenario->events[0].type, ScenarioEvent::Type::kIntruder);
  EXPECT_EQ(r.scenario->events[0].intruder, ScenarioEvent::Intruder::kForeignCertificate);
  EXPECT_EQ(r.scenario->events[0].agent, 0);
  EXPECT_EQ(r.scenario->events[0].duration_s, 60.0);
}

TEST(ScenarioErrors, IntruderEventIsValidated) {
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, intruder: burglar}]\n"),
              "events[0].intruder",
              "expected one of: no_certificate, foreign_certificate, other_agent, forged_permissions");
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, intruder: no_certificate}]\n"),
              "events[0].agent", "missing, expected the id of the agent");
  // One agent: there is no other agent whose keys it could borrow.
  ExpectError(Load(std::string(kBase) + "events: [{t_s: 1, agent: mav1, intruder: other_agent}]\n"),
              "events[0].intruder", "borrows another agent's identity: expected a scenario with at least 2 agents");
}

TEST(ScenarioErrors, RegionCountMustMatchAgents) {
  ExpectError(Load(Replace(kBase, "arena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]}",
                           "arena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]], regions: "
                           "[[[0, 0], [10, 0], [10, 20], [0, 20]], [[10, 0], [20, 0], [20, 20], "
                           "[10, 20]]]}")),
              "arena.regions", "one per agent");
}

TEST(ScenarioErrors, ObstacleWithoutShape) {
  ExpectError(Load(std::string(kBase) + "obstacles: [{sphere: {center: [1, 1, 1]}}]\n"),
              "obstacles[0].sphere", "one of: box, cylinder");
}

TEST(ScenarioErrors, DistractorWithUnknownColour) {
  ExpectError(
      Load(std::string(kBase) + "distractors: [{kind: square, color: mauve, position: [3, 3]}]\n"),
      "distractors[0].color", "one of: red, green, blue, yellow, orange, white");
  ExpectError(Load(std::string(kBase) +
                   "distractors: [{random: {count: 3, kinds: [hexagon], colors: [white]}}]\n"),
              "distractors[0].random.kinds[0]", "one of: square, rectangle, triangle, stripe");
}

TEST(ScenarioErrors, DuplicateKey) {
  ExpectError(Load(std::string(kBase) + "seed: 1\nseed: 2\n"), "seed", "each key once");
}

TEST(ScenarioErrors, YamlSyntaxErrorHasLine) {
  const auto r = Load("name: t\narena: {boundary: [[0, 0]\n");
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("test.yaml:"), std::string::npos);
  EXPECT_NE(r.errors[0].find("YAML syntax error"), std::string::npos);
}

TEST(ScenarioErrors, MissingFile) {
  const auto r = LoadScenarioFile("/nonexistent/dir/x.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors[0].find("/nonexistent/dir/x.yaml"), std::string::npos);
  EXPECT_NE(r.errors[0].find("cannot open"), std::string::npos);
}

TEST(ScenarioErrors, ErrorsCarryLineNumbers) {
  const auto r = Load(Replace(kBase, "diameter_m: 0.2", "diameter_m: -1"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.errors[0].rfind("test.yaml:5: objects[0].diameter_m", 0), 0u) << r.ErrorText();
}

}  // namespace
}  // namespace magpie::sim
