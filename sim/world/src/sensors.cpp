#include "magpie/sim/sensors.hpp"

#include <algorithm>
#include <cmath>

#include "check.hpp"
#include "magpie/sim/battery.hpp"

namespace magpie::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.80665;  // [m/s^2], as magpie/sim/multicopter.hpp

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

void CheckTiming(internal::Checker& c, double rate_hz, double lo, double hi, double phase_s,
                 double latency_s, double max_latency_s) {
  c.Range("rate_hz", rate_hz, lo, hi);
  c.Range("phase_s", phase_s, 0.0, 0.999999);
  c.Range("latency_s", latency_s, 0.0, max_latency_s);
}

Eigen::Vector3d Clip(const Eigen::Vector3d& v, double range) {
  return v.cwiseMax(-range).cwiseMin(range);
}

// Small rotation from a rotation vector.
Eigen::Quaterniond Exp(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, r / angle));
}

double YawOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  return std::atan2(r(1, 0), r(0, 0));
}

}  // namespace

SampleSchedule::SampleSchedule(double rate_hz, double phase_s)
    : period_ns_(std::max<int64_t>(1, SecondsToNs(1.0 / rate_hz))),
      next_ns_(SecondsToNs(phase_s)) {}

bool SampleSchedule::Due(int64_t now_ns) {
  if (now_ns < next_ns_) return false;
  // Skip nominal times already passed (a coarse world step), keep the grid.
  next_ns_ += period_ns_ * ((now_ns - next_ns_) / period_ns_ + 1);
  return true;
}

// ---------------------------------------------------------------- IMU

std::string ImuOptions::Validate() const {
  internal::Checker c;
  CheckTiming(c, rate_hz, 1.0, 2000.0, phase_s, latency_s, 1.0);
  c.Range("accel_noise_density", accel_noise_density, 0.0, 1.0);
  c.Range("accel_bias_random_walk", accel_bias_random_walk, 0.0, 1.0);
  c.Range("accel_bias_initial_std", accel_bias_initial_std, 0.0, 5.0);
  c.Range("gyro_noise_density", gyro_noise_density, 0.0, 1.0);
  c.Range("gyro_bias_random_walk", gyro_bias_random_walk, 0.0, 1.0);
  c.Range("gyro_bias_initial_std", gyro_bias_initial_std, 0.0, 1.0);
  c.Range("accel_range_mps2", accel_range_mps2, 10.0, 2000.0);
  c.Range("gyro_range_radps", gyro_range_radps, 1.0, 100.0);
  return c.str();
}

ImuModel::ImuModel(const ImuOptions& options, uint64_t seed)
    : options_(options.Validate().empty() ? options : ImuOptions()),
      schedule_(options_.rate_hz, options_.phase_s),
      rng_(seed) {
  accel_bias_ = rng_.Gaussian3(options_.accel_bias_initial_std);
  gyro_bias_ = rng_.Gaussian3(options_.gyro_bias_initial_std);
}

void ImuModel::Update(const VehicleTruth& truth) {
  if (!schedule_.Due(truth.stamp_ns)) return;
  const double dt = 1.0 / options_.rate_hz;
  const double sqrt_rate = std::sqrt(options_.rate_hz);
  accel_bias_ += rng_.Gaussian3(options_.accel_bias_random_walk * std::sqrt(dt));
  gyro_bias_ += rng_.Gaussian3(options_.gyro_bias_random_walk * std::sqrt(dt));
  ImuSample s;
  s.stamp_ns = truth.stamp_ns;
  s.deliver_ns = truth.stamp_ns + SecondsToNs(options_.latency_s);
  Eigen::Vector3d f_B = truth.specific_force_B;
  Eigen::Vector3d w_B = truth.w_B;
  const double interval_s =
      has_previous_ ? 1e-9 * static_cast<double>(truth.stamp_ns - previous_.stamp_ns) : 0.0;
  if (interval_s > 0.0) {
    // Mean over the interval: f = (v1 - v0) / T + g in W, seen in the mid attitude; w from the
    // attitude change.
    const Eigen::Vector3d f_W =
        (truth.v_WB_W - previous_.v_WB_W) / interval_s + Eigen::Vector3d(0.0, 0.0, kGravity);
    const Eigen::Quaterniond q_mid = previous_.q_WB.slerp(0.5, truth.q_WB);
    f_B = q_mid.conjugate() * f_W;
    const Eigen::AngleAxisd turn(previous_.q_WB.conjugate() * truth.q_WB);
    w_B = turn.axis() * (std::remainder(turn.angle(), 2.0 * kPi) / interval_s);
  }
  previous_ = truth;
  has_previous_ = true;
  s.accel_B_mps2 =
      Clip(f_B + accel_bias_ + rng_.Gaussian3(options_.accel_noise_density * sqrt_rate),
           options_.accel_range_mps2);
  s.gyro_B_radps =
      Clip(w_B + gyro_bias_ + rng_.Gaussian3(options_.gyro_noise_density * sqrt_rate),
           options_.gyro_range_radps);
  line_.Push(s);
}

// ---------------------------------------------------------------- magnetometer

std::string MagnetometerOptions::Validate() const {
  internal::Checker c;
  CheckTiming(c, rate_hz, 1.0, 1000.0, phase_s, latency_s, 1.0);
  c.Range("field_intensity_t", field_intensity_t, 1e-6, 1e-4);
  c.Range("inclination_rad", inclination_rad, -kPi / 2, kPi / 2);
  c.Range("declination_rad", declination_rad, -kPi, kPi);
  c.Range("noise_std_t", noise_std_t, 0.0, 1e-4);
  c.Range("hard_iron_std_t", hard_iron_std_t, 0.0, 1e-4);
  return c.str();
}

Eigen::Vector3d MagnetometerOptions::FieldW() const {
  const double horizontal = field_intensity_t * std::cos(inclination_rad);
  return {horizontal * std::sin(declination_rad), horizontal * std::cos(declination_rad),
          -field_intensity_t * std::sin(inclination_rad)};
}

MagnetometerModel::MagnetometerModel(const MagnetometerOptions& options, uint64_t seed)
    : options_(options.Validate().empty() ? options : MagnetometerOptions()),
      schedule_(options_.rate_hz, options_.phase_s),
      rng_(seed),
      field_W_(options_.FieldW()) {
  hard_iron_B_ = rng_.Gaussian3(options_.hard_iron_std_t);
}

void MagnetometerModel::Update(const VehicleTruth& truth) {
  if (!schedule_.Due(truth.stamp_ns)) return;
  MagnetometerSample s;
  s.stamp_ns = truth.stamp_ns;
  s.deliver_ns = truth.stamp_ns + SecondsToNs(options_.latency_s);
  s.field_B_t =
      truth.q_WB.conjugate() * field_W_ + hard_iron_B_ + rng_.Gaussian3(options_.noise_std_t);
  line_.Push(s);
}

// ---------------------------------------------------------------- VIO

std::string VioOptions::Validate() const {
  internal::Checker c;
  CheckTiming(c, rate_hz, 1.0, 200.0, phase_s, latency_s, 1.0);
  c.Range("position_noise_std_m", position_noise_std_m, 0.0, 10.0);
  c.Range("attitude_noise_std_rad", attitude_noise_std_rad, 0.0, 1.0);
  c.Range("velocity_noise_std_mps", velocity_noise_std_mps, 0.0, 10.0);
  c.Range("rate_noise_std_radps", rate_noise_std_radps, 0.0, 1.0);
  c.Range("position_random_walk", position_random_walk, 0.0, 10.0);
  c.Range("vertical_random_walk", vertical_random_walk, 0.0, 10.0);
  c.Range("yaw_random_walk", yaw_random_walk, 0.0, 1.0);
  c.Range("initial_yaw_offset_rad", initial_yaw_offset_rad, -kPi, kPi);
  c.Range("drift_altitude_scale_m", drift_altitude_scale_m, 0.0, 1000.0);
  c.Range("divergence_velocity_random_walk", divergence_velocity_random_walk, 0.0, 100.0);
  return c.str();
}

VioModel::VioModel(const VioOptions& options, const VehicleTruth& start, uint64_t seed)
    : options_(options.Validate().empty() ? options : VioOptions()),
      schedule_(options_.rate_hz, options_.phase_s),
      rng_(seed),
      p_WO_(start.p_WB),
      yaw_WO_(YawOf(start.q_WB) + options_.initial_yaw_offset_rad),
      last_drift_ns_(start.stamp_ns) {}

void VioModel::Update(const VehicleTruth& truth) {
  if (!schedule_.Due(truth.stamp_ns)) return;
  // Drift of the odometry frame since the last sample.
  const double dt = std::max(0.0, (truth.stamp_ns - last_drift_ns_) * 1e-9);
  last_drift_ns_ = truth.stamp_ns;
  double sdt = std::sqrt(dt);
  if (options_.drift_altitude_scale_m > 0.0) {
    sdt *= 1.0 + std::max(0.0, truth.p_WB.z()) / options_.drift_altitude_scale_m;
  }
  p_WO_ += rng_.Gaussian3(Eigen::Vector3d(options_.position_random_walk * sdt,
                                          options_.position_random_walk * sdt,
                                          options_.vertical_random_walk * sdt));
  yaw_WO_ = std::remainder(yaw_WO_ + rng_.Gaussian(options_.yaw_random_walk * sdt), 2.0 * kPi);
  // Divergence: the VIO believes it moves with an extra velocity v_div, so O slides by -v_div.
  const Eigen::Vector3d div_noise =
      rng_.Gaussian3(options_.divergence_velocity_random_walk * std::sqrt(dt));
  if (diverging_) {
    v_div_W_ += div_noise;
    p_WO_ -= v_div_W_ * dt;
  }
  // Draw the noise even in outage so the random stream does not depend on outages.
  const Eigen::Vector3d dp = rng_.Gaussian3(options_.position_noise_std_m);
  const Eigen::Vector3d dr = rng_.Gaussian3(options_.attitude_noise_std_rad);
  const Eigen::Vector3d dv = rng_.Gaussian3(options_.velocity_noise_std_mps);
  const Eigen::Vector3d dw = rng_.Gaussian3(options_.rate_noise_std_radps);
  if (outage_) return;
  const Eigen::Quaterniond q_WO(Eigen::AngleAxisd(yaw_WO_, Eigen::Vector3d::UnitZ()));
  VioSample s;
  s.stamp_ns = truth.stamp_ns;
  s.deliver_ns = truth.stamp_ns + SecondsToNs(options_.latency_s);
  s.p_OB = q_WO.conjugate() * (truth.p_WB - p_WO_) + dp;
  s.q_OB = (q_WO.conjugate() * truth.q_WB * Exp(dr)).normalized();
  s.v_OB_B = truth.q_WB.conjugate() * (truth.v_WB_W + v_div_W_) + dv;
  s.w_B = truth.w_B + dw;
  s.position_std_m = options_.position_noise_std_m;
  s.attitude_std_rad = options_.attitude_noise_std_rad;
  s.velocity_std_mps = options_.velocity_noise_std_mps;
  line_.Push(s);
}

void VioModel::SetDivergence(bool diverging) {
  if (diverging_ && !diverging) v_div_W_.setZero();
  diverging_ = diverging;
}

// ---------------------------------------------------------------- GPS

const char* GpsFixModeName(GpsFixMode mode) {
  switch (mode) {
    case GpsFixMode::kNoFix:
      return "none";
    case GpsFixMode::kSingle:
      return "single";
    case GpsFixMode::kFloat:
      return "float";
    case GpsFixMode::kFix:
      return "fix";
  }
  return "none";
}

int NavSatStatusOf(GpsFixMode mode) {
  switch (mode) {
    case GpsFixMode::kNoFix:
      return -1;
    case GpsFixMode::kSingle:
      return 0;
    case GpsFixMode::kFloat:
    case GpsFixMode::kFix:
      return 2;
  }
  return -1;
}

std::string GpsOptions::Validate() const {
  internal::Checker c;
  CheckTiming(c, rate_hz, 0.5, 100.0, phase_s, latency_s, 2.0);
  c.Range("latency_jitter_s", latency_jitter_s, 0.0, 1.0);
  c.Range("fix_horizontal_std_m", fix_horizontal_std_m, 0.0, 100.0);
  c.Range("fix_vertical_std_m", fix_vertical_std_m, 0.0, 100.0);
  c.Range("float_horizontal_std_m", float_horizontal_std_m, 0.0, 100.0);
  c.Range("float_vertical_std_m", float_vertical_std_m, 0.0, 100.0);
  c.Range("single_horizontal_std_m", single_horizontal_std_m, 0.0, 100.0);
  c.Range("single_vertical_std_m", single_vertical_std_m, 0.0, 100.0);
  c.Range("correlated_fraction", correlated_fraction, 0.0, 1.0);
  c.Range("error_tau_s", error_tau_s, 0.1, 10000.0);
  c.Range("velocity_noise_std_mps", velocity_noise_std_mps, 0.0, 10.0);
  c.Finite("antenna_offset_B_m", antenna_offset_B_m);
  c.Range("refix_time_s", refix_time_s, 0.0, 600.0);
  return c.str();
}

GpsModel::GpsModel(const GpsOptions& options, const common::LocalEnuFrame& enu, uint64_t seed)
    : options_(options.Validate().empty() ? options : GpsOptions()),
      enu_(enu),
      schedule_(options_.rate_hz, options_.phase_s),
      rng_(seed) {
  correlated_unit_ = rng_.Gaussian3(1.0);
}

Eigen::Vector3d GpsModel::ModeStd(GpsFixMode mode) const {
  switch (mode) {
    case GpsFixMode::kFix:
      return {options_.fix_horizontal_std_m, options_.fix_horizontal_std_m,
              options_.fix_vertical_std_m};
    case GpsFixMode::kFloat:
      return {options_.float_horizontal_std_m, options_.float_horizontal_std_m,
              options_.float_vertical_std_m};
    case GpsFixMode::kSingle:
    case GpsFixMode::kNoFix:
      break;
  }
  return {options_.single_horizontal_std_m, options_.single_horizontal_std_m,
          options_.single_vertical_std_m};
}

void GpsModel::InjectJump(const Eigen::Vector3d& offset_W_m, double duration_s, int64_t now_ns) {
  if (!offset_W_m.allFinite() || !std::isfinite(duration_s) || duration_s < 0.0) return;
  jump_W_m_ = offset_W_m;
  jump_end_ns_ = now_ns + SecondsToNs(duration_s);
}

void GpsModel::Update(const VehicleTruth& truth) {
  if (!schedule_.Due(truth.stamp_ns)) return;
  // The correlated error evolves in units of the mode's std, so a mode change rescales it
  // immediately (a receiver switching from float to fix converges at once).
  const double dt = last_ns_ < 0 ? 0.0 : (truth.stamp_ns - last_ns_) * 1e-9;
  last_ns_ = truth.stamp_ns;
  const double a = std::exp(-dt / options_.error_tau_s);
  correlated_unit_ = a * correlated_unit_ + std::sqrt(1.0 - a * a) * rng_.Gaussian3(1.0);
  const Eigen::Vector3d white_unit = rng_.Gaussian3(1.0);
  const Eigen::Vector3d dv = rng_.Gaussian3(options_.velocity_noise_std_mps);
  const double jitter = rng_.Uniform(0.0, options_.latency_jitter_s);
  // RTK re-resolution after an outage or a single-point episode.
  if (mode_ == GpsFixMode::kFix && options_.refix_time_s > 0.0 &&
      (last_requested_ == GpsFixMode::kNoFix || last_requested_ == GpsFixMode::kSingle)) {
    float_until_ns_ = truth.stamp_ns + SecondsToNs(options_.refix_time_s);
  }
  last_requested_ = mode_;
  if (mode_ == GpsFixMode::kNoFix) return;
  const GpsFixMode reported =
      mode_ == GpsFixMode::kFix && truth.stamp_ns < float_until_ns_ ? GpsFixMode::kFloat : mode_;
  const Eigen::Vector3d std = ModeStd(reported);
  const double fc = options_.correlated_fraction;
  const Eigen::Vector3d error =
      std.cwiseProduct(std::sqrt(fc) * correlated_unit_ + std::sqrt(1.0 - fc) * white_unit);
  const Eigen::Vector3d p_antenna = truth.p_WB + truth.q_WB * options_.antenna_offset_B_m;
  GpsSample s;
  s.stamp_ns = truth.stamp_ns;
  s.deliver_ns = truth.stamp_ns + SecondsToNs(options_.latency_s + jitter);
  s.p_W_m = p_antenna + error;
  if (truth.stamp_ns < jump_end_ns_) s.p_W_m += jump_W_m_;
  s.position = enu_.EnuToGeodetic(s.p_W_m);
  s.v_W_mps = truth.v_WB_W + truth.q_WB * truth.w_B.cross(options_.antenna_offset_B_m) + dv;
  s.position_std_enu_m = std;
  s.mode = reported;
  line_.Push(s);
}

// ---------------------------------------------------------------- battery state

std::string BatterySensorOptions::Validate() const {
  internal::Checker c;
  CheckTiming(c, rate_hz, 0.1, 1000.0, phase_s, latency_s, 1.0);
  c.Range("voltage_noise_std_v", voltage_noise_std_v, 0.0, 10.0);
  c.Range("current_noise_std_a", current_noise_std_a, 0.0, 100.0);
  return c.str();
}

BatterySensorModel::BatterySensorModel(const BatterySensorOptions& options, uint64_t seed)
    : options_(options.Validate().empty() ? options : BatterySensorOptions()),
      schedule_(options_.rate_hz, options_.phase_s),
      rng_(seed) {}

void BatterySensorModel::Update(int64_t stamp_ns, const Battery& battery) {
  if (!schedule_.Due(stamp_ns)) return;
  BatterySample s;
  s.stamp_ns = stamp_ns;
  s.deliver_ns = stamp_ns + SecondsToNs(options_.latency_s);
  s.voltage_v = battery.voltage_v() + rng_.Gaussian(options_.voltage_noise_std_v);
  s.current_a = battery.current_a() + rng_.Gaussian(options_.current_noise_std_a);
  s.charge_ah = battery.charge_ah();
  s.capacity_ah = battery.options().capacity_ah;
  s.percentage = battery.soc();
  s.low_voltage = battery.low();
  line_.Push(s);
}

std::string SensorSuiteOptions::Validate() const {
  const std::pair<const char*, std::string> checks[] = {{"imu", imu.Validate()},
                                                        {"magnetometer", magnetometer.Validate()},
                                                        {"vio", vio.Validate()},
                                                        {"gps", gps.Validate()},
                                                        {"battery", battery.Validate()}};
  for (const auto& [name, error] : checks) {
    if (!error.empty()) return std::string(name) + "." + error;
  }
  return {};
}

}  // namespace magpie::sim
