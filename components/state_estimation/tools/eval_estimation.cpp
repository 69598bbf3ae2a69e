// magpie_eval_estimation --seed N --report FILE.json [--plot FILE.png]
//
// Reproduces the paper's state-estimation figure on the simulator: a hexacopter (sim/world
// Multicopter dynamics) flies a scripted 90 m loop (a 30 m x 15 m rectangle at 5 m altitude,
// flown twice) with a PD position controller running on the ESTIMATE; the sim's IMU,
// magnetometer, drifting VIO and RTK-GPS models produce samples that are fed to the estimator at
// their delivery time (GPS ~150-170 ms late). Faults injected in the same run: two GPS multipath
// jumps, a 30 s GPS outage, a VIO divergence followed by a VIO restart in a new frame, a VIO
// tracking loss and an RTK-float period. The error is ground truth minus estimate in W, without
// any alignment.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "magpie/common/geodesy.hpp"
#include "magpie/sim/multicopter.hpp"
#include "magpie/sim/sensors.hpp"
#include "magpie/state_estimation/estimator.hpp"

namespace {

namespace est = magpie::estimation;
namespace sim = magpie::sim;
using Eigen::Vector3d;

constexpr double kStep = 0.0025;  // world step [s] (400 Hz)

int64_t Ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// ---------------------------------------------------------------- timeline [s]
constexpr double kTakeoff = 4.0;
constexpr double kJump1 = 30.0, kJump1Len = 1.0;        // 5 m east
constexpr double kJump2 = 40.0, kJump2Len = 3.0;        // 4 m north, 2 m up
constexpr double kOutage0 = 55.0, kOutage1 = 85.0;      // GPS outage (30 s)
constexpr double kVioDiv0 = 100.0, kVioDiv1 = 110.0;    // VIO runs away at 0.3 m/s
constexpr double kVioLost0 = 125.0, kVioLost1 = 130.0;  // VIO tracking lost
constexpr double kFloat0 = 138.0, kFloat1 = 148.0;      // RTK float

struct Window {
  const char* name;
  double t0, t1;
  cv::Scalar colour;
};

// ---------------------------------------------------------------- reference trajectory
// Waypoints flown with a rest-to-rest trapezoidal profile per segment.
struct Reference {
  Vector3d p, v, a;
};

class Path {
public:
  Path(std::vector<Vector3d> waypoints, double t_start, double v_max, double a_max)
      : wp_(std::move(waypoints)), t_start_(t_start), v_(v_max), a_(a_max) {
    double t = t_start_;
    for (size_t i = 0; i + 1 < wp_.size(); ++i) {
      const double L = (wp_[i + 1] - wp_[i]).norm();
      starts_.push_back(t);
      t += Duration(L);
      length_ += L;
    }
    t_end_ = t;
  }
  double length() const { return length_; }
  double t_end() const { return t_end_; }

  Reference At(double t) const {
    Reference r{wp_.front(), Vector3d::Zero(), Vector3d::Zero()};
    if (t <= t_start_) return r;
    if (t >= t_end_) {
      r.p = wp_.back();
      return r;
    }
    size_t i = 0;
    while (i + 1 < starts_.size() && t >= starts_[i + 1]) ++i;
    const Vector3d d = wp_[i + 1] - wp_[i];
    const double L = d.norm();
    const Vector3d u = d / L;
    double s, sd, sdd;
    Profile(L, t - starts_[i], &s, &sd, &sdd);
    r.p = wp_[i] + u * s;
    r.v = u * sd;
    r.a = u * sdd;
    return r;
  }

private:
  double Duration(double L) const {
    const double t_acc = v_ / a_;
    if (L >= v_ * t_acc) return L / v_ + t_acc;
    return 2.0 * std::sqrt(L / a_);
  }
  void Profile(double L, double t, double* s, double* sd, double* sdd) const {
    double vm = v_, ta = v_ / a_;
    if (L < v_ * ta) {
      ta = std::sqrt(L / a_);
      vm = a_ * ta;
    }
    const double T = Duration(L);
    if (t < ta) {
      *s = 0.5 * a_ * t * t, *sd = a_ * t, *sdd = a_;
    } else if (t < T - ta) {
      *s = 0.5 * a_ * ta * ta + vm * (t - ta), *sd = vm, *sdd = 0.0;
    } else {
      const double tr = std::max(0.0, T - t);
      *s = L - 0.5 * a_ * tr * tr, *sd = a_ * tr, *sdd = -a_;
    }
  }
  std::vector<Vector3d> wp_;
  std::vector<double> starts_;
  double t_start_, v_, a_;
  double t_end_ = 0.0, length_ = 0.0;
};

// ---------------------------------------------------------------- PD position controller
sim::AttitudeThrustInput Control(const Reference& ref, const est::Estimate& e, double yaw_ref,
                                 double mass) {
  const double kp = 1.6, kd = 2.4, max_tilt = 0.45;
  Vector3d a = ref.a + kp * (ref.p - e.p_WB) + kd * (ref.v - e.v_WB_W);
  a.z() = std::clamp(a.z(), -4.0, 4.0);
  const Vector3d rpy = sim::RollPitchYawOf(e.q_WB);
  const double yaw = rpy.z();
  const double az = a.z() + sim::kGravity;
  const double a_fwd = std::cos(yaw) * a.x() + std::sin(yaw) * a.y();
  const double a_left = -std::sin(yaw) * a.x() + std::cos(yaw) * a.y();
  sim::AttitudeThrustInput u;
  u.pitch_rad = std::clamp(std::atan2(a_fwd, az), -max_tilt, max_tilt);
  u.roll_rad = std::clamp(std::atan2(-a_left * std::cos(u.pitch_rad), az), -max_tilt, max_tilt);
  u.thrust_n = mass * az / (std::cos(rpy.x()) * std::cos(rpy.y()));
  u.yaw_rate_radps = std::clamp(1.0 * std::remainder(yaw_ref - yaw, 2 * M_PI), -0.5, 0.5);
  return u;
}

// ---------------------------------------------------------------- plot
void Plot(const std::string& file, const std::vector<double>& t, const std::vector<double>& err,
          const std::vector<double>& sigma3, const std::vector<Window>& windows,
          const std::vector<double>& health_t, const std::vector<int>& health) {
  const int W = 1400, H = 900, left = 90, right = 30, top = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t_max = t.empty() ? 1.0 : t.back();
  struct Panel {
    int y0, y1;
    double v_max;
    const char* title;
  };
  double e_max = 0.0;
  for (double e : err) e_max = std::max(e_max, e);
  const Panel panels[2] = {{top, 420, std::max(0.2, std::ceil(e_max * 11.0) / 10.0),
                            "position error |p_true - p_est| [m]"},
                           {500, 820, 0.15, "zoom: position error [m]"}};
  const auto X = [&](double tt) {
    return left + static_cast<int>((W - left - right) * tt / t_max);
  };
  for (const Panel& p : panels) {
    const auto Y = [&](double v) {
      return p.y1 - static_cast<int>((p.y1 - p.y0) * std::min(v, p.v_max) / p.v_max);
    };
    for (const Window& w : windows) {
      cv::rectangle(img, cv::Point(X(w.t0), p.y0), cv::Point(X(w.t1), p.y1), w.colour, cv::FILLED);
    }
    // Grid + ticks.
    for (int k = 0; k <= 5; ++k) {
      const double v = p.v_max * k / 5.0;
      cv::line(img, cv::Point(left, Y(v)), cv::Point(W - right, Y(v)), cv::Scalar(220, 220, 220));
      char label[32];
      std::snprintf(label, sizeof(label), "%.2f", v);
      cv::putText(img, label, cv::Point(10, Y(v) + 5), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    for (double tt = 0.0; tt <= t_max; tt += 20.0) {
      cv::line(img, cv::Point(X(tt), p.y1), cv::Point(X(tt), p.y1 + 5), cv::Scalar(0, 0, 0));
      cv::putText(img, std::to_string(static_cast<int>(tt)), cv::Point(X(tt) - 10, p.y1 + 22),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::rectangle(img, cv::Point(left, p.y0), cv::Point(W - right, p.y1), cv::Scalar(0, 0, 0));
    std::vector<cv::Point> pe, ps;
    for (size_t i = 0; i < t.size(); i += 4) {
      pe.emplace_back(X(t[i]), Y(err[i]));
      ps.emplace_back(X(t[i]), Y(sigma3[i]));
    }
    cv::polylines(img, ps, false, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
    cv::polylines(img, pe, false, cv::Scalar(180, 60, 0), 1, cv::LINE_AA);
    cv::putText(img, p.title, cv::Point(left + 5, p.y0 - 10), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Health strip.
  const int hy0 = 852, hy1 = 866;
  const cv::Scalar hc[5] = {
      {200, 200, 200}, {80, 180, 80}, {60, 60, 220}, {220, 140, 40}, {0, 0, 0}};
  for (size_t i = 0; i + 1 < health_t.size(); ++i) {
    cv::rectangle(img, cv::Point(X(health_t[i]), hy0), cv::Point(X(health_t[i + 1]), hy1),
                  hc[health[i]], cv::FILLED);
  }
  cv::putText(img, "health", cv::Point(20, hy1), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  cv::putText(img, "time [s]", cv::Point(W / 2 - 30, 892), cv::FONT_HERSHEY_SIMPLEX, 0.6,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Legend.
  int lx = W - 640;
  const auto legend = [&](const char* text, cv::Scalar c, int y) {
    cv::rectangle(img, cv::Point(lx, y - 10), cv::Point(lx + 20, y), c, cv::FILLED);
    cv::putText(img, text, cv::Point(lx + 26, y), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  };
  legend("error", cv::Scalar(180, 60, 0), 20);
  legend("3 sigma (estimated)", cv::Scalar(150, 150, 150), 38);
  lx += 200;
  for (size_t i = 0; i < windows.size() && i < 6; ++i) {
    legend(windows[i].name, windows[i].colour, 20 + 18 * static_cast<int>(i % 2));
    if (i % 2 == 1) lx += 150;
  }
  lx = W - 640;
  legend("health: green nominal, red gnss_lost, blue vio_lost, black degraded",
         cv::Scalar(80, 180, 80), 892);
  cv::imwrite(file, img);
}

struct Stats {
  double sq = 0.0, max = 0.0;
  int n = 0;
  void Add(double e) {
    sq += e * e;
    max = std::max(max, e);
    ++n;
  }
  double rmse() const { return n > 0 ? std::sqrt(sq / n) : 0.0; }
};

}  // namespace

int main(int argc, char** argv) {
  uint64_t seed = 1;
  std::string report, plot;
  bool mag_updates = false;  // --mag-updates: also fuse magnetometer heading in flight
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--report" && i + 1 < argc) {
      report = argv[++i];
    } else if (a == "--plot" && i + 1 < argc) {
      plot = argv[++i];
    } else if (a == "--mag-updates") {
      mag_updates = true;
    } else {
      std::cerr << "usage: magpie_eval_estimation --seed N --report FILE.json [--plot FILE.png]"
                   " [--mag-updates]\n";
      return 2;
    }
  }
  if (report.empty()) {
    std::cerr << "--report FILE.json is required\n";
    return 2;
  }

  // World: ENU anchored at the MBZIRC arena (Abu Dhabi).
  magpie::common::GeodeticPoint origin;
  origin.latitude_deg = 24.4539;
  origin.longitude_deg = 54.3773;
  origin.altitude_m = 5.0;
  const magpie::common::LocalEnuFrame enu(origin);

  sim::MulticopterParams params;
  sim::MulticopterState start;
  start.p_WB = Vector3d(0.0, 0.0, params.contact_height_m);
  start.q_WB = sim::QuaternionFromRollPitchYaw(0.0, 0.0, 0.4);
  start.on_ground = true;
  sim::Multicopter copter(params, start);

  sim::SensorSuiteOptions so;
  sim::VehicleTruth truth0;
  truth0.p_WB = start.p_WB;
  truth0.q_WB = start.q_WB;
  sim::ImuModel imu(so.imu, seed * 7 + 1);
  sim::MagnetometerModel mag(so.magnetometer, seed * 7 + 2);
  sim::VioModel vio(so.vio, truth0, seed * 7 + 3);
  sim::GpsModel gps(so.gps, enu, seed * 7 + 4);

  // Estimator options matched to the sensor models (densities inflated x2 for margin).
  est::EstimatorOptions o;
  o.p_BA = so.gps.antenna_offset_B_m;
  o.accel_noise_density = 2.0 * so.imu.accel_noise_density;
  o.gyro_noise_density = 2.0 * so.imu.gyro_noise_density;
  o.accel_bias_random_walk = 2.0 * so.imu.accel_bias_random_walk;
  o.gyro_bias_random_walk = 2.0 * so.imu.gyro_bias_random_walk;
  o.vio_position_drift = 1.5 * so.vio.position_random_walk;
  o.vio_yaw_drift = 2.0 * so.vio.yaw_random_walk;
  o.mag_declination_rad = so.magnetometer.declination_rad;
  o.mag_heading_sigma_rad = 0.05;
  o.mag_update_enabled = mag_updates;
  o.init_accel_bias_sigma = 0.1;
  est::Estimator estimator(o);

  // Scripted flight: take off to 5 m, two laps of a 30 m x 15 m rectangle (90 m each), descend.
  const double h = 5.0;
  const Vector3d p0 = start.p_WB;
  std::vector<Vector3d> wps = {p0, Vector3d(0, 0, h)};
  for (int lap = 0; lap < 2; ++lap) {
    wps.push_back(Vector3d(30, 0, h));
    wps.push_back(Vector3d(30, 15, h));
    wps.push_back(Vector3d(0, 15, h));
    wps.push_back(Vector3d(0, 0, h));
  }
  wps.push_back(Vector3d(0, 0, 1.0));  // descend and hover at 1 m (no ground contact)
  const Path path(wps, kTakeoff, 1.6, 0.6);
  const double t_end = path.t_end() + 3.0;
  const double yaw_ref = 0.4;

  const std::vector<Window> windows = {
      {"gps jump 5 m", kJump1, kJump1 + kJump1Len, cv::Scalar(120, 200, 255)},
      {"gps jump 4.5 m", kJump2, kJump2 + kJump2Len, cv::Scalar(120, 200, 255)},
      {"gps outage", kOutage0, kOutage1, cv::Scalar(210, 210, 255)},
      {"vio divergence", kVioDiv0, kVioDiv1, cv::Scalar(255, 225, 200)},
      {"vio lost", kVioLost0, kVioLost1, cv::Scalar(255, 200, 230)},
      {"rtk float", kFloat0, kFloat1, cv::Scalar(200, 240, 200)}};

  Stats all, nominal, outage, outlier, vio_fail, flt, gnss_raw;
  double vio_detect_s = -1.0;  // divergence start -> first VioLost/Degraded output
  std::vector<double> plot_t, plot_err, plot_sigma, health_t;
  std::vector<int> health_v;
  int64_t init_ns = -1;
  double first_output_t = -1.0;
  bool crashed = false;

  std::vector<sim::ImuSample> imu_out;
  std::vector<sim::MagnetometerSample> mag_out;
  std::vector<sim::VioSample> vio_out;
  std::vector<sim::GpsSample> gps_out;
  std::optional<est::Estimate> latest;
  // Truth history for comparing estimates stamped in the past (IMU latency).
  std::vector<std::pair<int64_t, Vector3d>> truth_hist;
  std::vector<std::pair<int64_t, Vector3d>> truth_q_hist;  // true antenna position

  const int steps = static_cast<int>(t_end / kStep);
  bool jump1 = false, jump2 = false;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * kStep;
    const int64_t now = Ns(t);
    // Faults.
    if (!jump1 && t >= kJump1) {
      gps.InjectJump(Vector3d(5.0, 0.0, 0.0), kJump1Len, now);
      jump1 = true;
    }
    if (!jump2 && t >= kJump2) {
      gps.InjectJump(Vector3d(0.0, 4.0, 2.0), kJump2Len, now);
      jump2 = true;
    }
    const bool in_outage = t >= kOutage0 && t < kOutage1;
    const bool in_float = t >= kFloat0 && t < kFloat1;
    gps.SetMode(in_outage  ? sim::GpsFixMode::kNoFix
                : in_float ? sim::GpsFixMode::kFloat
                           : sim::GpsFixMode::kFix);
    vio.SetOutage(t >= kVioLost0 && t < kVioLost1);

    // Sensors see the truth at this instant.
    const sim::MulticopterState& s = copter.state();
    sim::VehicleTruth truth;
    truth.stamp_ns = now;
    truth.p_WB = s.p_WB;
    truth.v_WB_W = s.v_WB_W;
    truth.q_WB = s.q_WB;
    truth.w_B = s.w_B;
    truth.specific_force_B = copter.specific_force_B();
    truth_hist.emplace_back(now, s.p_WB);
    truth_q_hist.emplace_back(now, s.p_WB + s.q_WB * so.gps.antenna_offset_B_m);
    imu.Update(truth);
    mag.Update(truth);
    vio.Update(truth);
    gps.Update(truth);

    // Deliver what is due, in delivery order (IMU first at equal times).
    imu_out.clear();
    mag_out.clear();
    vio_out.clear();
    gps_out.clear();
    imu.Pop(now, &imu_out);
    mag.Pop(now, &mag_out);
    vio.Pop(now, &vio_out);
    gps.Pop(now, &gps_out);
    for (const auto& m : imu_out) {
      est::ImuSample x{m.stamp_ns, m.accel_B_mps2, m.gyro_B_radps};
      if (auto e = estimator.AddImu(x)) {
        latest = e;
        if (init_ns < 0) {
          init_ns = e->stamp_ns;
          first_output_t = t;
        }
        // Error at the estimate's stamp, against the truth at that stamp.
        const double te = e->stamp_ns * 1e-9;
        auto it = std::lower_bound(truth_hist.begin(), truth_hist.end(), e->stamp_ns,
                                   [](const auto& a, int64_t v) { return a.first < v; });
        if (it == truth_hist.end() || it->first != e->stamp_ns) continue;
        const double err = (it->second - e->p_WB).norm();
        all.Add(err);
        const bool in_out = te >= kOutage0 && te < kOutage1 + 5.0;
        const bool in_flt = te >= kFloat0 && te < kFloat1 + 5.0;
        if (in_out) outage.Add(err);
        if (in_flt) flt.Add(err);
        if (!in_out && !in_flt) nominal.Add(err);
        if ((te >= kJump1 - 1.0 && te < kJump1 + kJump1Len + 5.0) ||
            (te >= kJump2 - 1.0 && te < kJump2 + kJump2Len + 5.0)) {
          outlier.Add(err);
        }
        if ((te >= kVioDiv0 && te < kVioDiv1 + 5.0) || (te >= kVioLost0 && te < kVioLost1 + 5.0)) {
          vio_fail.Add(err);
        }
        if (vio_detect_s < 0.0 && te >= kVioDiv0 &&
            (e->health == est::Health::kVioLost || e->health == est::Health::kDegraded)) {
          vio_detect_s = te - kVioDiv0;
        }
        plot_t.push_back(te);
        plot_err.push_back(err);
        plot_sigma.push_back(3.0 * std::sqrt(e->pose_covariance.topLeftCorner<3, 3>().trace()));
        if (health_v.empty() || health_v.back() != static_cast<int>(e->health)) {
          health_t.push_back(te);
          health_v.push_back(static_cast<int>(e->health));
        }
      }
    }
    for (const auto& m : mag_out) estimator.AddMag(est::MagSample{m.stamp_ns, m.field_B_t});
    for (auto m : vio_out) {
      const double tv = m.stamp_ns * 1e-9;
      if (tv >= kVioDiv0 && tv < kVioDiv1) {
        m.p_OB += Vector3d(0.3, -0.2, 0.05) * (tv - kVioDiv0);  // VIO runs away
      } else if (tv >= kVioDiv1) {
        // After the divergence the VIO restarts in a new frame (a jump the filter must absorb).
        // O' = rigid transform of O: p_O'B = R p_OB + t, q_O'B = R q_OB.
        const Eigen::Quaterniond q_restart(Eigen::AngleAxisd(0.3, Vector3d::UnitZ()));
        m.p_OB = q_restart * m.p_OB + Vector3d(3.0, -2.0, 0.5);
        m.q_OB = q_restart * m.q_OB;
      }
      est::VioSample v;
      v.stamp_ns = m.stamp_ns;
      v.p_OB = m.p_OB;
      v.q_OB = m.q_OB;
      v.has_velocity = true;
      v.v_OB_O = m.q_OB * m.v_OB_B;  // body velocity rotated into O
      v.pose_covariance.setZero();
      v.pose_covariance.diagonal() << Vector3d::Constant(m.position_std_m * m.position_std_m),
          Vector3d::Constant(m.attitude_std_rad * m.attitude_std_rad);
      v.velocity_covariance = Eigen::Matrix3d::Identity() * m.velocity_std_mps * m.velocity_std_mps;
      estimator.AddVio(v);
    }
    for (const auto& m : gps_out) {
      est::GnssSample g;
      g.stamp_ns = m.stamp_ns;
      g.p_WA = enu.GeodeticToEnu(m.position);  // NavSatFix -> W with the geodesy library
      g.covariance = m.position_std_enu_m.cwiseAbs2().asDiagonal();
      // Raw RTK-fix error of the antenna position vs truth (context for rmse_m).
      const double tg = m.stamp_ns * 1e-9;
      const bool in_jump =
          (tg >= kJump1 && tg < kJump1 + kJump1Len) || (tg >= kJump2 && tg < kJump2 + kJump2Len);
      auto it = std::lower_bound(truth_q_hist.begin(), truth_q_hist.end(), m.stamp_ns,
                                 [](const auto& a, int64_t v) { return a.first < v; });
      if (m.mode == sim::GpsFixMode::kFix && !in_jump && it != truth_q_hist.end() &&
          it->first == m.stamp_ns) {
        gnss_raw.Add((g.p_WA - it->second).norm());
      }
      g.fix_type = m.mode == sim::GpsFixMode::kFix     ? est::GnssFixType::kRtkFixed
                   : m.mode == sim::GpsFixMode::kFloat ? est::GnssFixType::kRtkFloat
                                                       : est::GnssFixType::kSingle;
      estimator.AddGnss(g);
    }

    // Control on the estimate (motors idle until initialised and take-off time).
    sim::AttitudeThrustInput u;
    if (latest && t >= kTakeoff) {
      u = Control(path.At(t), *latest, yaw_ref, params.mass_kg);
    }
    copter.Step(kStep, u, Vector3d::Zero(), 0.0);
    if (copter.state().crashed) {
      crashed = true;
      std::cerr << "vehicle crashed at t=" << t << ": " << copter.crash_reason() << "\n";
      break;
    }
  }

  const est::Counters& c = estimator.counters();
  std::ofstream out(report);
  out.precision(6);
  out << "{\n"
      << "  \"seed\": " << seed << ",\n"
      << "  \"trajectory_length_m\": " << path.length() << ",\n"
      << "  \"duration_s\": " << t_end << ",\n"
      << "  \"crashed\": " << (crashed ? "true" : "false") << ",\n"
      << "  \"first_output_s\": " << first_output_t << ",\n"
      << "  \"rmse_m\": " << nominal.rmse() << ",\n"
      << "  \"rmse_all_m\": " << all.rmse() << ",\n"
      << "  \"max_error_m\": " << all.max << ",\n"
      << "  \"outage_max_error_m\": " << outage.max << ",\n"
      << "  \"outlier_max_error_m\": " << outlier.max << ",\n"
      << "  \"vio_failure_max_error_m\": " << vio_fail.max << ",\n"
      << "  \"rtk_float_max_error_m\": " << flt.max << ",\n"
      << "  \"vio_failure_detect_s\": " << vio_detect_s << ",\n"
      << "  \"gnss_raw_rmse_m\": " << gnss_raw.rmse() << ",\n"
      << "  \"gnss_gated\": " << c.Rejected(est::Input::kGnss, est::RejectReason::kGated) << ",\n"
      << "  \"gnss_recoveries\": " << c.gnss_recoveries << ",\n"
      << "  \"vio_failures\": " << c.vio_failures << ",\n"
      << "  \"vio_timeouts\": " << c.vio_timeouts << ",\n"
      << "  \"vio_reanchors\": " << c.vio_reanchors << ",\n"
      << "  \"targets\": {\"rmse_m\": 0.05, \"outage_max_error_m\": 1.0, "
         "\"outlier_max_error_m\": 0.10}\n"
      << "}\n";
  out.close();
  std::cout << "rmse_m=" << nominal.rmse() << " max_error_m=" << all.max
            << " outage_max_error_m=" << outage.max << " outlier_max_error_m=" << outlier.max
            << " vio_failure_max_error_m=" << vio_fail.max << " rtk_float_max_error_m=" << flt.max
            << " vio_failure_detect_s=" << vio_detect_s << " gnss_raw_rmse_m=" << gnss_raw.rmse()
            << "\n"
            << c.ToString();
  if (!plot.empty()) {
    health_t.push_back(plot_t.empty() ? 0.0 : plot_t.back());
    Plot(plot, plot_t, plot_err, plot_sigma, windows, health_t, health_v);
  }
  return crashed ? 1 : 0;
}
