// The full simulated mission in one process: the simulator (SimBridge) and one container per
// agent (the flight stack of bringup/common.yaml, loaded as plugins through the real container
// code), each with its own participant and namespace, on one lockstep executor and simulated
// clock. Deterministic for a scenario and seed; as fast as the machine allows (or paced).
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/planning/region_split.hpp"
#include "magpie/planning/sweep_planner.hpp"
#include "magpie/sim/objects.hpp"

namespace magpie::sim {

struct MissionRunOptions {
  std::string scenario_file;              // scenario YAML (docs/scenarios.md)
  std::optional<uint64_t> seed;           // overrides the scenario's
  double speed = 0.0;                     // 0: as fast as possible; F: F x real time
  std::string agent_config;               // container YAML of every agent (default bringup/common.yaml)
  std::string work_dir;                   // where the OctoMap and temp configs go (default: /tmp)
  int domain_id = -1;                     // -1: one reserved for this process (ReserveLocalDomain)
  double progress_period_s = 10.0;        // simulated seconds between progress lines (0: none)
  std::optional<double> time_limit_s;     // overrides the scenario's
  int camera_width = 1024, camera_height = 768;
  double camera_rate_hz = 10.0;
  bool trace_first_agent = false;         // fill MissionReport::trace (magpie_eval_servoing)
  std::string log_level;                  // overrides the agent config's (debug|info|warn|error)
  // Run each agent's flight stack in its own magpie_container process (generated config in
  // work_dir, log in work_dir/<id>.log) discovering the simulator over DDS, on the simulated
  // clock paced at `speed` (> 0 required: no lockstep across processes).
  bool processes = false;
  // --processes: command prefix for each container, "{id}" replaced by the agent id (e.g.
  // "ip netns exec magpie_{id}" to give each MAV its own network namespace). Empty: none.
  std::string launcher;
  // --processes: how the participants find each other (docs/qos.md "Discovery"): "simple"
  // (multicast), "peers" (unicast to discovery_peers, IPv4; empty: 127.0.0.1) or "server" (a
  // Discovery Server this run starts, fast-discovery-server -i 0, at discovery_server
  // "ADDR[:PORT]"; empty: 127.0.0.1 and port 11811 + the domain id). The participants of every
  // process load the work directory's copy of the QoS XML with these addresses.
  std::string discovery = "simple";
  std::vector<std::string> discovery_peers;
  std::string discovery_server;
  // WiFi emulation on every link between agents (team topics; docs/qos.md "WiFi emulation"):
  // probability a sample is lost [0, 1] and one-way latency [ms]. The scenario's link_loss
  // events add outages. 0 and 0 with no events: off.
  double link_loss = 0.0;
  double link_latency_ms = 0.0;
  // >= 0: serve the run live (the bridge, docs/operator.md) on this TCP port of view_host (0:
  // any free port; the URL is printed): Foxglove WebSocket and the operator page.
  int view_port = -1;
  std::string view_host = "127.0.0.1";
  // What each vehicle's flight controller speaks (docs/sim.md "PX4 mode"): "direct" (the
  // simulator takes rt/<a>/attitude_thrust_command) or "px4" (the simulator presents each
  // vehicle as a PX4 v1.15 over uXRCE-DDS, rt/px4_<i+1>/fmu/..., and every agent's container
  // also loads the px4_bridge component). px4: in-process runs only, for now.
  std::string fcu = "direct";
  // DDS Security on every participant (docs/security.md): a fresh team keystore in
  // work_dir/keystore (bringup/security/make_keystore.sh), one enclave per agent, "sim" for the
  // simulator and ground station. The scenario's faulty members join without one.
  // Components of one agent's container hand samples to each other directly (the runtime's
  // intra-container path, docs/architecture.md); false: every sample through DDS.
  bool intra_process = true;
  bool secure = false;
  std::string keystore;  // --secure: use (or make) the keystore here instead of work_dir/keystore
  // Set to true (e.g. from a SIGINT/SIGTERM handler) to end the run at the next simulated
  // instant: the report is written with outcome "interrupted" and every container stopped.
  const std::atomic<bool>* interrupt = nullptr;
};

// The first agent over time (20 Hz), for the servoing figure.
struct TraceSample {
  double t_s = 0.0;
  double altitude_m = 0.0;     // truth, CoM above the ground
  double track_error_m = 0.0;  // best confirmed track vs nearest object on the ground (NaN: none)
  std::string mode;            // mission state
};

// What the mission's lower bound assumes of the stack (the agents' container config: mission and
// position_control parameters).
struct BoundLimits {
  double cruise_speed_mps = 3.0;    // mission cruise_speed_mps: the sweep
  double transit_speed_mps = 0.0;   // mission transit_speed_mps: trips (0: cruise_speed_mps)
  double vertical_speed_mps = 1.0;  // position_control max_vertical_speed_mps: climb and sink
  planning::SweepOptions sweep;     // as the mission plans its sweep (altitude, FOV, overlap)
};
// A lower bound on the mission time of this stack's strategy (each agent sweeps the region the
// split gives it, picks up what is in it and lands): per agent, its start plus the climb to the
// sweep altitude, the sweep path at cruise speed, for every object starting in its region the
// shortest trips (to the drop box and back, horizontally at cruise speed; none for a moving
// object, which may come to the box) and the sink to 1 m above the ground and the climb back at
// the vertical limit, and the landing; the bound is the largest (docs/mission.md §9). Not a
// bound of every strategy: an agent that stopped searching once every object was found could be
// faster.
struct LowerBound {
  double total_s = 0.0;
  std::vector<double> agent_s;  // per region
};
LowerBound ComputeLowerBound(const std::vector<ObjectSpec>& objects, const Eigen::Vector2d& drop_W,
                             const std::vector<planning::Region>& regions, const std::vector<double>& start_s,
                             const std::vector<BoundLimits>& limits);

// Where an agent's time went, in simulated seconds, from its mission states (AgentReport::modes)
// up to the end of the run. A pick-up attempt runs from entering servo to leaving verify_grasp:
// it counts as servo + grasp (grasp, verify_grasp) when it ends in deliver, and wholly as
// failed_grasps, with the recover that follows, when it ends in recover; an approach given up
// (back to explore) counts as servo.
struct TimeBudget {
  double sweep_s = 0.0;          // explore
  double servo_s = 0.0;          // approach and centring of attempts that succeeded or were given up
  double grasp_s = 0.0;          // grasp and verify of attempts that succeeded
  double failed_grasps_s = 0.0;  // attempts that ended in recover, and the recovering
  double deliver_s = 0.0;        // deliver, release
  double take_off_land_s = 0.0;  // take_off, return, land
  double idle_s = 0.0;           // idle, paused, landed (before the end of the run)
  double total() const {
    return sweep_s + servo_s + grasp_s + failed_grasps_s + deliver_s + take_off_land_s + idle_s;
  }
};
TimeBudget ComputeTimeBudget(const std::vector<std::pair<double, std::string>>& modes, double end_s);

struct AgentReport {
  std::string id;
  int delivered = 0;
  int failed_grasps = 0;
  double distance_m = 0.0;
  double estimation_rmse_m = 0.0;
  std::string final_mode;
  // The last operator command it answered (MissionStatus.command_*), e.g. "operator #3",
  // "accepted: explore -> return"; empty: none.
  std::string last_command, last_command_result;
  std::vector<Eigen::Vector3d> path;      // truth, sampled at 1 Hz (for the plot)
  std::vector<std::pair<double, std::string>> modes;  // (t, state) at each change of state
  TimeBudget time_budget;                 // from modes, to the end of the run
  // The FCU's offboard-loss failsafe (direct: FcuFailsafe; --fcu px4: the emulated PX4's):
  // times it took the vehicle, and times the stack got it back.
  int fcu_failsafes = 0;
  int fcu_resumptions = 0;
  // Samples its container's readers dropped because they failed their type's check
  // (magpie/runtime/guarded_type.hpp), per topic, with the last reason. In-process runs only.
  uint64_t rejected_samples = 0;
  std::vector<std::string> rejections;  // "rt/mav1/odometry: 3001 (last: field pose.pose.position.x is nan)"
  // With security on: remote participants its DDS Security refused at authentication, and how
  // often it did (runtime::Context::unauthenticated_participants). In-process runs only.
  int unauthenticated_participants = 0;
  uint64_t authentication_failures = 0;
};

// A scenario `intruder` (sim/mission/src/intruders.hpp): what it tried and what it achieved,
// counted on its side.
struct IntruderReport {
  std::string name;    // intruder1, ...
  std::string kind;    // no_certificate | foreign_certificate | other_agent | forged_permissions
  std::string target;  // agent id
  double start_s = 0.0, end_s = 0.0;  // simulated
  double wall_s = 0.0;                // wall time it was trying
  uint64_t images_read = 0;           // of the target's camera
  uint64_t samples_sent = 0;          // AgentState, attitude commands, gripper pulses
  int readers_reached = 0;            // most readers any of its writers was matched with at once
  int writers_reached = 0;            // most writers its camera reader was matched with at once
  std::vector<std::string> refused;   // endpoints its own participant refused to create
};

struct ObjectReport {
  int id = 0;
  std::string color, kind;
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  Eigen::Vector2d final = Eigen::Vector2d::Zero();
  bool delivered = false;
};

// An operator command of the scenario (events: operator_command) and each addressed agent's
// answer: its first MissionStatus that carries the command.
struct CommandReport {
  double t_s = 0.0;            // sent (simulated time)
  std::string command;         // start | pause | resume | return_and_land | land
  std::string target;          // empty: every agent
  uint32_t sequence = 0;       // MissionCommand.sequence_number (issuer "ground")
  struct Answer {
    std::string agent;
    double delay_s = -1.0;     // from sending to the answer (simulated), < 0: never answered
    std::string result;        // MissionStatus.command_result
    std::string state;         // the agent's state in that MissionStatus
  };
  std::vector<Answer> answers;
};

struct MissionReport {
  std::string scenario;
  uint64_t seed = 0;
  std::string outcome;                    // all_delivered | time_limit | aborted | interrupted
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  int objects_total = 0;
  int objects_delivered = 0;
  int collisions = 0;
  int crashes = 0;
  std::vector<std::string> incidents;     // "t s: agent: what" for each collision and crash
  std::vector<std::string> takeovers;     // "t s: agent: team: ... lost; taking over ..." notes
  std::vector<CommandReport> commands;    // the scenario's operator commands
  int faulty_members = 0;                 // the scenario's faulty_member events (participants)
  uint64_t faulty_samples = 0;            // what they sent
  double lower_bound_s = 0.0;             // ComputeLowerBound for this scenario and split
  double efficiency = 0.0;                // lower_bound_s / sim_time_s when all_delivered, else 0
  std::vector<IntruderReport> intruders;  // the scenario's intruder events
  // WiFi emulation: what was asked, and (in-process runs) what the agents' readers counted.
  struct Link {
    bool enabled = false;
    double loss = 0.0, latency_ms = 0.0;
    int outages = 0;
    bool counted = false;  // counters known (in-process; --processes: in each container's log)
    uint64_t samples = 0, lost = 0, retried = 0, delayed = 0;
  } link;
  double min_separation_m = 0.0;          // between airborne vehicles' centres, over the run
  std::vector<AgentReport> agents;
  std::vector<ObjectReport> objects;
  std::vector<std::pair<double, double>> separation;  // (t, min separation at t), 1 Hz
  std::vector<std::vector<Eigen::Vector2d>> regions;  // as the agents split the arena
  std::vector<Eigen::Vector2d> boundary;
  Eigen::Vector2d drop_center = Eigen::Vector2d::Zero(), drop_size = Eigen::Vector2d::Zero();
  std::vector<TraceSample> trace;         // MissionRunOptions::trace_first_agent

  std::string ToJson() const;
};

// A team keystore for `agent_ids` in `keystore` (bringup/security/make_keystore.sh, its output in
// `log_file`), unless one is there already (then it is used as it is). False with *error.
bool PrepareKeystore(const std::string& keystore, const std::vector<std::string>& agent_ids,
                     const std::string& log_file, std::string* error);
// Runs the mission; false with *error (one line) on a configuration problem.
bool RunMission(const MissionRunOptions& options, MissionReport* report, std::string* error);
// The arena with regions, agent paths, objects (delivered/missed), the drop box and a strip of
// minimum separation over time.
bool WriteMissionPlot(const MissionReport& report, const std::string& path, std::string* error);

}  // namespace magpie::sim
