// Closed-loop harness: PositionControllers flying the simulator's vehicle model
// (magpie::sim::Multicopter, a rigid body with its own attitude loop, body-axis drag on the
// air-relative velocity, rotor saturation) in lockstep. Used by the tests and the eval tool; not
// part of the flight library.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "magpie/position_control/position_controller.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::control {

struct ClosedLoopOptions {
  double sim_dt_s = 0.0025;          // vehicle integration step (400 Hz)
  int steps_per_control = 4;         // controller at 100 Hz
  int controls_per_broadcast = 5;    // AgentState broadcast at 20 Hz
  Eigen::Vector3d wind_W_mps = Eigen::Vector3d::Zero();
  double odometry_position_noise_m = 0.0;   // white noise added to odometry (seeded)
  double odometry_velocity_noise_mps = 0.0;
  uint64_t seed = 1;
};

// The simulator vehicle the controllers are tuned for (bringup/config/position_control.yaml).
sim::MulticopterParams DefaultVehicleParams();
// Controller options matching DefaultVehicleParams() (the same values as the YAML file).
PositionControllerOptions DefaultControllerOptions();

struct LoopAgent {
  uint32_t id = 0;
  std::unique_ptr<sim::Multicopter> vehicle;
  std::unique_ptr<PositionController> controller;
  PositionReference reference;
  double payload_mass_kg = 0.0;
  ControlOutput last;
  double max_abs_roll_cmd_rad = 0.0, max_abs_pitch_cmd_rad = 0.0;
  double max_thrust_cmd_n = 0.0, min_thrust_cmd_n = 1e9;
};

class ClosedLoop {
 public:
  explicit ClosedLoop(const ClosedLoopOptions& options);

  // Adds an agent hovering at p0 (in the air), its reference set to hold p0 unless changed.
  LoopAgent& AddAgent(uint32_t id, int32_t priority, const Eigen::Vector3d& p0,
                      PositionControllerOptions options);
  std::vector<std::unique_ptr<LoopAgent>>& agents() { return agents_; }

  // Runs for duration_s; on_tick(t_s) is called after every control tick.
  void Run(double duration_s, const std::function<void(double)>& on_tick = nullptr);

  double time_s() const { return 1e-9 * static_cast<double>(stamp_ns_); }
  int64_t stamp_ns() const { return stamp_ns_; }
  // Smallest distance between any two agents now.
  double MinSeparation() const;
  // Durations of the Compute() calls of agent `index` so far [us], wall clock and this
  // thread's CPU time (for the eval tool only; -1 records nothing).
  const std::vector<double>& compute_wall_us() const { return compute_wall_us_; }
  const std::vector<double>& compute_cpu_us() const { return compute_cpu_us_; }
  void set_record_compute_times(int index) { record_index_ = index; }

 private:
  ClosedLoopOptions options_;
  std::vector<std::unique_ptr<LoopAgent>> agents_;
  int64_t stamp_ns_ = 0;
  int64_t ticks_ = 0;
  std::mt19937_64 rng_;
  std::vector<double> compute_wall_us_, compute_cpu_us_;
  int record_index_ = -1;
};

}  // namespace magpie::control
