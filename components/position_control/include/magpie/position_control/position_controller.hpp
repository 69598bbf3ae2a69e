// Top-level position controller (the library behind the position_control component): NMPC +
// EKF disturbance observer + reactive avoidance of other agents + fallbacks. Call the setters
// whenever data arrives and Compute() at 100 Hz; everything runs on the caller's thread and
// clock (stamps in ns), no allocation-free guarantee but no system calls either.
//
// Priority rule (same-goal conflicts): every agent keeps at least min_distance_m +
// safety_margin_m to every other agent. An agent that is outranked by another one (the other has
// the larger priority, or the same priority and the smaller id) keeps yield_margin_m more. Two
// agents going for the same spot therefore settle with the winner on the spot and the loser
// holding at min_distance_m + safety_margin_m + yield_margin_m from it; the winner's own
// constraint is then inactive, so it is never pushed off its goal.
//
// Fallbacks (ControllerStatus::mode):
//   - NMPC failure or non-finite output: kHoldLastCommand (the last good command) for up to
//     hold_last_command_s, then kHoverFallback (level attitude, hover thrust including the
//     estimated external force) until the solver succeeds again;
//   - odometry older than odometry_timeout_s: kOdometryLostHover (level attitude, hover thrust)
//     for odometry_hover_s, then kOdometryLostHandover (no command: the FCU's failsafe lands
//     on its own estimator) or, with hand_over_on_odometry_loss off, kOdometryLostDescend:
//     open-loop descent (thrust lowered by
//     descend_accel_mps2 * mass until descend_speed_mps would be reached, then hover thrust
//     less the drag at that speed). Open loop, the hover thrust is never more than the nominal
//     model's (mass * g): an external-force estimate made while the state estimate was going
//     bad must not make the "descent" climb (seen in mbzirc2017 seed 17: a MAV hovered 90 s
//     and drifted 170 m downwind).
//     Fresh odometry returns to kNominal with a cold NMPC start.
//
// Static constraints (in every mission mode: the controller does not know the mode): the
// surveyed obstacles (SetStaticObstacles, boxes) within static_range_m are kept at
// static_clearance_m from the vehicle centre at every node, and the ground is a floor on z:
//   allowed = min(ground_z_m + min_height_m, lowest reference node - floor_slack_m)
//   floor   = min(allowed, max(previous floor, z - floor_slack_m))
// The floor only moves down when the plan itself goes lower (a grasp descent, a landing), and
// rises with the vehicle up to min_height_m (a take-off), so nothing but the reference -- no
// agent's constraint, spoofed or real -- can take the vehicle below min_height_m, or below the
// height it has reached. Static constraints outrank agents in the NMPC (nmpc.hpp): when both
// cannot hold, the agent's constraint gives way. The floor restarts when the controller is idle.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "magpie/common/aabb.hpp"
#include "magpie/position_control/agent_filter.hpp"
#include "magpie/position_control/disturbance_observer.hpp"
#include "magpie/position_control/model.hpp"
#include "magpie/position_control/nmpc.hpp"
#include "magpie/position_control/types.hpp"

namespace magpie::control {

struct PositionControllerOptions {
  uint32_t own_id = 0;              // this agent's id (its own broadcast is ignored)
  int32_t own_priority = 0;         // see the priority rule above
  ModelParams model;
  NmpcOptions nmpc;
  DisturbanceObserverOptions observer;
  AgentFilterOptions agents;
  bool enable_disturbance_observer = true;  // off: F_ext = 0 (for tests / negative controls)
  bool enable_avoidance = true;             // off: agents ignored (negative control only!)
  double min_distance_m = 1.0;      // separation to keep to every agent, (0, 20] m
  double safety_margin_m = 0.1;     // added to the constraint for transients/noise, [0, 5] m
  double yield_margin_m = 0.3;      // extra distance an outranked agent keeps, [0, 5] m
  double avoidance_range_m = 8.0;   // agents further away are ignored, (0, 1000] m
  int max_obstacles = 5;            // closest agents used as constraints, [0, 16]
  double yaw_gain_ps = 1.5;         // yaw rate per yaw error, (0, 20] 1/s
  double max_yaw_rate_radps = 1.0;  // (0, 10] rad/s
  double reference_extrapolation_s = 2.0;  // p_W + v_W * t for t up to this, [0, 60] s
  double max_speed_mps = 0.0;       // default approach speed limit, 0 = none, [0, 30] m/s
  // Under a speed limit, goals closer than max_speed * this are handed to the NMPC as they are
  // (no carrot), [0, 5] s. At 0 a small offset's carrot drops its approach velocity to zero
  // within a node, an acceleration reference away from the goal (a steady 0.1-0.2 m lag
  // behind a moving goal).
  double max_speed_direct_s = 0.5;
  // Under a speed limit, the carrot's vertical speed is also kept below this (0 = only the
  // 3D limit), [0, 30] m/s: a servo approach from the sweep altitude is a 6 m step down that
  // the 3D limit alone lets the NMPC dive at full speed, at minimum thrust.
  double max_vertical_speed_mps = 0.0;
  double hold_last_command_s = 0.1;  // solver failure: repeat last good command, [0, 5] s
  double odometry_timeout_s = 0.1;   // odometry older than this is lost, (0, 5] s
  double odometry_hover_s = 1.0;     // level hover before descending, [0, 60] s
  double descend_speed_mps = 0.5;    // open-loop descent speed, (0, 5] m/s
  double descend_accel_mps2 = 0.5;   // acceleration used to reach it, (0, 5] m/s^2
  // After odometry_hover_s without odometry: stop commanding (kOdometryLostHandover) so that
  // the flight controller's offboard-loss failsafe lands on its own estimator (PX4: Hold, then
  // Land). false: the open-loop descent (kOdometryLostDescend), for FCUs without one.
  bool hand_over_on_odometry_loss = true;
  // Static constraints (see above).
  bool enable_static_constraints = true;  // off: ground and map ignored (negative control only!)
  double static_clearance_m = 1.0;  // vehicle centre to any mapped obstacle surface, [0, 20] m
  double static_range_m = 8.0;      // boxes nearer than this to the vehicle are used, (0, 1000] m
  int max_static_boxes = 8;         // nearest boxes used as constraints, [0, 64]
  double ground_z_m = 0.0;          // ground height in W, [-1e4, 1e4] m
  double min_height_m = 1.0;        // floor above the ground outside planned descents, [0, 100] m
  double floor_slack_m = 0.3;       // floor kept this far below the plan's lowest point, [0, 10] m

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct ControlOutput {
  bool publish = true;  // false: send no command (kOdometryLostHandover)
  AttitudeThrustCommand command;
  ControllerStatus status;
};

class PositionController {
 public:
  // Options must be valid (Validate() empty); throws std::invalid_argument otherwise.
  explicit PositionController(const PositionControllerOptions& options);

  // Each returns false (and counts) when the input is rejected.
  bool SetOdometry(const Odometry& odometry);
  bool SetReference(const PositionReference& reference);
  // The latest broadcast of any number of agents (own id ignored); validated at Compute().
  void SetAgentStates(const std::vector<AgentObstacle>& agents);
  // The static obstacle map as boxes in W (e.g. planning::LoadOccupiedBoxes of the surveyed
  // OctoMap); replaces the previous set. Invalid boxes (non-finite, lo > hi) are dropped and
  // counted in ControllerStatus::static_boxes_rejected; returns the number kept.
  size_t SetStaticObstacles(const std::vector<common::Aabb>& boxes);

  ControlOutput Compute(int64_t stamp_ns);

  const PositionControllerOptions& options() const { return options_; }
  // Time from the odometry timing out until the open-loop fallback (hover, then the descent
  // profile above) has come down `height_m`: odometry_hover_s + the acceleration phase +
  // height_m / descend_speed_mps [s].
  double OpenLoopDescentTimeS(double height_m) const;
  const Nmpc& nmpc() const { return nmpc_; }
  const DisturbanceObserver& observer() const { return observer_; }
  // Fault injection (tests, PX4 SYS_FAILURE style): the next `ticks` solves fail.
  void InjectSolverFailures(int ticks) { nmpc_.InjectFailures(ticks); }

 private:
  AttitudeThrustCommand Hover(int64_t stamp_ns) const;
  AttitudeThrustCommand Clamp(AttitudeThrustCommand c) const;
  void BuildReferences(int64_t stamp_ns, const Eigen::Vector3d& p0_W);
  // The ground floor and the nearest boxes for this tick (statics_), after BuildReferences.
  void BuildStatics(const Eigen::Vector3d& p0_W);
  double HoverThrustN() const;

  PositionControllerOptions options_;
  Nmpc nmpc_;
  DisturbanceObserver observer_;
  AgentFilter agent_filter_;

  std::optional<Odometry> odometry_;
  bool odometry_fused_ = false;
  std::optional<PositionReference> reference_;
  std::vector<AgentObstacle> pending_agents_;
  std::vector<AgentObstacle> valid_agents_;
  std::vector<NmpcObstacle> obstacles_;
  std::vector<common::Aabb> static_boxes_;
  NmpcStatic statics_;
  double floor_z_m_ = -std::numeric_limits<double>::infinity();  // the ratchet above
  Eigen::Matrix3Xd p_ref_, v_ref_;

  AttitudeThrustCommand last_command_;   // applied (any mode)
  AttitudeThrustCommand last_good_;      // last NMPC output
  int64_t last_good_stamp_ns_ = 0;
  bool have_good_ = false;
  int64_t last_solve_stamp_ns_ = 0;
  bool solved_before_ = false;
  ControllerStatus status_;
};

}  // namespace magpie::control
