#include "scenarios.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::control {
namespace {

template <typename R>
void CopyCommandBounds(const LoopAgent& a, R* r) {
  r->max_roll_cmd_rad = a.max_abs_roll_cmd_rad;
  r->max_pitch_cmd_rad = a.max_abs_pitch_cmd_rad;
  r->min_thrust_cmd_n = a.min_thrust_cmd_n;
  r->max_thrust_cmd_n = a.max_thrust_cmd_n;
}

}  // namespace

StepResult RunStep(const PositionControllerOptions& options, double step_m) {
  ClosedLoop loop(ClosedLoopOptions{});
  const Eigen::Vector3d p0(0.0, 0.0, 2.0);
  LoopAgent& a = loop.AddAgent(1, 0, p0, options);
  loop.Run(1.0);
  a.reference.stamp_ns = loop.stamp_ns();
  a.reference.p_W = p0 + Eigen::Vector3d(step_m, 0.0, 0.0);
  StepResult r;
  const double goal = step_m;
  double max_x = -1e9;
  double last_outside = 0.0;
  loop.Run(9.0, [&](double t) {
    const double x = a.vehicle->state().p_WB.x();
    r.x_m.t_s.push_back(t);
    r.x_m.value.push_back(x);
    max_x = std::max(max_x, x);
    const double err = (a.vehicle->state().p_WB - a.reference.p_W).norm();
    if (err > 0.05 * step_m) last_outside = t - 1.0;
  });
  r.overshoot_pct = std::max(0.0, (max_x - goal) / step_m * 100.0);
  r.settle_s = last_outside;
  r.final_error_m = (a.vehicle->state().p_WB - a.reference.p_W).norm();
  CopyCommandBounds(a, &r);
  return r;
}

OffsetResult RunOffset(const PositionControllerOptions& options, double payload_fraction,
                       const Eigen::Vector3d& wind_W_mps, double duration_s,
                       double position_noise_m, double velocity_noise_mps) {
  ClosedLoopOptions lo;
  lo.wind_W_mps = wind_W_mps;
  lo.odometry_position_noise_m = position_noise_m;
  lo.odometry_velocity_noise_mps = velocity_noise_mps;
  ClosedLoop loop(lo);
  const Eigen::Vector3d p0(0.0, 0.0, 2.0);
  LoopAgent& a = loop.AddAgent(1, 0, p0, options);
  a.payload_mass_kg = payload_fraction * a.vehicle->params().mass_kg;
  double sum = 0.0;
  int n = 0;
  loop.Run(duration_s, [&](double t) {
    if (t > duration_s - 3.0) {
      sum += (a.vehicle->state().p_WB - p0).norm();
      ++n;
    }
  });
  OffsetResult r;
  r.offset_error_m = n > 0 ? sum / n : std::numeric_limits<double>::infinity();
  r.f_ext_n = a.last.status.f_ext_W_n;
  CopyCommandBounds(a, &r);
  return r;
}

SameGoalResult RunSameGoal(PositionControllerOptions options, bool avoidance,
                           double duration_s) {
  options.enable_avoidance = avoidance;
  ClosedLoop loop(ClosedLoopOptions{});
  const Eigen::Vector3d goal(0.0, 0.0, 2.0);
  LoopAgent& winner = loop.AddAgent(1, 1, Eigen::Vector3d(-3.0, 0.0, 2.0), options);
  LoopAgent& loser = loop.AddAgent(2, 0, Eigen::Vector3d(3.0, 0.0, 2.0), options);
  winner.reference.p_W = goal;
  loser.reference.p_W = goal;
  SameGoalResult r;
  r.min_separation_m = loop.MinSeparation();
  loop.Run(duration_s, [&](double t) {
    const double d = loop.MinSeparation();
    r.min_separation_m = std::min(r.min_separation_m, d);
    r.separation_m.t_s.push_back(t);
    r.separation_m.value.push_back(d);
  });
  r.winner_goal_error_m = (winner.vehicle->state().p_WB - goal).norm();
  r.loser_final_distance_m =
      (loser.vehicle->state().p_WB - winner.vehicle->state().p_WB).norm();
  return r;
}

CrossingResult RunCrossing(PositionControllerOptions options, bool avoidance,
                           double duration_s) {
  options.enable_avoidance = avoidance;
  ClosedLoop loop(ClosedLoopOptions{});
  const double h = 3.0;
  const Eigen::Vector3d corners[4] = {{h, h, 2.0}, {-h, h, 2.0}, {-h, -h, 2.0}, {h, -h, 2.0}};
  for (int i = 0; i < 4; ++i) {
    LoopAgent& a = loop.AddAgent(static_cast<uint32_t>(i + 1), 0, corners[i], options);
    a.reference.p_W = corners[(i + 2) % 4];
  }
  CrossingResult r;
  r.min_separation_m = loop.MinSeparation();
  loop.Run(duration_s, [&](double t) {
    const double d = loop.MinSeparation();
    r.min_separation_m = std::min(r.min_separation_m, d);
    r.separation_m.t_s.push_back(t);
    r.separation_m.value.push_back(d);
  });
  for (auto& a : loop.agents()) {
    r.max_goal_error_m =
        std::max(r.max_goal_error_m, (a->vehicle->state().p_WB - a->reference.p_W).norm());
  }
  return r;
}

}  // namespace magpie::control
