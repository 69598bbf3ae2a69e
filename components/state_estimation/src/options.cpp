#include <cmath>
#include <sstream>
#include <string>

#include "magpie/state_estimation/options.hpp"

namespace magpie::estimation {
namespace {

// Checks lo < v <= hi (open_low) or lo <= v <= hi; returns a message naming the field if not.
std::string Range(const std::string& name, double v, double lo, double hi, bool open_low) {
  const bool ok = std::isfinite(v) && (open_low ? v > lo : v >= lo) && v <= hi;
  if (ok) return {};
  std::ostringstream out;
  out << "EstimatorOptions." << name << " = " << v << " must be in " << (open_low ? "(" : "[") << lo
      << ", " << hi << "]";
  return out.str();
}

}  // namespace

std::string EstimatorOptions::Validate() const {
  const double kPi = 3.14159265358979323846;
  std::string e;
  auto check = [&e](const std::string& msg) {
    if (e.empty()) e = msg;
  };
  for (int i = 0; i < 3; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    check(Range("p_BA" + idx, p_BA[i], -5.0, 5.0, false));
    check(Range("p_BV" + idx, p_BV[i], -5.0, 5.0, false));
  }
  if (!q_BV.coeffs().allFinite() || std::abs(q_BV.norm() - 1.0) > 1e-6) {
    check("EstimatorOptions.q_BV must be a unit quaternion");
  }
  check(Range("gravity_mps2", gravity_mps2, 9.7, 9.9, true));
  check(Range("accel_noise_density", accel_noise_density, 0.0, 1.0, true));
  check(Range("gyro_noise_density", gyro_noise_density, 0.0, 0.1, true));
  check(Range("accel_bias_random_walk", accel_bias_random_walk, 0.0, 0.1, true));
  check(Range("gyro_bias_random_walk", gyro_bias_random_walk, 0.0, 0.01, true));
  check(Range("vio_position_drift", vio_position_drift, 0.0, 1.0, true));
  check(Range("vio_yaw_drift", vio_yaw_drift, 0.0, 0.1, true));
  check(Range("init_accel_window_s", init_accel_window_s, 0.0, 2.0, true));
  check(Range("init_max_accel_deviation", init_max_accel_deviation, 0.0, 5.0, true));
  check(Range("init_max_rate", init_max_rate, 0.0, 2.0, true));
  check(Range("init_mag_max_age_s", init_mag_max_age_s, 0.0, 5.0, true));
  check(Range("init_velocity_sigma", init_velocity_sigma, 0.0, 10.0, true));
  check(Range("init_roll_pitch_sigma", init_roll_pitch_sigma, 0.0, 1.0, true));
  check(Range("init_yaw_sigma", init_yaw_sigma, 0.0, 3.2, true));
  check(Range("init_accel_bias_sigma", init_accel_bias_sigma, 0.0, 5.0, true));
  check(Range("init_gyro_bias_sigma", init_gyro_bias_sigma, 0.0, 1.0, true));
  check(Range("buffer_duration_s", buffer_duration_s, 0.05, 10.0, false));
  check(Range("max_future_s", max_future_s, 0.0, 1.0, false));
  check(Range("imu_max_gap_s", imu_max_gap_s, 0.0, 1.0, true));
  check(Range("imu_restart_gap_s", imu_restart_gap_s, imu_max_gap_s, 60.0, true));
  check(Range("imu_max_accel", imu_max_accel, 0.0, 1000.0, true));
  check(Range("imu_max_rate", imu_max_rate, 0.0, 100.0, true));
  check(Range("max_position_m", max_position_m, 0.0, 1e7, true));
  check(Range("max_velocity_mps", max_velocity_mps, 0.0, 1000.0, true));
  check(Range("quaternion_norm_tolerance", quaternion_norm_tolerance, 0.0, 0.1, true));
  check(Range("max_variance", max_variance, 0.0, 1e8, true));
  if (gnss_min_fix_type == GnssFixType::kNoFix) {
    check("EstimatorOptions.gnss_min_fix_type must be kSingle, kRtkFloat or kRtkFixed");
  }
  check(Range("gnss_min_sigma_fixed_m", gnss_min_sigma_fixed_m, 0.0, 10.0, false));
  check(Range("gnss_min_sigma_float_m", gnss_min_sigma_float_m, 0.0, 10.0, false));
  check(Range("gnss_min_sigma_single_m", gnss_min_sigma_single_m, 0.0, 100.0, false));
  check(Range("gnss_gate_chi2", gnss_gate_chi2, 0.0, 1e4, true));
  check(Range("gnss_timeout_s", gnss_timeout_s, 0.0, 60.0, true));
  check(Range("gnss_recovery_time_s", gnss_recovery_time_s, 0.0, 600.0, true));
  check(Range("gnss_recovery_max_spread_m", gnss_recovery_max_spread_m, 0.0, 100.0, true));
  check(Range("vio_gate_chi2", vio_gate_chi2, 0.0, 1e4, true));
  check(Range("vio_timeout_s", vio_timeout_s, 0.0, 60.0, true));
  check(Range("vio_window_s", vio_window_s, 0.0, 60.0, true));
  check(Range("vio_window_min_samples", vio_window_min_samples, 1, 1000, false));
  check(Range("vio_divergence_nis_ratio", vio_divergence_nis_ratio, 1.0, 1000.0, true));
  check(Range("vio_recovery_s", vio_recovery_s, 0.0, 60.0, false));
  check(Range("vio_min_position_sigma_m", vio_min_position_sigma_m, 0.0, 1.0, false));
  check(Range("vio_min_rotation_sigma_rad", vio_min_rotation_sigma_rad, 0.0, 1.0, false));
  check(Range("mag_declination_rad", mag_declination_rad, -kPi, kPi, false));
  check(Range("mag_heading_sigma_rad", mag_heading_sigma_rad, 0.0, 3.2, true));
  check(Range("mag_gate_chi2", mag_gate_chi2, 0.0, 1e4, true));
  check(Range("mag_min_horizontal", mag_min_horizontal, 0.0, 1.0, true));
  if (mag_min_horizontal >= 1.0) check("EstimatorOptions.mag_min_horizontal must be < 1");
  check(Range("max_position_sigma_m", max_position_sigma_m, 0.0, 1e4, true));
  return e;
}

}  // namespace magpie::estimation
