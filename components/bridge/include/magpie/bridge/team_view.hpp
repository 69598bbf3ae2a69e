// What the ground station shows of a running team, built from the topics every agent shares
// (AgentState, MissionStatus) and its object tracks: the operator page's snapshot and the
// Foxglove 3D scene (foxglove.SceneUpdate), both as JSON text. Pure C++ on Eigen; no DDS, no
// sockets: the bridge component converts samples into the structs below and sends the text.
//
// Frames and units: world ENU, metres, m/s, radians; stamps in nanoseconds of the team's clock
// (the simulated clock in simulation). Bad samples (empty id, non-finite numbers) are rejected
// and counted, never shown.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace magpie::bridge {

// AgentState (magpie_msgs), as far as the view needs it.
struct AgentSample {
  std::string id;
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  double position_stddev_m = 0.0;
  uint8_t mode = 0;              // AgentState_Constants::MODE_*
  uint8_t estimator_health = 0;  // AgentState_Constants::HEALTH_*
  double battery_v = 0.0;
  double battery_fraction = 0.0;  // [0, 1]
  bool has_claim = false;
  Eigen::Vector3d claim_p_W = Eigen::Vector3d::Zero();
  std::string claim_color;
  bool claim_carrying = false;
  int team_index = -1;
  uint32_t sweep_next_index = 0, sweep_waypoints = 0;
};

// MissionStatus (magpie_msgs).
struct StatusSample {
  std::string id;
  int64_t stamp_ns = 0;
  std::string state, previous_state, reason;
  uint32_t delivered = 0, failed_grasps = 0;
  double sweep_progress = 0.0;
  std::string command_issuer;
  uint32_t command_sequence = 0;
  uint8_t command = 0;
  std::string command_result;
};

// One confirmed track of an agent's ObjectTracks.
struct TrackSample {
  Eigen::Vector3d p_WO = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_WO_W = Eigen::Vector3d::Zero();
  std::string color;
};

struct Box {  // axis-aligned, world frame, m
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();
};

// What the team knows before the flight (the mission's parameters).
struct ArenaInfo {
  std::vector<Eigen::Vector2d> boundary;                // polygon, m
  std::vector<std::vector<Eigen::Vector2d>> regions;    // each agent's, in team order
  Eigen::Vector3d drop_center = Eigen::Vector3d::Zero();  // box centre, top z
  Eigen::Vector2d drop_size = Eigen::Vector2d::Zero();
  std::vector<Box> obstacles;
};

struct TeamViewOptions {
  double path_spacing_m = 1.0;     // a path point every this many metres, (0, 100]
  size_t path_points = 600;        // kept per agent (oldest dropped), [2, 1e5]
  double object_merge_m = 2.0;     // tracks of one colour this close are one object, (0, 50]
  double object_forget_s = 120.0;  // objects unseen this long are dropped, (0, 1e5]
  size_t max_objects = 500;        // oldest dropped beyond, [1, 1e5]
  double agent_stale_s = 3.0;      // an agent unheard this long is shown stale, (0, 1e3]
  std::string Validate() const;    // empty when valid, else "name = v, expected range"
};

// The wire mode / health codes as names ("explore", "nominal"; "mode_12" when unknown).
std::string ModeCodeName(uint8_t code);
std::string HealthCodeName(uint8_t code);

class TeamView {
 public:
  explicit TeamView(const TeamViewOptions& options = {});  // options must be valid
  void SetArena(const ArenaInfo& arena) { arena_ = arena; }

  // false (and *why, counted in rejected()) for a sample that is not shown.
  bool OnAgentState(const AgentSample& s, std::string* why = nullptr);
  bool OnMissionStatus(const StatusSample& s, std::string* why = nullptr);
  bool OnTracks(const std::string& agent, int64_t stamp_ns, const std::vector<TrackSample>& tracks,
                std::string* why = nullptr);
  void SetTime(int64_t now_ns) { now_ns_ = std::max(now_ns_, now_ns); }
  int64_t now_ns() const { return now_ns_; }

  // The operator page's snapshot (docs/operator.md lists the fields).
  std::string OperatorJson() const;
  // A foxglove.SceneUpdate: arena, regions, drop box, obstacles, agents (body, heading, path,
  // velocity arrow, label), objects.
  std::string SceneJson() const;

  std::vector<std::string> agent_ids() const;
  uint64_t rejected() const { return rejected_; }
  size_t objects() const { return objects_.size(); }

 private:
  struct Agent {
    AgentSample state;
    bool has_state = false;
    StatusSample status;
    bool has_status = false;
    std::deque<Eigen::Vector3d> path;
  };
  struct Object {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    std::string color, seen_by;
    int64_t first_seen_ns = 0, last_seen_ns = 0;
  };
  bool Reject(std::string* why, const std::string& text);
  bool InBox(const Eigen::Vector3d& p) const;
  std::string ClaimedBy(const Object& o) const;

  TeamViewOptions options_;
  ArenaInfo arena_;
  std::map<std::string, Agent> agents_;
  std::vector<Object> objects_;
  int64_t now_ns_ = 0;
  uint64_t rejected_ = 0;
};

// A command from the operator page or any Foxglove client (JSON on the client channel
// /magpie/command): {"command": "start" | "pause" | "resume" | "return_and_land" | "land",
// "target": "" (every agent) or an agent id}. On success *code is the MissionCommand
// COMMAND_* value; false with *error naming the field and what was expected.
bool ParseOperatorCommand(const std::string& json, const std::vector<std::string>& known_agents,
                          uint8_t* code, std::string* target, std::string* error);

// JSON schemas of the bridge's JSON channels (schemaEncoding "jsonschema").
const std::string& OperatorViewSchema();    // /magpie/operator, "magpie.OperatorView"
const std::string& OperatorCommandSchema(); // /magpie/command, "magpie.OperatorCommand"
const std::string& SceneUpdateSchema();     // /magpie/scene, "foxglove.SceneUpdate"

}  // namespace magpie::bridge
