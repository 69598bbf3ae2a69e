// Plain data types of the position controller (no DDS). Frames: world W is ENU in metres,
// body B is FLU. Times are int64 nanoseconds on the component's Clock.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::control {

// Own state from state estimation (nav_msgs/Odometry with the twist expressed in W).
struct Odometry {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();    // m
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();  // m/s, in W
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
};

// One sample of a short reference trajectory.
struct TrajectoryPoint {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // m/s
};

// What the mission asks for. Without a trajectory the reference position is extrapolated with
// v_W from stamp_ns (at most PositionControllerOptions::reference_extrapolation_s), so v_W = 0
// means "hold p_W". With a trajectory (stamps strictly increasing) it is interpolated linearly
// at every NMPC node and held after its last point.
struct PositionReference {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // m/s
  double yaw_rad = 0.0;                           // heading about W z, ENU (0 = facing east)
  // Approach speed limit without a trajectory: the NMPC tracks a point moving from the current
  // position towards the reference at this speed. 0 = PositionControllerOptions::max_speed_mps.
  double max_speed_mps = 0.0;
  std::vector<TrajectoryPoint> trajectory;        // optional, may be empty
};

// Another agent as broadcast in its AgentState.
struct AgentObstacle {
  uint32_t id = 0;
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // m/s
  int32_t priority = 0;  // larger wins; ties are broken by the smaller id winning
};

// Output to the attitude controller / flight controller (shared semantic with the simulator):
// roll/pitch are ZYX Euler angles of B in W (positive pitch accelerates towards +x, positive
// roll towards -y), yaw rate about W z, collective thrust along body +z.
struct AttitudeThrustCommand {
  int64_t stamp_ns = 0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rate_radps = 0.0;
  double thrust_n = 0.0;
};

enum class ControlMode : uint8_t {
  kIdle = 0,               // no odometry or no reference yet: zero thrust, nothing armed
  kNominal = 1,            // NMPC output
  kHoldLastCommand = 2,    // solver failed: repeating the last good command
  kHoverFallback = 3,      // solver failed for longer than hold: level attitude, hover thrust
  kOdometryLostHover = 4,  // odometry older than timeout: level attitude, hover thrust
  kOdometryLostDescend = 5,  // odometry lost for longer: open-loop slow descent
  kOdometryLostHandover = 6,  // odometry lost for longer: no command, the FCU's failsafe lands
};

const char* ToString(ControlMode mode);

// Counters only grow; the rest describes the last Compute().
struct ControllerStatus {
  ControlMode mode = ControlMode::kIdle;
  bool solver_ok = false;       // last NMPC solve converged to a finite solution
  int qp_iterations = 0;        // box-QP iterations of the last tick
  int active_obstacles = 0;     // valid agent obstacles used in the last solve
  bool obstacles_hard = false;  // they were hard QP constraints (false: soft fallback / none)
  double cost = 0.0;            // NMPC Gauss-Newton cost after the step
  double min_predicted_distance_m = 0.0;  // min over horizon and obstacles (inf if none)
  // The plan comes closer than min_distance_m to an agent (soft constraint giving way, e.g. an
  // agent approaching faster than we can escape): a warning for the mission / operator.
  bool separation_violation_predicted = false;
  // Static constraints (ground floor and mapped boxes): how many boxes were in the last solve,
  // whether they (and the floor) were hard, and the smallest predicted margin (m; negative = the
  // plan violates the clearance or the floor; inf without static constraints).
  int active_static_boxes = 0;
  int static_constraints = 0;  // of those and the floor, in the QP (nearer than the activation margin)
  bool static_hard = false;
  double min_static_margin_m = 0.0;
  bool static_violation_predicted = false;
  Eigen::Vector3d f_ext_W_n = Eigen::Vector3d::Zero();  // estimated external force, N
  // Odometry loss: seconds since the odometry timed out (0 while fresh) and the height of the
  // last odometry (world z, m), so the adapter can tell when an open-loop descent has surely
  // reached the ground.
  double odometry_lost_s = 0.0;
  double last_odometry_z_m = 0.0;
  // Counters.
  uint64_t solver_failures = 0;
  uint64_t agents_dropped_stale = 0;    // older than lifespan or too far in the future
  uint64_t agents_dropped_invalid = 0;  // NaN/inf fields or implausible speed
  uint64_t agents_dropped_jump = 0;     // implausible position jump vs the agent's history
  uint64_t odometry_rejected = 0;       // non-finite or non-increasing stamp
  uint64_t references_rejected = 0;     // non-finite or malformed trajectory
  uint64_t observer_frozen_updates = 0;  // observer updates with F_ext held (saturated command)
  uint64_t static_boxes_rejected = 0;    // non-finite or inverted boxes given to the map
};

}  // namespace magpie::control
