// Scenario files: the arena, agents, objects, obstacles, environment and model options of one
// simulated run, read from YAML and validated strictly. Every key is documented in
// docs/scenarios.md. Errors name the file, the line, the key path (e.g. `objects[3].diameter_m`)
// and what was expected; unknown keys are errors.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magpie/common/geodesy.hpp"
#include "magpie/sim/battery.hpp"
#include "magpie/sim/geometry2d.hpp"
#include "magpie/sim/gripper.hpp"
#include "magpie/sim/multicopter.hpp"
#include "magpie/sim/objects.hpp"
#include "magpie/sim/obstacles.hpp"
#include "magpie/sim/sensors.hpp"
#include "magpie/sim/wind.hpp"

namespace magpie::sim {

// Downward camera mounting (the renderer's extrinsics), body to camera optical frame.
struct CameraMountOptions {
  Eigen::Vector3d p_BC_m{0.10, 0.0, -0.10};  // optical centre in B [m]
  // Rotation of the optical frame C (z along the view, x right, y down in the image) in B as
  // roll/pitch/yaw of R_BC relative to the nadir mounting: image up = body forward (+x),
  // image right = body right (-y), view = body -z. Zero = exactly nadir.
  Eigen::Vector3d rpy_offset_rad = Eigen::Vector3d::Zero();

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("p_BC_m", p_BC_m);
    v("rpy_offset_rad", rpy_offset_rad);
  }
  Eigen::Isometry3d T_BC() const;
};

struct AgentSpec {
  std::string id;                                   // e.g. "mav1"; [A-Za-z0-9_]+, unique
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // CoM start; z <= contact height: landed
  double start_yaw_rad = 0.0;
  MulticopterParams vehicle;
  BatteryOptions battery;
  SensorSuiteOptions sensors;
  GripperOptions gripper;
  CameraMountOptions camera;
};

struct DropZone {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // [m]
  Eigen::Vector2d size{3.0, 3.0};                    // x, y extents [m]
  double height_m = 0.5;                             // box wall height (obstacle-free) [m]
  bool Contains(const Eigen::Vector2d& p) const {
    return ((p - center).cwiseAbs().array() <= 0.5 * size.array()).all();
  }
};

// Faults scheduled in the scenario (`events:`).
struct ScenarioEvent {
  // kKill and kFreeze stop the agent's flight stack (for good / for duration_s): the mission
  // runner applies them (docs/scenarios.md), the World ignores them. kGripperFailure: the
  // agent's gripper ignores every EPM pulse (for duration_s; 0 = for good). kLinkLoss: the
  // agent's team traffic (from and to it) is dropped with probability link_loss for duration_s
  // (the runner hands it to the WiFi emulation of every container).
  // kOperatorCommand: the ground station (the mission runner) publishes a MissionCommand
  // (command: MissionCommand_Constants COMMAND_*) for `agent`, or for every agent (agent -1).
  // kFaultyMember: an extra participant on the team's domain (the mission runner's) sends what
  // a faulty or malicious team member would, from t_s for duration_s (0: to the end); the
  // behaviour is `faulty` and its target `agent` where it has one (docs/scenarios.md).
  // kIntruder: a participant that is not a team member (or abuses a member's keys, `intruder`)
  // tries, from t_s for duration_s, to read `agent`'s camera and to command it (docs/security.md).
  enum class Type { kGpsMode, kGpsJump, kVioOutage, kVioDivergence, kKill, kFreeze,
                    kGripperFailure, kLinkLoss, kOperatorCommand, kFaultyMember, kIntruder };
  enum class Faulty { kClaimAll, kParkedOverDrop, kNanOdometry, kLongAgentId, kTrackFlood };
  // no certificate; a certificate of another team's CA; another agent's genuine enclave; another
  // agent's identity with a grant for everything signed by a permissions CA of its own making.
  enum class Intruder { kNoCertificate, kForeignCertificate, kOtherAgent, kForgedPermissions };
  double t_s = 0.0;
  int agent = 0;  // index into agents; -1: every agent (kOperatorCommand), none (kFaultyMember)
  uint8_t command = 0;                                   // kOperatorCommand
  Faulty faulty = Faulty::kClaimAll;                     // kFaultyMember
  Intruder intruder = Intruder::kNoCertificate;          // kIntruder
  Type type = Type::kGpsMode;
  GpsFixMode gps_mode = GpsFixMode::kFix;                // kGpsMode
  Eigen::Vector3d gps_jump_m = Eigen::Vector3d::Zero();  // kGpsJump
  double link_loss = 1.0;                                // kLinkLoss: (0, 1]
  double duration_s = 0.0;  // kGpsMode: back to fix after this (0 = stays), others: length
};

struct Scenario {
  std::string name;
  std::string source_file;  // where it was read from
  uint64_t seed = 1;
  double time_limit_s = 1200.0;
  double physics_rate_hz = 400.0;                                // integration rate, [200, 2000]
  common::GeodeticPoint geodetic_origin{24.4175, 54.4390, 0.0};  // of W (ENU)
  Polygon2d boundary;                                            // counter-clockwise
  std::vector<Polygon2d> regions;  // optional manual split, one per agent
  DropZone drop_zone;
  std::vector<AgentSpec> agents;
  std::vector<ObjectSpec> objects;          // random ones already placed from the seed
  std::vector<DistractorSpec> distractors;  // camera clutter (random ones placed)
  MovingObjectOptions moving_objects;
  std::vector<BoxObstacle> boxes;
  std::vector<CylinderObstacle> cylinders;
  double octomap_resolution_m = 0.2;
  WindOptions wind;
  std::vector<ScenarioEvent> events;

  int AgentIndex(const std::string& id) const;  // -1 if absent
};

struct ScenarioLoadResult {
  std::optional<Scenario> scenario;
  std::vector<std::string> errors;  // "<file>:<line>: <key path>: <problem>, expected <what>"
  bool ok() const { return scenario.has_value(); }
  std::string ErrorText() const;  // all errors, one per line
};

// Reads and validates a scenario file. `seed_override` (e.g. from --seed) replaces the file's
// seed before random objects are placed.
ScenarioLoadResult LoadScenarioFile(const std::string& path,
                                    std::optional<uint64_t> seed_override = std::nullopt);
// The same from YAML text; `source_name` appears in the error messages.
ScenarioLoadResult LoadScenarioString(const std::string& yaml, const std::string& source_name,
                                      std::optional<uint64_t> seed_override = std::nullopt);

}  // namespace magpie::sim
