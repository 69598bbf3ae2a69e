// Parameters of the global state estimator. Every field: unit, valid range, default.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>

#include "magpie/state_estimation/types.hpp"

namespace magpie::estimation {

struct EstimatorOptions {
  // --- Geometry (lever arms) ---
  Eigen::Vector3d p_BA = Eigen::Vector3d::Zero();  // GNSS antenna in B [m], each |.| <= 5
  Eigen::Vector3d p_BV = Eigen::Vector3d::Zero();  // VIO-tracked frame V in B [m], |.| <= 5
  Eigen::Quaterniond q_BV = Eigen::Quaterniond::Identity();  // orientation of V in B (unit)
  double gravity_mps2 = 9.80665;                             // local gravity [m/s^2], (9.7, 9.9)

  // --- IMU noise (continuous-time densities) ---
  double accel_noise_density = 2.0e-2;     // [m/s^2/sqrt(Hz)], (0, 1]
  double gyro_noise_density = 2.0e-3;      // [rad/s/sqrt(Hz)], (0, 0.1]
  double accel_bias_random_walk = 1.0e-3;  // [m/s^3/sqrt(Hz)], (0, 0.1]
  double gyro_bias_random_walk = 1.0e-4;   // [rad/s^2/sqrt(Hz)], (0, 0.01]

  // --- VIO frame drift (random walk of the O-to-W offset states) ---
  double vio_position_drift = 0.02;  // [m/sqrt(s)], (0, 1]
  double vio_yaw_drift = 2.0e-3;     // [rad/sqrt(s)], (0, 0.1]

  // --- Initialisation ---
  double init_accel_window_s = 0.2;       // accelerometer averaging for roll/pitch [s], (0, 2]
  double init_max_accel_deviation = 0.5;  // | |mean f| - g | allowed at init [m/s^2], (0, 5]
  double init_max_rate = 0.2;             // |mean w| allowed at init [rad/s], (0, 2]
  // Heading from the mean magnetometer direction over the accelerometer window; if no sample
  // at/after the fix has arrived after this long, samples within this age of the fix [s], (0, 5]
  double init_mag_max_age_s = 0.5;
  double init_velocity_sigma = 0.1;     // [m/s], (0, 10]
  double init_roll_pitch_sigma = 0.02;  // [rad], (0, 1]
  double init_yaw_sigma = 0.1;          // [rad], (0, 3.2]
  double init_accel_bias_sigma = 0.1;   // [m/s^2], (0, 5]
  double init_gyro_bias_sigma = 0.01;   // [rad/s], (0, 1]

  // --- Buffer / timing ---
  double buffer_duration_s = 1.0;  // state/IMU history for delayed samples [s], [0.05, 10]
  double max_future_s = 0.1;       // measurement stamps allowed ahead of newest IMU [s], [0, 1]
  double imu_max_gap_s = 0.05;     // longer IMU gaps are counted (still propagated) [s], (0, 1]
  // An IMU gap longer than this (a frozen process, a dead driver) is not integrated: the filter
  // restarts and re-initialises from the next quasi-static window and fix, as at start-up (a
  // 10 s dead-reckoning of the last IMU sample is metres off and gates every fix after it)
  // [s], (imu_max_gap_s, 60]
  double imu_restart_gap_s = 1.0;

  // --- Sanity limits ---
  double imu_max_accel = 16.0 * 9.80665;    // |f_B| limit [m/s^2], (0, 1000]
  double imu_max_rate = 35.0;               // |w_B| limit [rad/s], (0, 100]
  double max_position_m = 1.0e5;            // |p| limit for GNSS/VIO positions [m], (0, 1e7]
  double max_velocity_mps = 100.0;          // |v| limit for VIO velocity [m/s], (0, 1000]
  double quaternion_norm_tolerance = 1e-3;  // | |q| - 1 | limit, (0, 0.1]
  double max_variance = 1.0e4;              // any input variance above this is absurd, (0, 1e8]

  // --- GNSS ---
  GnssFixType gnss_min_fix_type = GnssFixType::kSingle;  // worse fixes rejected (kNoFix)
  double gnss_min_sigma_fixed_m = 0.01;  // per-axis sigma floor for RTK fixed [m], [0, 10]
  double gnss_min_sigma_float_m = 0.10;  // ... for RTK float [m], [0, 10]
  double gnss_min_sigma_single_m = 1.0;  // ... for single point [m], [0, 100]
  double gnss_gate_chi2 = 16.27;         // 3-DoF Mahalanobis gate (99.9 %), (0, 1e4]
  double gnss_timeout_s = 1.0;           // no accepted fix for this long -> GNSS lost [s], (0, 60]
  // Persistent-offset recovery: if every fix for this long was gated out AND those innovations
  // agree with each other (spread below gnss_recovery_max_spread_m), the estimate is what is
  // wrong: the position covariance is reset around the innovation and the fix is fused.
  double gnss_recovery_time_s = 5.0;        // [s], (0, 600]
  double gnss_recovery_max_spread_m = 0.5;  // [m], (0, 100]

  // --- VIO ---
  double vio_gate_chi2 = 22.46;    // 6-DoF pose gate (99.9 %), (0, 1e4]
  double vio_timeout_s = 0.5;      // no VIO sample for this long -> VIO lost (stale) [s]
  double vio_window_s = 1.0;       // window of the innovation-consistency test [s], (0, 60]
  int vio_window_min_samples = 5;  // test only with at least this many samples, [1, 1000]
  // VIO declared divergent when, over the window, the mean NIS exceeds this multiple of its
  // expected value (the DoF) or more than half of the samples were gated out.
  double vio_divergence_nis_ratio = 3.0;  // (1, 1000]
  double vio_recovery_s = 2.0;            // consistent VIO needed before fusing again [s], [0, 60]
  double vio_min_position_sigma_m = 0.005;    // per-axis floor on VIO position sigma [m], [0, 1]
  double vio_min_rotation_sigma_rad = 0.002;  // per-axis floor on VIO rotation sigma [rad], [0,1]
  bool vio_use_velocity = true;               // fuse VIO velocity when the sample has one

  // --- Magnetometer ---
  double mag_declination_rad = 0.0;     // magnetic north east of true north [rad], [-pi, pi]
  double mag_heading_sigma_rad = 0.05;  // heading measurement sigma [rad], (0, 3.2]
  // Fuse heading after initialisation too. Off by default: hard-iron and motor fields bias the
  // heading by a few 10 mrad, constant in time, and a 50 Hz stream treated as white noise then
  // overrides the yaw GNSS+VIO observe (in a GNSS outage this rotates the VIO drift into W).
  bool mag_update_enabled = false;
  double mag_gate_chi2 = 10.83;     // 1-DoF gate (99.9 %), (0, 1e4]
  double mag_min_horizontal = 0.1;  // min horizontal fraction of |m| to use heading, (0, 1)

  // --- Health ---
  double max_position_sigma_m = 3.0;  // any horizontal sigma above -> kDegraded [m], (0, 1e4]

  // Empty when valid, otherwise a message naming the first bad field and its valid range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

}  // namespace magpie::estimation
