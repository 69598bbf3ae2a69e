// The closed-loop scenarios of the eval tool and the tests, on the simulator's vehicle model.
#pragma once

#include <vector>

#include "closed_loop.hpp"

namespace magpie::control {

struct TimeSeries {
  std::vector<double> t_s;
  std::vector<double> value;
};

struct StepResult {
  double overshoot_pct = 0.0;  // max excursion beyond the 2 m step, % of the step
  double settle_s = 0.0;       // last time outside +-5 % (0.1 m) of the goal, after the step
  double final_error_m = 0.0;
  double max_roll_cmd_rad = 0.0, max_pitch_cmd_rad = 0.0;
  double min_thrust_cmd_n = 0.0, max_thrust_cmd_n = 0.0;
  TimeSeries x_m;
};
// Hover at (0,0,2), step the reference by step_m along x at t = 1 s, fly 9 s more.
StepResult RunStep(const PositionControllerOptions& options, double step_m = 2.0);

struct OffsetResult {
  double offset_error_m = 0.0;  // mean |p - p_ref| over the last 3 s
  Eigen::Vector3d f_ext_n = Eigen::Vector3d::Zero();  // final estimate
  double max_roll_cmd_rad = 0.0, max_pitch_cmd_rad = 0.0;
  double min_thrust_cmd_n = 0.0, max_thrust_cmd_n = 0.0;
};
// Hover at (0,0,2) for 20 s with payload_fraction * mass extra and wind_W_mps; optional white
// odometry noise (seeded).
OffsetResult RunOffset(const PositionControllerOptions& options, double payload_fraction,
                       const Eigen::Vector3d& wind_W_mps, double duration_s = 20.0,
                       double position_noise_m = 0.0, double velocity_noise_mps = 0.0);

struct SameGoalResult {
  double min_separation_m = 0.0;
  double winner_goal_error_m = 0.0;  // final distance of the higher-priority MAV to the goal
  double loser_final_distance_m = 0.0;  // final distance of the lower-priority MAV to the winner
  TimeSeries separation_m;
};
// Two MAVs 6 m apart sent to the same point (the paper's Fig. "collision"); agent 1 has priority
// 1, agent 2 priority 0. `avoidance` false is the negative control.
SameGoalResult RunSameGoal(PositionControllerOptions options, bool avoidance,
                           double duration_s = 15.0);

struct CrossingResult {
  double min_separation_m = 0.0;
  double max_goal_error_m = 0.0;  // worst final distance to the goal corner
  TimeSeries separation_m;
};
// Four MAVs at the corners of a 6 m square swap diagonally through the centre.
CrossingResult RunCrossing(PositionControllerOptions options, bool avoidance,
                           double duration_s = 20.0);

// Static obstacles: a 10 m tall box (the wall x = 4 m, y in [-2, 2]) and the reference of one
// mission mode next to or through it. The obstacle is only a constraint of the controller (the
// harness has no world contact): min_clearance_m below the vehicle's collision radius
// (sim::MulticopterParams::collision_radius_m, 0.5 m) is a collision.
enum class StaticCase {
  kSweepThrough,   // sweep / transit: a max-speed carrot at 8 m straight through the box
  kServoBeside,    // servo: a goal moving at 5 km/h (1.39 m/s) 0.3 m from the wall, at 2 m
  kDescentBeside,  // grasp descent / landing: a trajectory from 8 m to 0.3 m, 0.3 m from the wall
};
const char* ToString(StaticCase c);
struct StaticResult {
  double min_clearance_m = 0.0;  // smallest distance of the vehicle centre to any box
  double min_z_m = 0.0;
  bool crashed = false;          // the vehicle model crashed (ground impact, tilt)
  double static_hard_fraction = 0.0;  // of the ticks with static constraints in the QP, those
                                      // where they were hard
  int max_static_boxes_in_qp = 0;
};
// `num_boxes` 1: the box; 5: the box and four 1 m posts along the path (x in [4, 5], 2.5 m
// apart, y = 3.5 .. 11), all within static_range_m of the vehicle at some time. `constraints`
// false is the negative control (enable_static_constraints off). Compute() times of the vehicle
// are recorded in *loop_times_us if given (wall, cpu).
StaticResult RunStaticObstacle(PositionControllerOptions options, StaticCase c, int num_boxes,
                               bool constraints, std::vector<double>* cpu_us = nullptr,
                               std::vector<double>* wall_us = nullptr);

struct SpoofResult {
  double min_z_m = 0.0;  // lowest height of the vehicle
  bool crashed = false;
  double final_z_m = 0.0;
};
// A MAV holding 2 m receives AgentState samples of a "peer" 0.8 m above it, sinking at 1 m/s
// and following it down (a spoofed or faulty broadcast with right of way). `constraints` false is
// the negative control (no ground floor).
SpoofResult RunSpoofedAgentAbove(PositionControllerOptions options, bool constraints,
                                 double duration_s = 10.0);

}  // namespace magpie::control
