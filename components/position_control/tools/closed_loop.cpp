#include "closed_loop.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>

namespace magpie::control {
namespace {

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

}  // namespace

sim::MulticopterParams DefaultVehicleParams() { return sim::MulticopterParams(); }

PositionControllerOptions DefaultControllerOptions() {
  // Identified against sim::Multicopter: mass, attitude time constant/gain of its flight
  // controller model, body drag / mass. Keep in sync with bringup/config/position_control.yaml.
  const sim::MulticopterParams v = DefaultVehicleParams();
  PositionControllerOptions o;
  o.model.mass_kg = v.mass_kg;
  o.model.gravity_mps2 = sim::kGravity;
  o.model.roll_time_constant_s = v.roll_pitch_tau_s;
  o.model.pitch_time_constant_s = v.roll_pitch_tau_s;
  o.model.roll_gain = v.roll_pitch_gain;
  o.model.pitch_gain = v.roll_pitch_gain;
  o.model.drag_coefficients_ps = Eigen::Vector3d(v.drag_coeff_x, v.drag_coeff_y, v.drag_coeff_z) /
                                 v.mass_kg;
  o.nmpc.max_tilt_rad = 0.6;
  o.nmpc.min_thrust_n = 12.0;
  o.nmpc.max_thrust_n = 60.0;
  return o;
}

ClosedLoop::ClosedLoop(const ClosedLoopOptions& options) : options_(options), rng_(options.seed) {}

LoopAgent& ClosedLoop::AddAgent(uint32_t id, int32_t priority, const Eigen::Vector3d& p0,
                                PositionControllerOptions options) {
  auto a = std::make_unique<LoopAgent>();
  a->id = id;
  options.own_id = id;
  options.own_priority = priority;
  sim::MulticopterState s;
  s.p_WB = p0;
  a->vehicle = std::make_unique<sim::Multicopter>(DefaultVehicleParams(), s);
  a->controller = std::make_unique<PositionController>(options);
  a->reference.stamp_ns = stamp_ns_;
  a->reference.p_W = p0;
  agents_.push_back(std::move(a));
  return *agents_.back();
}

double ClosedLoop::MinSeparation() const {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < agents_.size(); ++i) {
    for (size_t j = i + 1; j < agents_.size(); ++j) {
      d = std::min(d, (agents_[i]->vehicle->state().p_WB - agents_[j]->vehicle->state().p_WB)
                          .norm());
    }
  }
  return d;
}

void ClosedLoop::Run(double duration_s, const std::function<void(double)>& on_tick) {
  const int64_t control_ns =
      static_cast<int64_t>(std::llround(options_.sim_dt_s * options_.steps_per_control * 1e9));
  const int64_t end_ns = stamp_ns_ + static_cast<int64_t>(std::llround(duration_s * 1e9));
  std::normal_distribution<double> noise(0.0, 1.0);
  while (stamp_ns_ < end_ns) {
    // Broadcast of every agent's state (what AgentState carries), at a lower rate.
    if (ticks_ % options_.controls_per_broadcast == 0) {
      std::vector<AgentObstacle> states;
      for (const auto& a : agents_) {
        AgentObstacle o;
        o.id = a->id;
        o.stamp_ns = stamp_ns_;
        o.p_W = a->vehicle->state().p_WB;
        o.v_W = a->vehicle->state().v_WB_W;
        o.priority = a->controller->options().own_priority;
        states.push_back(o);
      }
      for (auto& a : agents_) a->controller->SetAgentStates(states);
    }
    for (size_t ai = 0; ai < agents_.size(); ++ai) {
      LoopAgent* a = agents_[ai].get();
      const sim::MulticopterState& s = a->vehicle->state();
      Odometry odom;
      odom.stamp_ns = stamp_ns_;
      odom.p_WB = s.p_WB;
      odom.v_WB_W = s.v_WB_W;
      odom.q_WB = s.q_WB;
      if (options_.odometry_position_noise_m > 0.0) {
        for (int i = 0; i < 3; ++i) odom.p_WB[i] += options_.odometry_position_noise_m * noise(rng_);
      }
      if (options_.odometry_velocity_noise_mps > 0.0) {
        for (int i = 0; i < 3; ++i) {
          odom.v_WB_W[i] += options_.odometry_velocity_noise_mps * noise(rng_);
        }
      }
      a->controller->SetOdometry(odom);
      a->controller->SetReference(a->reference);
      const double c0 = ThreadCpuUs();
      const auto t0 = std::chrono::steady_clock::now();
      a->last = a->controller->Compute(stamp_ns_);
      if (static_cast<int>(ai) == record_index_) {
        compute_wall_us_.push_back(
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                .count());
        compute_cpu_us_.push_back(ThreadCpuUs() - c0);
      }
      const AttitudeThrustCommand& c = a->last.command;
      a->max_abs_roll_cmd_rad = std::max(a->max_abs_roll_cmd_rad, std::abs(c.roll_rad));
      a->max_abs_pitch_cmd_rad = std::max(a->max_abs_pitch_cmd_rad, std::abs(c.pitch_rad));
      a->max_thrust_cmd_n = std::max(a->max_thrust_cmd_n, c.thrust_n);
      a->min_thrust_cmd_n = std::min(a->min_thrust_cmd_n, c.thrust_n);
    }
    for (int i = 0; i < options_.steps_per_control; ++i) {
      for (auto& a : agents_) {
        const AttitudeThrustCommand& c = a->last.command;
        a->vehicle->Step(options_.sim_dt_s, {c.roll_rad, c.pitch_rad, c.yaw_rate_radps, c.thrust_n},
                         options_.wind_W_mps, a->payload_mass_kg);
      }
    }
    stamp_ns_ += control_ns;
    ++ticks_;
    if (on_tick) on_tick(time_s());
  }
}

}  // namespace magpie::control
