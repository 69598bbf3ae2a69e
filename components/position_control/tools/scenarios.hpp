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

}  // namespace magpie::control
