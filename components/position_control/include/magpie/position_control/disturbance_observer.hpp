// EKF disturbance observer: estimates the external force on the MAV (wind, payload mass change,
// any model mismatch) from odometry and the applied command, with the NMPC's own model
// (model.hpp). State [p(3) v(3) roll pitch f(3)], f = F_ext / mass_kg a random walk; measurements
// p, v, roll, pitch. The NMPC then predicts with f, which makes hover offset-free.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "magpie/position_control/model.hpp"

namespace magpie::control {

struct DisturbanceObserverOptions {
  double position_std_m = 0.05;       // odometry position noise, (0, 10] m
  double velocity_std_mps = 0.1;      // odometry velocity noise, (0, 10] m/s
  double attitude_std_rad = 0.02;     // odometry roll/pitch noise, (0, 1] rad
  double accel_noise_mps2 = 0.5;      // unmodelled acceleration, (0, 50] m/s^2/sqrt(Hz)
  double attitude_noise_rad = 0.05;   // unmodelled attitude motion, (0, 10] rad/sqrt(s)
  double force_random_walk_n = 5.0;   // F_ext random walk, (0, 1000] N/sqrt(s)
  double initial_force_std_n = 5.0;   // prior on F_ext, (0, 1000] N
  double max_force_n = 30.0;          // |F_ext| is clamped to this, (0, 1000] N
  // Upward F_ext is clamped to this: a vehicle resting on the ground (ground reaction) must not
  // teach the observer that it needs no thrust, [0, 1000] N.
  double max_upward_force_n = 5.0;
  double max_gap_s = 0.5;             // a longer odometry gap resets the filter, (0, 10] s

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

class DisturbanceObserver {
 public:
  DisturbanceObserver(const DisturbanceObserverOptions& options, const ModelParams& params);

  void Reset();
  bool initialized() const { return initialized_; }

  // Propagates with u_applied (the command in effect since the last update: roll_ref, pitch_ref,
  // T = thrust_n / mass_kg) to stamp_ns and fuses the measured x = [p v roll pitch] at yaw.
  // Returns false (state untouched) for non-finite input or a non-increasing stamp.
  // adapt_force false: p, v and attitude are fused but F_ext is held (its gain rows zeroed, no
  // random walk): while the command is saturated the vehicle does not do what the model says
  // (rotors at their limit give the attitude loop priority over the collective), and learning
  // that mismatch as an external force made a MAV fly away (servoing eval, 5 km/h seed 2).
  bool Update(int64_t stamp_ns, const StateVector& measured, double yaw,
              const InputVector& u_applied, bool adapt_force = true);

  // External force in W: specific (m/s^2, what the NMPC uses) and in newtons.
  Eigen::Vector3d force_mps2() const { return x_.tail<3>(); }
  Eigen::Vector3d force_n() const { return params_.mass_kg * x_.tail<3>(); }
  Eigen::Matrix3d force_covariance_n2() const;

 private:
  using Vec = Eigen::Matrix<double, 11, 1>;
  using Mat = Eigen::Matrix<double, 11, 11>;

  DisturbanceObserverOptions options_;
  ModelParams params_;
  bool initialized_ = false;
  int64_t stamp_ns_ = 0;
  Vec x_ = Vec::Zero();
  Mat P_ = Mat::Identity();
};

}  // namespace magpie::control
