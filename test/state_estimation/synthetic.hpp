// Seeded synthetic trajectory and sensor generator for the estimator tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "magpie/state_estimation/estimator.hpp"

namespace magpie::estimation::synth {

constexpr double kG = 9.80665;

// Ground truth: position and orientation of B in W as functions of time [s].
struct Trajectory {
  std::function<Eigen::Vector3d(double)> p_WB;
  std::function<Eigen::Quaterniond(double)> q_WB;

  Eigen::Vector3d Velocity(double t) const {
    const double h = 1e-4;
    return (p_WB(t + h) - p_WB(t - h)) / (2 * h);
  }
  Eigen::Vector3d Acceleration(double t) const {
    const double h = 1e-3;
    return (p_WB(t + h) - 2 * p_WB(t) + p_WB(t - h)) / (h * h);
  }
  Eigen::Vector3d Rate(double t) const {  // w_B
    const double h = 1e-5;
    const Eigen::Quaterniond dq = q_WB(t - h).conjugate() * q_WB(t + h);
    const Eigen::AngleAxisd aa(dq.normalized());
    return aa.axis() * aa.angle() / (2 * h);
  }
};

inline Trajectory Static(const Eigen::Vector3d& p, double yaw) {
  Trajectory t;
  t.p_WB = [p](double) { return p; };
  t.q_WB = [yaw](double) {
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  };
  return t;
}

// Stands still for `hold_s`, then accelerates smoothly (over 2 s) to constant velocity v.
inline Trajectory ConstantVelocity(const Eigen::Vector3d& p0, const Eigen::Vector3d& v, double yaw,
                                   double hold_s) {
  Trajectory t;
  t.p_WB = [=](double s) -> Eigen::Vector3d {
    const double tau = s - hold_s;
    if (tau <= 0) return p0;
    const double ramp = 2.0;
    if (tau < ramp) {  // smooth-step velocity profile: v(tau) = v (3u^2 - 2u^3)
      const double u = tau / ramp;
      return p0 + v * ramp * (u * u * u - 0.5 * u * u * u * u);
    }
    return p0 + v * (0.5 * ramp + (tau - ramp));
  };
  t.q_WB = [yaw](double) {
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  };
  return t;
}

// Holds, then flies a horizontal circle while yawing and tilting (all axes excited).
inline Trajectory Circle(const Eigen::Vector3d& centre, double radius, double omega,
                         double hold_s) {
  Trajectory t;
  auto phase = [=](double s) {
    const double tau = std::max(0.0, s - hold_s);
    const double ramp = 3.0;  // angular rate ramps up over `ramp` seconds
    return tau < ramp ? omega * tau * tau / (2 * ramp) : omega * (ramp / 2 + tau - ramp);
  };
  t.p_WB = [=](double s) -> Eigen::Vector3d {
    const double a = phase(s);
    return centre + Eigen::Vector3d(radius * (std::cos(a) - 1.0), radius * std::sin(a),
                                    0.3 * std::sin(0.5 * a));
  };
  t.q_WB = [=](double s) {
    const double a = phase(s);
    return Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * a, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(0.1 * std::sin(a), Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(0.1 * std::cos(a), Eigen::Vector3d::UnitX()));
  };
  return t;
}

struct SensorConfig {
  uint32_t seed = 1;
  double duration_s = 30.0;
  double imu_rate_hz = 200.0;
  double gnss_rate_hz = 10.0;
  double vio_rate_hz = 20.0;
  double mag_rate_hz = 50.0;
  double accel_sigma = 0.02;  // per-sample white noise [m/s^2]
  double gyro_sigma = 0.002;  // [rad/s]
  Eigen::Vector3d accel_bias = Eigen::Vector3d(0.05, -0.03, 0.04);
  Eigen::Vector3d gyro_bias = Eigen::Vector3d(0.002, -0.001, 0.003);
  double gnss_sigma = 0.02;       // [m] (RTK fixed)
  double gnss_delay_min_s = 0.0;  // uniform in [min, max] -> out of order when wide
  double gnss_delay_max_s = 0.0;
  double vio_delay_s = 0.0;
  double vio_phase_s = 0.0;      // VIO stamps k / rate + phase
  double vio_pos_sigma = 0.01;   // [m]
  double vio_rot_sigma = 0.002;  // [rad]
  double vio_drift = 0.005;      // VIO frame random walk [m/sqrt(s)]
  Eigen::Vector3d p_WO = Eigen::Vector3d(1.0, -2.0, 0.5);
  double yaw_WO = 0.3;
  double mag_sigma = 0.01;       // on the unit field vector
  double mag_inclination = 1.0;  // [rad] (field points down-north)
  Eigen::Vector3d p_BA = Eigen::Vector3d::Zero();
  bool vio_velocity = false;
};

struct Event {
  int64_t deliver_ns = 0;
  int kind = 0;  // 0 imu, 1 gnss, 2 vio, 3 mag
  ImuSample imu;
  GnssSample gnss;
  VioSample vio;
  MagSample mag;
};

inline int64_t ToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// Hooks: return false to drop the sample; may modify it (faults).
struct Faults {
  std::function<void(double t, ImuSample*)> imu;  // may alter the sample (always delivered)
  std::function<bool(double t, GnssSample*)> gnss;
  std::function<bool(double t, VioSample*)> vio;
};

inline std::vector<Event> Generate(const Trajectory& traj, const SensorConfig& c,
                                   const Faults& faults = {}) {
  std::mt19937 rng(c.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto noise3 = [&](double s) -> Eigen::Vector3d {  // explicit draw order (portable)
    const double x = n01(rng);
    const double y = n01(rng);
    const double z = n01(rng);
    return Eigen::Vector3d(x, y, z) * s;
  };
  std::vector<Event> ev;
  const Eigen::Vector3d g_W(0.0, 0.0, kG);
  const int n_imu = static_cast<int>(c.duration_s * c.imu_rate_hz);
  for (int k = 1; k <= n_imu; ++k) {
    const double t = k / c.imu_rate_hz;
    Event e;
    e.kind = 0;
    e.deliver_ns = ToNs(t);
    e.imu.stamp_ns = ToNs(t);
    const Eigen::Quaterniond q = traj.q_WB(t);
    e.imu.f_B = q.conjugate() * (traj.Acceleration(t) + g_W) + c.accel_bias + noise3(c.accel_sigma);
    e.imu.w_B = traj.Rate(t) + c.gyro_bias + noise3(c.gyro_sigma);
    if (faults.imu) faults.imu(t, &e.imu);
    ev.push_back(e);
  }
  for (int k = 1; k <= static_cast<int>(c.duration_s * c.gnss_rate_hz); ++k) {
    const double t = k / c.gnss_rate_hz;
    Event e;
    e.kind = 1;
    e.gnss.stamp_ns = ToNs(t);
    e.gnss.p_WA = traj.p_WB(t) + traj.q_WB(t) * c.p_BA + noise3(c.gnss_sigma);
    e.gnss.covariance = Eigen::Matrix3d::Identity() * c.gnss_sigma * c.gnss_sigma;
    e.gnss.fix_type = GnssFixType::kRtkFixed;
    const double delay = c.gnss_delay_min_s + (c.gnss_delay_max_s - c.gnss_delay_min_s) * u01(rng);
    e.deliver_ns = ToNs(t + delay);
    if (faults.gnss && !faults.gnss(t, &e.gnss)) continue;
    ev.push_back(e);
  }
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
  for (int k = 1; k <= static_cast<int>(c.duration_s * c.vio_rate_hz); ++k) {
    const double t = k / c.vio_rate_hz + c.vio_phase_s;
    drift += noise3(c.vio_drift / std::sqrt(c.vio_rate_hz));
    const Eigen::Matrix3d R_OW =
        Eigen::AngleAxisd(c.yaw_WO, Eigen::Vector3d::UnitZ()).toRotationMatrix().transpose();
    Event e;
    e.kind = 2;
    e.vio.stamp_ns = ToNs(t);
    e.vio.p_OB = R_OW * (traj.p_WB(t) - c.p_WO) + drift + noise3(c.vio_pos_sigma);
    const Eigen::Vector3d dth = noise3(c.vio_rot_sigma);
    e.vio.q_OB = (Eigen::Quaterniond(Eigen::AngleAxisd(dth.norm(), dth.normalized())) *
                  Eigen::Quaterniond(R_OW) * traj.q_WB(t))
                     .normalized();
    if (dth.norm() < 1e-12) e.vio.q_OB = (Eigen::Quaterniond(R_OW) * traj.q_WB(t)).normalized();
    e.vio.pose_covariance.setZero();
    e.vio.pose_covariance.diagonal()
        << Eigen::Vector3d::Constant(c.vio_pos_sigma * c.vio_pos_sigma),
        Eigen::Vector3d::Constant(c.vio_rot_sigma * c.vio_rot_sigma);
    if (c.vio_velocity) {
      e.vio.has_velocity = true;
      e.vio.v_OB_O = R_OW * traj.Velocity(t) + noise3(0.02);
      e.vio.velocity_covariance = Eigen::Matrix3d::Identity() * 4e-4;
    }
    e.deliver_ns = ToNs(t + c.vio_delay_s);
    if (faults.vio && !faults.vio(t, &e.vio)) continue;
    ev.push_back(e);
  }
  const Eigen::Vector3d m_W(0.0, std::cos(c.mag_inclination), -std::sin(c.mag_inclination));
  for (int k = 1; k <= static_cast<int>(c.duration_s * c.mag_rate_hz); ++k) {
    const double t = k / c.mag_rate_hz;
    Event e;
    e.kind = 3;
    e.mag.stamp_ns = ToNs(t);
    e.mag.m_B = traj.q_WB(t).conjugate() * m_W + noise3(c.mag_sigma);
    e.deliver_ns = ToNs(t);
    ev.push_back(e);
  }
  // The recording ends with the IMU stream: later deliveries never happen.
  const int64_t end_ns = ToNs(c.duration_s);
  ev.erase(
      std::remove_if(ev.begin(), ev.end(), [&](const Event& e) { return e.deliver_ns > end_ns; }),
      ev.end());
  // IMU first among equal delivery times, then by kind (deterministic).
  std::stable_sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) {
    return a.deliver_ns != b.deliver_ns ? a.deliver_ns < b.deliver_ns : a.kind < b.kind;
  });
  return ev;
}

// One estimate with the truth at its stamp.
struct Sample {
  double t = 0.0;
  Estimate est;
  Eigen::Vector3d p_true = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_true = Eigen::Vector3d::Zero();
  double Error() const { return (est.p_WB - p_true).norm(); }
};

// Feeds the events in delivery order; `on_imu` (optional) is called after every IMU sample.
inline std::vector<Sample> RunEvents(Estimator* estimator, const std::vector<Event>& events,
                                     const Trajectory& traj,
                                     const std::function<void(int64_t)>& on_imu = {}) {
  std::vector<Sample> out;
  for (const Event& e : events) {
    switch (e.kind) {
      case 0: {
        const auto est = estimator->AddImu(e.imu);
        if (est) {
          Sample s;
          s.t = e.imu.stamp_ns * 1e-9;
          s.est = *est;
          s.p_true = traj.p_WB(s.t);
          s.v_true = traj.Velocity(s.t);
          out.push_back(s);
        }
        if (on_imu) on_imu(e.imu.stamp_ns);
        break;
      }
      case 1:
        estimator->AddGnss(e.gnss);
        break;
      case 2:
        estimator->AddVio(e.vio);
        break;
      case 3:
        estimator->AddMag(e.mag);
        break;
    }
  }
  return out;
}

inline double YawError(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Matrix3d d = (a * b.conjugate()).toRotationMatrix();
  return std::abs(std::atan2(d(1, 0), d(0, 0)));
}

}  // namespace magpie::estimation::synth
