// The ground station's view of the team (TeamView) and the operator command parser: pure, no
// DDS, no sockets. The JSON is parsed back with nlohmann-json and checked field by field.
#include "magpie/bridge/team_view.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "magpie/bridge/operator_page.hpp"

namespace magpie::bridge {
namespace {
using nlohmann::json;

constexpr int64_t kS = 1'000'000'000;

AgentSample Agent(const std::string& id, int64_t t, Eigen::Vector3d p) {
  AgentSample a;
  a.id = id;
  a.stamp_ns = t;
  a.p_WB = p;
  a.mode = 2;  // explore
  a.estimator_health = 1;
  a.battery_v = 23.1;
  a.battery_fraction = 0.8;
  a.team_index = id == "mav1" ? 0 : 1;
  return a;
}

ArenaInfo Arena() {
  ArenaInfo a;
  a.boundary = {{0, 0}, {90, 0}, {90, 60}, {0, 60}};
  a.regions = {{{0, 0}, {45, 0}, {45, 60}, {0, 60}}, {{45, 0}, {90, 0}, {90, 60}, {45, 60}}};
  a.drop_center = Eigen::Vector3d(45, -4, 0.5);
  a.drop_size = Eigen::Vector2d(3, 3);
  a.obstacles = {Box{Eigen::Vector3d(10, 10, 0), Eigen::Vector3d(12, 11, 3)}};
  return a;
}

TEST(TeamView, OperatorSnapshotHasTheArenaEveryAgentAndTheScore) {
  TeamView v;
  v.SetArena(Arena());
  ASSERT_TRUE(v.OnAgentState(Agent("mav1", 10 * kS, {5, 5, 8})));
  ASSERT_TRUE(v.OnAgentState(Agent("mav2", 10 * kS, {50, 5, 8})));
  StatusSample st;
  st.id = "mav1";
  st.state = "explore";
  st.reason = "take-off altitude reached";
  st.delivered = 2;
  st.failed_grasps = 1;
  st.sweep_progress = 0.25;
  st.command_issuer = "operator";
  st.command_sequence = 4;
  st.command = 2;
  st.command_result = "accepted: explore -> paused";
  ASSERT_TRUE(v.OnMissionStatus(st));
  st.id = "mav2";
  st.delivered = 3;
  st.command_issuer.clear();
  ASSERT_TRUE(v.OnMissionStatus(st));
  v.SetTime(12 * kS);
  const json j = json::parse(v.OperatorJson());
  EXPECT_DOUBLE_EQ(j["time_s"].get<double>(), 12.0);
  ASSERT_EQ(j["arena"]["boundary"].size(), 4u);
  EXPECT_EQ(j["arena"]["regions"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["arena"]["drop"]["center"][0].get<double>(), 45.0);
  EXPECT_EQ(j["arena"]["obstacles"].size(), 1u);
  ASSERT_EQ(j["agents"].size(), 2u);
  const json& a = j["agents"][0];
  EXPECT_EQ(a["id"], "mav1");
  EXPECT_EQ(a["mode"], "explore");
  EXPECT_EQ(a["health"], "nominal");
  EXPECT_DOUBLE_EQ(a["battery"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(a["age_s"].get<double>(), 2.0);
  EXPECT_FALSE(a["stale"].get<bool>());
  EXPECT_EQ(a["command"]["result"], "accepted: explore -> paused");
  EXPECT_EQ(a["command"]["sequence"], 4);
  EXPECT_TRUE(a["claim"].is_null());
  EXPECT_EQ(j["score"]["delivered"], 5);
  EXPECT_EQ(j["score"]["failed_grasps"], 2);
}

TEST(TeamView, AgentsUnheardForLongAreShownStaleAndPathsAreDecimated) {
  TeamViewOptions o;
  o.path_spacing_m = 1.0;
  o.path_points = 5;
  TeamView v(o);
  for (int i = 0; i <= 100; ++i) {  // 10 m at 0.1 m steps
    ASSERT_TRUE(v.OnAgentState(Agent("mav1", i * kS / 10, {0.1 * i, 0, 8})));
  }
  v.SetTime(20 * kS);
  const json j = json::parse(v.OperatorJson());
  const json& path = j["agents"][0]["path"];
  EXPECT_EQ(path.size(), 5u);  // bounded, the newest kept
  EXPECT_NEAR(path[4][0].get<double>(), 10.0, 0.11);
  EXPECT_TRUE(j["agents"][0]["stale"].get<bool>());
}

TEST(TeamView, BadSamplesAreRejectedAndCountedNeverShown) {
  TeamView v;
  std::string why;
  AgentSample a = Agent("mav1", kS, {1, 2, 3});
  a.p_WB.x() = std::nan("");
  EXPECT_FALSE(v.OnAgentState(a, &why));
  EXPECT_NE(why.find("non-finite"), std::string::npos);
  EXPECT_FALSE(v.OnAgentState(Agent("", kS, {1, 2, 3}), &why));
  EXPECT_NE(why.find("agent_id is empty"), std::string::npos);
  ASSERT_TRUE(v.OnAgentState(Agent("mav1", 5 * kS, {1, 2, 3})));
  EXPECT_FALSE(v.OnAgentState(Agent("mav1", 4 * kS, {9, 9, 9}), &why));  // older
  StatusSample st;
  st.id = "mav1";
  st.sweep_progress = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(v.OnMissionStatus(st, &why));
  EXPECT_FALSE(v.OnTracks("mav1", kS, {TrackSample{Eigen::Vector3d(std::nan(""), 0, 0), {}, "red"}}, &why));
  EXPECT_EQ(v.rejected(), 5u);
  const json j = json::parse(v.OperatorJson());
  ASSERT_EQ(j["agents"].size(), 1u);
  EXPECT_DOUBLE_EQ(j["agents"][0]["position"][0].get<double>(), 1.0);
  EXPECT_EQ(j["rejected"], 5);
}

TEST(TeamView, TracksOfOneObjectFromSeveralAgentsAreOneObjectClaimedAndInTheBox) {
  TeamView v;
  v.SetArena(Arena());
  AgentSample a = Agent("mav1", kS, {5, 5, 8});
  a.has_claim = true;
  a.claim_p_W = Eigen::Vector3d(20.3, 10, 0);
  a.claim_color = "red";
  ASSERT_TRUE(v.OnAgentState(a));
  ASSERT_TRUE(v.OnTracks("mav1", kS, {TrackSample{{20, 10, 0}, {}, "red"},
                                      TrackSample{{45.5, -4.2, 0.5}, {}, "blue"}}));
  ASSERT_TRUE(v.OnTracks("mav2", 2 * kS, {TrackSample{{20.8, 10.2, 0}, {}, "red"},    // the same
                                          TrackSample{{20.5, 10.0, 0}, {}, "green"}}));  // another
  EXPECT_EQ(v.objects(), 3u);
  const json j = json::parse(v.OperatorJson());
  int red = 0;
  for (const json& o : j["objects"]) {
    if (o["color"] == "red") {
      ++red;
      EXPECT_EQ(o["seen_by"], "mav2");
      EXPECT_EQ(o["claimed_by"], "mav1");
      EXPECT_FALSE(o["in_box"].get<bool>());
    }
    if (o["color"] == "blue") {
      EXPECT_TRUE(o["in_box"].get<bool>());
    }
    if (o["color"] == "green") {
      EXPECT_EQ(o["claimed_by"], "");
    }
  }
  EXPECT_EQ(red, 1);
}

TEST(TeamView, ObjectsUnseenForLongAreForgotten) {
  TeamViewOptions o;
  o.object_forget_s = 10;
  TeamView v(o);
  ASSERT_TRUE(v.OnTracks("mav1", kS, {TrackSample{{20, 10, 0}, {}, "red"}}));
  ASSERT_TRUE(v.OnTracks("mav1", 20 * kS, {TrackSample{{30, 10, 0}, {}, "red"}}));
  EXPECT_EQ(v.objects(), 1u);
}

TEST(TeamView, SceneIsAFoxgloveSceneUpdateInTheWorldFrame) {
  TeamView v;
  v.SetArena(Arena());
  AgentSample a = Agent("mav1", 3 * kS + 5, {5, 5, 8});
  a.yaw_rad = M_PI / 2;
  ASSERT_TRUE(v.OnAgentState(a));
  ASSERT_TRUE(v.OnTracks("mav1", 3 * kS, {TrackSample{{20, 10, 0}, {}, "red"}}));
  const json j = json::parse(v.SceneJson());
  ASSERT_TRUE(j["deletions"].is_array());
  std::map<std::string, json> by_id;
  for (const json& e : j["entities"]) {
    EXPECT_EQ(e["frame_id"], "world");
    for (const char* k : {"arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                          "models", "metadata"}) {
      EXPECT_TRUE(e[k].is_array()) << k;
    }
    by_id[e["id"]] = e;
  }
  ASSERT_EQ(by_id.count("arena"), 1u);
  ASSERT_EQ(by_id.count("agent/mav1"), 1u);
  ASSERT_EQ(by_id.count("objects"), 1u);
  EXPECT_EQ(by_id["arena"]["lines"][0]["type"], 1);  // LINE_LOOP
  EXPECT_EQ(by_id["arena"]["lines"][0]["points"].size(), 4u);
  EXPECT_EQ(by_id["arena"]["cubes"].size(), 2u);     // drop box and the obstacle
  const json& agent = by_id["agent/mav1"];
  EXPECT_EQ(agent["timestamp"]["sec"], 3);
  EXPECT_EQ(agent["timestamp"]["nsec"], 5);
  const json& q = agent["spheres"][0]["pose"]["orientation"];
  EXPECT_NEAR(q["z"].get<double>(), std::sin(M_PI / 4), 1e-12);  // yaw about world z
  EXPECT_NEAR(q["w"].get<double>(), std::cos(M_PI / 4), 1e-12);
  EXPECT_EQ(agent["texts"][0]["text"], "mav1 explore");
  EXPECT_EQ(by_id["objects"]["spheres"].size(), 1u);
}

TEST(OperatorCommand, ParsesEveryCommandAndRejectsWithTheFieldNamed) {
  const std::vector<std::string> agents = {"mav1", "mav2"};
  uint8_t code = 0;
  std::string target, error;
  const std::pair<const char*, uint8_t> ok[] = {
      {"start", 1}, {"pause", 2}, {"resume", 3}, {"return_and_land", 4}, {"land", 5}};
  for (const auto& [name, value] : ok) {
    ASSERT_TRUE(ParseOperatorCommand(std::string("{\"command\": \"") + name + "\"}", agents, &code,
                                     &target, &error)) << error;
    EXPECT_EQ(code, value);
    EXPECT_EQ(target, "");
  }
  ASSERT_TRUE(ParseOperatorCommand(R"({"command": "land", "target": "mav2"})", agents, &code, &target, &error));
  EXPECT_EQ(target, "mav2");
  const std::pair<const char*, const char*> bad[] = {
      {"not json", "not a JSON object"},
      {"[1, 2]", "not a JSON object"},
      {"{}", "command: missing"},
      {R"({"command": 3})", "command: missing or not a string"},
      {R"({"command": "fly"})", "command = \"fly\", expected start|pause|resume|return_and_land|land"},
      {R"({"command": "land", "target": 2})", "target: not a string"},
      {R"({"command": "land", "target": "mav9"})", "target = \"mav9\", expected \"\" or one of the agents"},
  };
  for (const auto& [text, expected] : bad) {
    EXPECT_FALSE(ParseOperatorCommand(text, agents, &code, &target, &error)) << text;
    EXPECT_NE(error.find(expected), std::string::npos) << text << " -> " << error;
  }
}

TEST(OperatorPage, IsEmbeddedAndSelfContained) {
  const std::string page(OperatorPage());
  EXPECT_EQ(page.rfind("<!doctype html>", 0), 0u);
  EXPECT_NE(page.find("foxglove.websocket.v1"), std::string::npos);
  EXPECT_NE(page.find("/magpie/command"), std::string::npos);
  // Nothing fetched from elsewhere: no external scripts, styles or images.
  EXPECT_EQ(page.find("src=\"http"), std::string::npos);
  EXPECT_EQ(page.find("href=\"http"), std::string::npos);
  EXPECT_EQ(page.find("@import"), std::string::npos);
}

TEST(TeamViewOptions, AreValidated) {
  TeamViewOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.path_spacing_m = 0;
  EXPECT_NE(o.Validate().find("path_spacing_m = 0, expected (0, 100] m"), std::string::npos);
  o = TeamViewOptions();
  o.max_objects = 0;
  EXPECT_NE(o.Validate().find("max_objects"), std::string::npos);
}

}  // namespace
}  // namespace magpie::bridge
