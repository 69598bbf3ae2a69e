// Sensor models: IMU, magnetometer, VIO odometry, RTK-GPS and battery state.
//
// Every model is sampled by the world at its own rate from the true vehicle state and keeps the
// samples it produced in a delay line. A sample carries
//   stamp_ns:   the measurement time (simulated clock), what the message header carries, and
//   deliver_ns: when the real driver would publish it (stamp + latency [+ jitter]).
// The DDS layer publishes a sample when the simulated clock reaches deliver_ns, stamped with
// stamp_ns. Delivery times of one sensor never decrease (a serial link keeps order).
// Sampling: a model takes a sample at the first world step at or after its next nominal sample
// time (multiples of 1 / rate_hz from t = 0 plus phase_s); with the default 400 Hz world step
// all default rates are hit exactly.
//
// Noise conventions: "noise density" is the continuous white-noise spectral density; the
// discrete standard deviation at rate f is density * sqrt(f). "random walk" is the density of
// the white noise driving a bias: per sample the bias moves by N(0, (rw * sqrt(dt))^2).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magpie/common/geodesy.hpp"
#include "magpie/common/rng.hpp"

namespace magpie::sim {

// What the sensors see of a vehicle at one instant.
struct VehicleTruth {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d specific_force_B{0.0, 0.0, 9.80665};
};

// Samples ordered by deliver time; Pop() hands out those due.
template <class Sample>
class DelayLine {
public:
  void Push(Sample s) {
    if (!queue_.empty() && s.deliver_ns < queue_.back().deliver_ns) {
      s.deliver_ns = queue_.back().deliver_ns;
    }
    queue_.push_back(std::move(s));
  }
  // Moves every sample with deliver_ns <= now_ns into `out` (appends), oldest first.
  void Pop(int64_t now_ns, std::vector<Sample>* out) {
    while (!queue_.empty() && queue_.front().deliver_ns <= now_ns) {
      out->push_back(std::move(queue_.front()));
      queue_.pop_front();
    }
  }
  size_t size() const { return queue_.size(); }

private:
  std::deque<Sample> queue_;
};

// Decides when a periodic sensor samples.
class SampleSchedule {
public:
  SampleSchedule(double rate_hz, double phase_s);
  // True (and advances) if a sample is due at now_ns.
  bool Due(int64_t now_ns);
  int64_t period_ns() const { return period_ns_; }

private:
  int64_t period_ns_;
  int64_t next_ns_;
};

// ---------------------------------------------------------------- IMU
// Defaults: ADIS16448 as in the VI-sensor (EuRoC calibration values).
struct ImuOptions {
  double rate_hz = 200.0;                  // [1, 2000]
  double phase_s = 0.0;                    // first sample time [s], [0, 1)
  double latency_s = 0.002;                // [0, 1]
  double accel_noise_density = 2.0e-3;     // [m/s^2/sqrt(Hz)], [0, 1]
  double accel_bias_random_walk = 3.0e-3;  // [m/s^3/sqrt(Hz)], [0, 1]
  double accel_bias_initial_std = 0.05;    // [m/s^2], [0, 5]
  double gyro_noise_density = 1.7e-4;      // [rad/s/sqrt(Hz)], [0, 1]
  double gyro_bias_random_walk = 1.9e-5;   // [rad/s^2/sqrt(Hz)], [0, 1]
  double gyro_bias_initial_std = 0.003;    // [rad/s], [0, 1]
  double accel_range_mps2 = 176.0;         // saturation |a| per axis, [10, 2000]
  double gyro_range_radps = 17.0;          // saturation |w| per axis, [1, 100]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("rate_hz", rate_hz);
    v("phase_s", phase_s);
    v("latency_s", latency_s);
    v("accel_noise_density", accel_noise_density);
    v("accel_bias_random_walk", accel_bias_random_walk);
    v("accel_bias_initial_std", accel_bias_initial_std);
    v("gyro_noise_density", gyro_noise_density);
    v("gyro_bias_random_walk", gyro_bias_random_walk);
    v("gyro_bias_initial_std", gyro_bias_initial_std);
    v("accel_range_mps2", accel_range_mps2);
    v("gyro_range_radps", gyro_range_radps);
  }
};

// The IMU frame is the body frame B (FLU) at the centre of mass.
struct ImuSample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  Eigen::Vector3d accel_B_mps2 = Eigen::Vector3d::Zero();  // specific force (a - g) in B
  Eigen::Vector3d gyro_B_radps = Eigen::Vector3d::Zero();
};

// An integrating IMU, as MEMS parts with internal filtering are: each sample reports the mean
// specific force and the mean angular rate over the interval since the previous sample (from
// the change of true velocity and attitude, so a touchdown's impulse or a snap of the attitude
// on the ground shows up exactly as its delta-v and delta-angle), plus bias and white noise,
// saturated per axis at the range. The first sample reports the instantaneous truth.
class ImuModel {
public:
  ImuModel(const ImuOptions& options, uint64_t seed);
  // Samples if due at truth.stamp_ns.
  void Update(const VehicleTruth& truth);
  void Pop(int64_t now_ns, std::vector<ImuSample>* out) { line_.Pop(now_ns, out); }
  const Eigen::Vector3d& accel_bias() const { return accel_bias_; }
  const Eigen::Vector3d& gyro_bias() const { return gyro_bias_; }
  const ImuOptions& options() const { return options_; }

private:
  ImuOptions options_;
  SampleSchedule schedule_;
  common::Rng rng_;
  Eigen::Vector3d accel_bias_, gyro_bias_;
  DelayLine<ImuSample> line_;
  bool has_previous_ = false;
  VehicleTruth previous_;  // truth at the previous sample
};

// ---------------------------------------------------------------- magnetometer
// Earth field defaults: Abu Dhabi (MBZIRC 2017), WMM 2017: 42.9 uT, inclination 35 deg down,
// declination 2 deg east.
struct MagnetometerOptions {
  double rate_hz = 50.0;               // [1, 1000]
  double phase_s = 0.0;                // [0, 1)
  double latency_s = 0.005;            // [0, 1]
  double field_intensity_t = 42.9e-6;  // total field [T], [1e-6, 1e-4]
  double inclination_rad = 0.611;      // dip below horizontal, + down, [-pi/2, pi/2]
  double declination_rad = 0.035;      // magnetic north east of true north, [-pi, pi]
  double noise_std_t = 0.3e-6;         // white noise per axis [T], [0, 1e-4]
  double hard_iron_std_t = 1.0e-6;     // std of the constant per-axis bias drawn at start [T]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("rate_hz", rate_hz);
    v("phase_s", phase_s);
    v("latency_s", latency_s);
    v("field_intensity_t", field_intensity_t);
    v("inclination_rad", inclination_rad);
    v("declination_rad", declination_rad);
    v("noise_std_t", noise_std_t);
    v("hard_iron_std_t", hard_iron_std_t);
  }
  // Earth field in W (ENU) [T].
  Eigen::Vector3d FieldW() const;
};

struct MagnetometerSample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  Eigen::Vector3d field_B_t = Eigen::Vector3d::Zero();  // [T], like sensor_msgs/MagneticField
};

class MagnetometerModel {
public:
  MagnetometerModel(const MagnetometerOptions& options, uint64_t seed);
  void Update(const VehicleTruth& truth);
  void Pop(int64_t now_ns, std::vector<MagnetometerSample>* out) { line_.Pop(now_ns, out); }
  const MagnetometerOptions& options() const { return options_; }

private:
  MagnetometerOptions options_;
  SampleSchedule schedule_;
  common::Rng rng_;
  Eigen::Vector3d field_W_, hard_iron_B_;
  DelayLine<MagnetometerSample> line_;
};

// ---------------------------------------------------------------- VIO odometry
// The VIO reports the body pose in its own odometry frame O (gravity aligned, z up), which
// starts at the vehicle's start pose rotated by initial_yaw_offset_rad and then drifts away from
// W: T_WO(t) moves by a random walk in position (horizontal and vertical densities) and in yaw.
// Because yaw drift rotates O about its origin, position error grows with the distance from the
// start, as it does for a real VIO. Velocity and rate are in the body frame (nav_msgs/Odometry
// child frame).
struct VioOptions {
  double rate_hz = 20.0;                  // [1, 200]
  double phase_s = 0.0;                   // [0, 1)
  double latency_s = 0.06;                // camera exposure to estimate [s], [0, 1]
  double position_noise_std_m = 0.01;     // white, per axis, [0, 10]
  double attitude_noise_std_rad = 0.003;  // white, per axis, [0, 1]
  double velocity_noise_std_mps = 0.02;   // white, per axis in B, [0, 10]
  double rate_noise_std_radps = 0.005;    // white, per axis in B, [0, 1]
  double position_random_walk = 0.01;     // horizontal drift [m/sqrt(s)], [0, 10]
  double vertical_random_walk = 0.005;    // vertical drift [m/sqrt(s)], [0, 10]
  double yaw_random_walk = 0.0005;        // yaw drift [rad/sqrt(s)], [0, 1]
  double initial_yaw_offset_rad = 0.0;    // yaw of O relative to the start yaw, [-pi, pi]
  // Drift densities grow with height above ground h: x (1 + h / drift_altitude_scale_m);
  // 0 disables (features far away give a VIO less parallax), [0, 1000].
  double drift_altitude_scale_m = 0.0;
  // While diverging (SetDivergence / event), the VIO's velocity error random-walks with this
  // density [m/s/sqrt(s)] and its position error integrates it, [0, 100].
  double divergence_velocity_random_walk = 0.5;

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("rate_hz", rate_hz);
    v("phase_s", phase_s);
    v("latency_s", latency_s);
    v("position_noise_std_m", position_noise_std_m);
    v("attitude_noise_std_rad", attitude_noise_std_rad);
    v("velocity_noise_std_mps", velocity_noise_std_mps);
    v("rate_noise_std_radps", rate_noise_std_radps);
    v("position_random_walk", position_random_walk);
    v("vertical_random_walk", vertical_random_walk);
    v("yaw_random_walk", yaw_random_walk);
    v("initial_yaw_offset_rad", initial_yaw_offset_rad);
    v("drift_altitude_scale_m", drift_altitude_scale_m);
    v("divergence_velocity_random_walk", divergence_velocity_random_walk);
  }
};

struct VioSample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  Eigen::Vector3d p_OB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_OB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_OB_B = Eigen::Vector3d::Zero();  // body velocity in B [m/s]
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();     // [rad/s]
  // 1-sigma the VIO reports (nav_msgs/Odometry covariance diagonal = square of these).
  double position_std_m = 0.0;
  double attitude_std_rad = 0.0;
  double velocity_std_mps = 0.0;
};

class VioModel {
public:
  // T_WO(0) is the start pose's position and yaw (+ initial_yaw_offset_rad).
  VioModel(const VioOptions& options, const VehicleTruth& start, uint64_t seed);
  void Update(const VehicleTruth& truth);
  void Pop(int64_t now_ns, std::vector<VioSample>* out) { line_.Pop(now_ns, out); }
  // While in outage no samples are produced (tracking lost); drift keeps accumulating.
  void SetOutage(bool outage) { outage_ = outage; }
  // A diverging VIO keeps publishing, with a growing velocity error and position running away
  // (the failure ETH saw; the estimator has to detect it). Ending divergence clears the velocity
  // error (the VIO re-initialises); the accumulated position offset stays.
  void SetDivergence(bool diverging);
  bool diverging() const { return diverging_; }
  // Velocity error of a diverging VIO, in W [m/s].
  const Eigen::Vector3d& divergence_velocity_W() const { return v_div_W_; }
  bool outage() const { return outage_; }
  // Truth of the drifting odometry frame, for evaluation.
  const Eigen::Vector3d& p_WO() const { return p_WO_; }
  double yaw_WO_rad() const { return yaw_WO_; }
  const VioOptions& options() const { return options_; }

private:
  VioOptions options_;
  SampleSchedule schedule_;
  common::Rng rng_;
  Eigen::Vector3d p_WO_;
  double yaw_WO_;
  int64_t last_drift_ns_;
  bool outage_ = false;
  bool diverging_ = false;
  Eigen::Vector3d v_div_W_ = Eigen::Vector3d::Zero();
  DelayLine<VioSample> line_;
};

// ---------------------------------------------------------------- RTK-GPS
// A Piksi-like RTK receiver. Error = Gauss-Markov part (correlation time error_tau_s, carrying
// correlated_fraction of the variance) + white part, with per-mode horizontal/vertical std.
// Output like sensor_msgs/NavSatFix: geodetic position of the antenna, ENU covariance.
enum class GpsFixMode { kNoFix = 0, kSingle = 1, kFloat = 2, kFix = 3 };
const char* GpsFixModeName(GpsFixMode mode);
// sensor_msgs/NavSatStatus status: NO_FIX -1, FIX 0 (single), GBAS_FIX 2 (RTK float/fix).
int NavSatStatusOf(GpsFixMode mode);

struct GpsOptions {
  double rate_hz = 10.0;               // [0.5, 100]
  double phase_s = 0.0;                // [0, 1)
  double latency_s = 0.15;             // [0, 2]
  double latency_jitter_s = 0.02;      // uniform extra latency [0, jitter], [0, 1]
  double fix_horizontal_std_m = 0.02;  // RTK fixed, [0, 100]
  double fix_vertical_std_m = 0.04;
  double float_horizontal_std_m = 0.3;  // RTK float
  double float_vertical_std_m = 0.6;
  double single_horizontal_std_m = 1.5;  // standalone
  double single_vertical_std_m = 3.0;
  double correlated_fraction = 0.5;      // share of the variance that is time-correlated, [0, 1]
  double error_tau_s = 20.0;             // correlation time [s], [0.1, 10000]
  double velocity_noise_std_mps = 0.03;  // per axis, [0, 10]
  Eigen::Vector3d antenna_offset_B_m{0.0, 0.0, 0.15};  // antenna in B [m]
  // After an outage or a single-point episode, a receiver told to return to fix reports float
  // for this long first (RTK ambiguity re-resolution) [s], [0, 600]; 0 = immediately.
  double refix_time_s = 0.0;

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("rate_hz", rate_hz);
    v("phase_s", phase_s);
    v("latency_s", latency_s);
    v("latency_jitter_s", latency_jitter_s);
    v("fix_horizontal_std_m", fix_horizontal_std_m);
    v("fix_vertical_std_m", fix_vertical_std_m);
    v("float_horizontal_std_m", float_horizontal_std_m);
    v("float_vertical_std_m", float_vertical_std_m);
    v("single_horizontal_std_m", single_horizontal_std_m);
    v("single_vertical_std_m", single_vertical_std_m);
    v("correlated_fraction", correlated_fraction);
    v("error_tau_s", error_tau_s);
    v("velocity_noise_std_mps", velocity_noise_std_mps);
    v("antenna_offset_B_m", antenna_offset_B_m);
    v("refix_time_s", refix_time_s);
  }
};

struct GpsSample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  common::GeodeticPoint position;                     // antenna, NavSatFix latitude/longitude/alt
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();    // the same position in the scenario ENU
  Eigen::Vector3d v_W_mps = Eigen::Vector3d::Zero();  // ENU velocity
  Eigen::Vector3d position_std_enu_m = Eigen::Vector3d::Zero();  // reported 1-sigma E, N, U
  GpsFixMode mode = GpsFixMode::kFix;
};

class GpsModel {
public:
  GpsModel(const GpsOptions& options, const common::LocalEnuFrame& enu, uint64_t seed);
  void Update(const VehicleTruth& truth);
  void Pop(int64_t now_ns, std::vector<GpsSample>* out) { line_.Pop(now_ns, out); }
  // kNoFix is an outage: no samples at all (the driver publishes nothing).
  // Requested mode; the reported one can lag (refix_time_s).
  void SetMode(GpsFixMode mode) { mode_ = mode; }
  GpsFixMode mode() const { return mode_; }
  // Multipath: adds `offset_W_m` to every fix from now for `duration_s` (replaces a running one).
  void InjectJump(const Eigen::Vector3d& offset_W_m, double duration_s, int64_t now_ns);
  const GpsOptions& options() const { return options_; }

private:
  Eigen::Vector3d ModeStd(GpsFixMode mode) const;

  GpsOptions options_;
  common::LocalEnuFrame enu_;
  SampleSchedule schedule_;
  common::Rng rng_;
  GpsFixMode mode_ = GpsFixMode::kFix;
  GpsFixMode last_requested_ = GpsFixMode::kFix;
  int64_t float_until_ns_ = -1;
  Eigen::Vector3d correlated_unit_ = Eigen::Vector3d::Zero();  // GM state in units of std
  int64_t last_ns_ = -1;
  Eigen::Vector3d jump_W_m_ = Eigen::Vector3d::Zero();
  int64_t jump_end_ns_ = -1;
  DelayLine<GpsSample> line_;
};

// ---------------------------------------------------------------- battery state
struct BatterySensorOptions {
  double rate_hz = 10.0;              // [0.1, 1000]
  double phase_s = 0.0;               // [0, 1)
  double latency_s = 0.01;            // [0, 1]
  double voltage_noise_std_v = 0.02;  // [0, 10]
  double current_noise_std_a = 0.2;   // [0, 100]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("rate_hz", rate_hz);
    v("phase_s", phase_s);
    v("latency_s", latency_s);
    v("voltage_noise_std_v", voltage_noise_std_v);
    v("current_noise_std_a", current_noise_std_a);
  }
};

// Like sensor_msgs/BatteryState.
struct BatterySample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  double voltage_v = 0.0;
  double current_a = 0.0;  // discharge positive
  double charge_ah = 0.0;
  double capacity_ah = 0.0;
  double percentage = 0.0;   // [0, 1]
  bool low_voltage = false;  // below the pack's low-voltage threshold
};

class Battery;
class BatterySensorModel {
public:
  BatterySensorModel(const BatterySensorOptions& options, uint64_t seed);
  void Update(int64_t stamp_ns, const Battery& battery);
  void Pop(int64_t now_ns, std::vector<BatterySample>* out) { line_.Pop(now_ns, out); }

private:
  BatterySensorOptions options_;
  SampleSchedule schedule_;
  common::Rng rng_;
  DelayLine<BatterySample> line_;
};

// All sensor options of one vehicle.
struct SensorSuiteOptions {
  ImuOptions imu;
  MagnetometerOptions magnetometer;
  VioOptions vio;
  GpsOptions gps;
  BatterySensorOptions battery;

  std::string Validate() const;  // "<sensor>.<field> = ..., expected ..."
};

}  // namespace magpie::sim
