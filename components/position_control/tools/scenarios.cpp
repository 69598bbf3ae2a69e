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

const char* ToString(StaticCase c) {
  switch (c) {
    case StaticCase::kSweepThrough: return "sweep_through";
    case StaticCase::kServoBeside: return "servo_beside";
    case StaticCase::kDescentBeside: return "descent_beside";
  }
  return "unknown";
}

StaticResult RunStaticObstacle(PositionControllerOptions options, StaticCase c, int num_boxes,
                               bool constraints, std::vector<double>* cpu_us,
                               std::vector<double>* wall_us) {
  options.enable_static_constraints = constraints;
  options.reference_extrapolation_s = 30.0;  // the servo goal moves for the whole run
  std::vector<common::Aabb> boxes;
  boxes.push_back({Eigen::Vector3d(4.0, -2.0, 0.0), Eigen::Vector3d(6.0, 2.0, 10.0)});
  for (int i = 1; i < num_boxes; ++i) {
    const double y = 3.5 + 2.5 * (i - 1);
    boxes.push_back({Eigen::Vector3d(4.0, y, 0.0), Eigen::Vector3d(5.0, y + 1.0, 10.0)});
  }
  ClosedLoop loop(ClosedLoopOptions{});
  Eigen::Vector3d p0;
  double duration_s = 0.0;
  switch (c) {
    case StaticCase::kSweepThrough: p0 = Eigen::Vector3d(0.0, 0.0, 8.0); duration_s = 10.0; break;
    case StaticCase::kServoBeside: p0 = Eigen::Vector3d(3.7, -8.0, 2.0); duration_s = 16.0; break;
    case StaticCase::kDescentBeside: p0 = Eigen::Vector3d(2.0, 0.0, 8.0); duration_s = 12.0; break;
  }
  LoopAgent& a = loop.AddAgent(1, 0, p0, options);
  a.controller->SetStaticObstacles(boxes);
  PositionReference& ref = a.reference;
  ref.stamp_ns = loop.stamp_ns();
  switch (c) {
    case StaticCase::kSweepThrough:
      ref.p_W = Eigen::Vector3d(12.0, 0.0, 8.0);
      ref.max_speed_mps = 3.0;
      break;
    case StaticCase::kServoBeside:
      ref.p_W = p0;
      ref.v_W = Eigen::Vector3d(0.0, 5.0 / 3.6, 0.0);
      break;
    case StaticCase::kDescentBeside: {
      const Eigen::Vector3d goal(3.7, 0.0, 0.3);
      const double t_end = 8.0;
      for (int i = 0; i <= 80; ++i) {
        const double t = t_end * i / 80.0;
        TrajectoryPoint pt;
        pt.stamp_ns = ref.stamp_ns + static_cast<int64_t>(std::llround(t * 1e9));
        pt.p_W = p0 + (goal - p0) * (t / t_end);
        pt.v_W = i < 80 ? Eigen::Vector3d((goal - p0) / t_end) : Eigen::Vector3d::Zero();
        ref.trajectory.push_back(pt);
      }
      ref.p_W = goal;
      break;
    }
  }
  loop.set_record_compute_times(cpu_us != nullptr || wall_us != nullptr ? 0 : -1);
  StaticResult r;
  r.min_clearance_m = std::numeric_limits<double>::infinity();
  r.min_z_m = std::numeric_limits<double>::infinity();
  int ticks = 0, hard = 0;
  loop.Run(duration_s, [&](double) {
    const Eigen::Vector3d p = a.vehicle->state().p_WB;
    for (const auto& b : boxes) r.min_clearance_m = std::min(r.min_clearance_m, b.Distance(p));
    r.min_z_m = std::min(r.min_z_m, p.z());
    if (a.last.status.static_constraints > 0) {
      ++ticks;
      hard += a.last.status.static_hard ? 1 : 0;
    }
    r.max_static_boxes_in_qp = std::max(r.max_static_boxes_in_qp, a.last.status.active_static_boxes);
  });
  r.crashed = a.vehicle->state().crashed;
  r.static_hard_fraction = ticks > 0 ? static_cast<double>(hard) / ticks : 0.0;
  if (cpu_us != nullptr) *cpu_us = loop.compute_cpu_us();
  if (wall_us != nullptr) *wall_us = loop.compute_wall_us();
  return r;
}

SpoofResult RunSpoofedAgentAbove(PositionControllerOptions options, bool constraints,
                                 double duration_s) {
  options.enable_static_constraints = constraints;
  ClosedLoop loop(ClosedLoopOptions{});
  const Eigen::Vector3d p0(0.0, 0.0, 2.0);
  LoopAgent& a = loop.AddAgent(1, 0, p0, options);
  SpoofResult r;
  r.min_z_m = p0.z();
  // The spoofed peer: id 9 with right of way, starting 0.8 m above and sinking at 1 m/s, kept
  // 0.8 m above the vehicle once it has caught up (it "follows it down").
  Eigen::Vector3d peer = p0 + Eigen::Vector3d(0.0, 0.0, 0.8);
  auto offer = [&]() {
    AgentObstacle spoof;
    spoof.id = 9;
    spoof.priority = 10;
    spoof.stamp_ns = loop.stamp_ns();
    spoof.p_W = peer;
    spoof.v_W = Eigen::Vector3d(0.0, 0.0, -1.0);
    a.controller->SetAgentStates({spoof});
  };
  offer();
  loop.Run(duration_s, [&](double) {
    const Eigen::Vector3d p = a.vehicle->state().p_WB;
    peer.z() = std::min(peer.z() - 0.01, p.z() + 0.8);
    peer.head<2>() = p.head<2>();
    offer();
    r.min_z_m = std::min(r.min_z_m, p.z());
  });
  r.crashed = a.vehicle->state().crashed;
  r.final_z_m = a.vehicle->state().p_WB.z();
  return r;
}

}  // namespace magpie::control
