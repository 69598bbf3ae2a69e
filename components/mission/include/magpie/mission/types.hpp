// Inputs and outputs of the mission logic (pure data, no DDS). World frame ENU, metres, seconds
// as int64 nanosecond stamps; body frame FLU.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace magpie::mission {

enum class Mode : uint8_t {
  kIdle = 0,     // on the ground, waiting for a start command
  kTakeOff,      // climbing to the sweep altitude
  kExplore,      // flying the coverage sweep (resumes where it broke off)
  kServo,        // approaching an object inside the view cone, centring in the ball above it
  kGrasp,        // magnet on, descending onto the object using the current track
  kVerifyGrasp,  // climbing with the object, Hall sensors must keep reporting contact
  kDeliver,      // transit to the drop box with the object
  kRelease,      // magnet off above the drop box
  kRecover,      // after an aborted/failed grasp: magnet off, climb back to the sweep altitude
  kLand,         // descending to the ground
  kLanded,       // on the ground after the mission (start again with a start command)
  kPaused,       // hovering on an operator's pause; resume continues the paused state
  kReturn,       // flying home (the take-off point) at transit altitude, then land
};
const char* ModeName(Mode mode);

// The AgentState/MissionStatus mode code (magpie_msgs AgentState_Constants MODE_*): idle 0,
// take_off 1, explore 2, servo 3, grasp 4, deliver 5, release 6, land 7, landed 8. The wire enum has
// no verify/recover: verify_grasp maps to grasp (4), recover to servo (3); paused 10, return 11.
uint8_t AgentStateModeCode(Mode mode);

// The own vehicle's state estimate (e.g. from state_estimation's Odometry).
struct VehicleState {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();    // m, ENU
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();  // m/s, ENU
  double yaw_rad = 0.0;                              // heading, ENU (0 = east, CCW)
};

// One tracked object (from object_tracking's ObjectTracks; ids are per agent).
struct TrackedObject {
  uint32_t track_id = 0;
  int64_t stamp_ns = 0;                              // time of the estimate
  Eigen::Vector3d p_WO = Eigen::Vector3d::Zero();    // m, ENU (z = the object's top surface)
  Eigen::Vector3d v_WO_W = Eigen::Vector3d::Zero();  // m/s, ENU
  std::string color;                                 // e.g. "red"
  double time_since_update_s = 0.0;  // since the last associated detection (ObjectTrack field):
                                     // the object was last seen at stamp - this
  double turn_rate_radps = 0.0;  // rate of change of the velocity's heading, ENU (+ = left),
                                 // estimated by ObjectMemory from successive tracks (the
                                 // tracker's model is constant velocity); 0 = straight
};

struct GripperState {
  int64_t stamp_ns = 0;
  int hall_contacts = 0;   // Hall sensors (of 4) whose flux change indicates ferrous contact
  bool contact = false;    // contact as inferred by the gripper component (GripperState.contact);
                           // contact = this || hall_contacts >= min_hall_contacts
  bool magnet_on = false;  // EPM state as last switched
};

struct BatteryState {
  int64_t stamp_ns = 0;
  double voltage_v = 0.0;
};

// The object an agent announces in its AgentState. Track ids are per agent, so the object is
// named by world position and colour.
struct Claim {
  bool active = false;
  Eigen::Vector3d p_WO = Eigen::Vector3d::Zero();  // m, ENU
  std::string color;
  double priority = 0.0;  // lower is better: horizontal distance agent-object at claim time, m
  bool carrying = false;  // the agent holds the object (beats every other claim)
};

// Another agent's AgentState, as far as the mission needs it.
struct PeerState {
  std::string agent_id;
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Claim claim;
  // Region takeover (takeover.hpp): its team index (-1: unknown), its own sweep's progress and
  // whether it is on the ground (landed / idle).
  int team_index = -1;
  uint32_t sweep_next_index = 0;
  uint32_t sweep_waypoints = 0;
  uint32_t sweep_end = 0;  // its own sweep ends here (a helper sweeps the rest)
  bool on_ground = false;
  // Its help offer (takeover.hpp): it sweeps [help_begin, end) of member help_region's own plan
  // and has flown up to help_next; help_region -1: none.
  int help_region = -1;
  uint32_t help_begin = 0;
  uint32_t help_next = 0;
  double help_begin_fraction = 0.0;  // the offer starts inside the leg into help_begin
  double sweep_end_fraction = 0.0;   // its own sweep ends inside the leg into sweep_end
};

// Commands, from the component's start logic or an operator (MissionCommand). The values match
// magpie_msgs MissionCommand_Constants COMMAND_*. What each does in every state: docs/mission.md
// "Operator commands"; a command that does not apply is a counted, logged no-op.
enum class Command : uint8_t {
  kNone = 0,
  kStart = 1,          // take off and run the mission; a no-op while flying
  kPause = 2,          // hover where it is (keeps the magnet and the claim); a no-op on the ground
  kResume = 3,         // continue the paused state where it stopped; a no-op unless paused
  kReturnAndLand = 4,  // finish a delivery in hand, fly home at transit altitude, land there
  kLand = 5,           // land now (overrides delivering); a no-op while landing or on the ground
};
const char* CommandName(Command command);

// An operator's command as the logic sees it (after CommandFilter): who sent it, for the status.
struct OperatorCommand {
  Command command = Command::kNone;
  std::string issuer;
  uint32_t sequence = 0;
};

// The pre-flight checks' report (magpie_msgs/PreflightStatus), as received.
struct PreflightState {
  int64_t stamp_ns = 0;       // when it arrived (the Clock's time)
  bool ok = false;
  std::string first_failure;  // the first failed check ("imu: nothing for 1.0 s, needs >= 100 Hz")
  int failures = 0;
};

struct MissionInputs {
  int64_t stamp_ns = 0;  // now (the Clock's time)
  bool has_vehicle = false;
  VehicleState vehicle;
  std::vector<TrackedObject> tracks;  // the latest ObjectTracks (all tracks currently alive)
  bool has_gripper = false;
  GripperState gripper;
  bool has_battery = false;
  BatteryState battery;
  std::vector<PeerState> peers;  // latest AgentState of each other agent
  // The pre-flight checks' newest report (rt/<a>/preflight/status), when one arrived this tick.
  bool has_preflight = false;
  PreflightState preflight;
  Command command = Command::kNone;       // handled first (e.g. the automatic start)
  std::vector<OperatorCommand> operator_commands;  // then these, in order
};

struct ReferencePoint {
  double t_s = 0.0;                               // s after the reference's stamp
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m, ENU, body (B) position
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // m/s, ENU
};

struct PositionReference {
  bool valid = false;  // false: send nothing (on the ground)
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m, ENU, body (B) position reference
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // m/s, ENU, feed-forward velocity
  double yaw_rad = 0.0;
  double max_speed_mps = 0.0;  // approach speed limit (PositionReference.max_speed), 0 = none
  // Optional short-horizon trajectory (PositionReference.trajectory): when set, the controller
  // follows it instead of extrapolating p_W + v_W t (and applies no max_speed carrot). Its
  // first point is p_W, v_W at t_s = 0; increasing t_s.
  std::vector<ReferencePoint> trajectory;
};

enum class MagnetCommand : uint8_t { kOff = 0, kOn };

// The pulse requested on this tick; the values match magpie_msgs GripperCommand ACTION_*.
enum class GripperAction : uint8_t {
  kNone = 0,
  kMagnetize = 1,    // switch the EPM on
  kDemagnetize = 2,  // switch the EPM off (release)
  kRemagnetize = 3,  // pulse again while on (strengthens the grip during the descent)
};

struct GripperCommand {
  MagnetCommand magnet = MagnetCommand::kOff;  // the state the EPM should be in
  // Increments each time a pulse is requested; the gripper component fires one EPM pulse in the
  // `magnet` direction per new value (robust to missed ticks).
  uint32_t pulse_seq = 0;
  GripperAction action = GripperAction::kNone;  // the pulse requested on this very tick
};

struct Transition {
  Mode from = Mode::kIdle;
  Mode to = Mode::kIdle;
  std::string reason;
  int64_t stamp_ns = 0;
};

struct MissionStatus {
  Mode mode = Mode::kIdle;
  int64_t mode_since_ns = 0;
  size_t sweep_next_index = 0;  // SweepProgress
  size_t sweep_waypoints = 0;
  size_t sweep_end = 0;         // our own sweep ends here: a helper swept or sweeps the rest
  double sweep_end_fraction = 0.0;   // ... inside the leg into sweep_end (CutPoint)
  double sweep_progress = 0.0;  // next_index / waypoints, [0, 1] (MissionStatus.sweep_progress)
  // Our help offer on a live member's sweep (takeover.hpp): waypoints [help_begin, end) of team
  // member help_region's plan, flown up to help_next; help_region -1: none.
  int help_region = -1;
  size_t help_begin = 0;
  size_t help_next = 0;
  double help_begin_fraction = 0.0;  // the offer starts inside the leg into help_begin
  int objects_known = 0;        // remembered, not delivered, not blacklisted
  int objects_delivered = 0;
  int objects_blacklisted = 0;
  int grasp_failures = 0;       // aborted or failed grasps (all objects)
  int yields = 0;               // objects given up to a better claim
  uint64_t claims_discredited = 0;  // peers' claims that stopped counting (ClaimJudge)
  std::string last_discredited;     // why the last one did
  int ignored_commands = 0;     // idempotent no-ops (e.g. start while flying)
  int rejected_inputs = 0;      // non-finite or out-of-range inputs dropped
  int64_t transitions_total = 0;
  std::vector<Transition> recent_transitions;  // oldest first, at most transition_log_size
  // The last operator command and what it did ("accepted: ..." or "ignored: ...").
  OperatorCommand last_command;
  std::string last_command_result;
  int operator_commands = 0;    // operator commands handled (accepted or ignored)
  bool return_pending = false;  // return-and-land waits for the delivery in hand
};

struct MissionOutput {
  Mode mode = Mode::kIdle;
  PositionReference reference;
  GripperCommand gripper;
  Claim claim;           // announce in AgentState (claim.active false: none)
  bool transitioned = false;  // a transition happened this tick
  MissionStatus status;
};

}  // namespace magpie::mission
