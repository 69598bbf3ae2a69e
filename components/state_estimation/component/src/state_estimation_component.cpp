#include "magpie/state_estimation/state_estimation_component.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::estimation {
namespace {
using runtime::CallbackReturn;

using runtime::StampNs;
using runtime::ToEigen;

Eigen::Vector3d ListToVector(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

}  // namespace

CallbackReturn StateEstimationComponent::OnConfigure() {
  EstimatorOptions o;
  const auto origin = DeclareParameter<std::vector<double>>(
      "geodetic_origin", {24.4175, 54.4390, 0.0},
      {"WGS84 origin of the world frame W (ENU): latitude deg, longitude deg, altitude m", "", {}, {}, {}});
  const auto p_BA = DeclareParameter<std::vector<double>>(
      "gnss_antenna_B_m", {0.0, 0.0, 0.15}, {"GNSS antenna position in the body frame", "m", -5.0, 5.0, {}});
  const auto p_BV = DeclareParameter<std::vector<double>>(
      "vio_frame_B_m", {0.0, 0.0, 0.0}, {"VIO-tracked frame position in the body frame", "m", -5.0, 5.0, {}});
  o.accel_noise_density = DeclareParameter<double>(
      "accel_noise_density", o.accel_noise_density, {"accelerometer white noise", "m/s^2/sqrt(Hz)", 1e-6, 1.0, {}});
  o.gyro_noise_density = DeclareParameter<double>(
      "gyro_noise_density", o.gyro_noise_density, {"gyroscope white noise", "rad/s/sqrt(Hz)", 1e-7, 0.1, {}});
  o.accel_bias_random_walk = DeclareParameter<double>(
      "accel_bias_random_walk", o.accel_bias_random_walk, {"", "m/s^3/sqrt(Hz)", 1e-8, 0.1, {}});
  o.gyro_bias_random_walk = DeclareParameter<double>(
      "gyro_bias_random_walk", o.gyro_bias_random_walk, {"", "rad/s^2/sqrt(Hz)", 1e-9, 0.01, {}});
  o.vio_position_drift = DeclareParameter<double>(
      "vio_position_drift", o.vio_position_drift, {"VIO position random walk", "m/sqrt(s)", 1e-6, 1.0, {}});
  o.vio_yaw_drift = DeclareParameter<double>(
      "vio_yaw_drift", o.vio_yaw_drift, {"VIO yaw random walk", "rad/sqrt(s)", 1e-7, 0.1, {}});
  o.buffer_duration_s = DeclareParameter<double>(
      "buffer_duration_s", o.buffer_duration_s, {"history kept for delayed samples", "s", 0.05, 10.0, {}});
  o.gnss_gate_chi2 = DeclareParameter<double>(
      "gnss_gate_chi2", o.gnss_gate_chi2, {"GNSS Mahalanobis gate (3 DoF)", "", 0.1, 1e4, {}});
  o.mag_declination_rad = DeclareParameter<double>(
      "mag_declination_rad", o.mag_declination_rad, {"magnetic north east of true north", "rad", -M_PI, M_PI, {}});
  o.mag_update_enabled = DeclareParameter<bool>(
      "mag_update_enabled", o.mag_update_enabled, {"fuse magnetometer heading after initialisation", "", {}, {}, {}});
  rtk_float_sigma_m_ = DeclareParameter<double>(
      "rtk_float_sigma_m", 0.1,
      {"an RTK (GBAS) fix with a horizontal sigma above this is float, below is fixed", "m", 0.001, 10.0, {}});
  if (origin.size() != 3 || p_BA.size() != 3 || p_BV.size() != 3) {
    throw runtime::ParameterError(
        "geodetic_origin, gnss_antenna_B_m and vio_frame_B_m: expected 3 numbers each");
  }
  common::GeodeticPoint g{origin[0], origin[1], origin[2]};
  if (const std::string e = g.Validate(); !e.empty()) {
    throw runtime::ParameterError("geodetic_origin: " + e);
  }
  enu_ = std::make_unique<common::LocalEnuFrame>(g);
  o.p_BA = ListToVector(p_BA);
  o.p_BV = ListToVector(p_BV);
  if (const std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);
  estimator_ = std::make_unique<Estimator>(o);

  status_period_ns_ = runtime::SToNs(DeclareParameter<double>(
      "status_period_s", 1.0,
      {"estimator/status period (estimator time; also sent on every health change)", "s", 0.05, 60.0, {}}));
  odometry_pub_ = CreatePublisher<nav_msgs::msg::Odometry>(AgentTopic("odometry"), "sensor");
  status_pub_ =
      CreatePublisher<magpie_msgs::msg::EstimatorStatus>(AgentTopic("estimator/status"), "latched");
  imu_sub_ = CreateSubscription<sensor_msgs::msg::Imu>(
      AgentTopic("imu"), "sensor", [this](const sensor_msgs::msg::Imu& m) { OnImu(m); });
  vio_sub_ = CreateSubscription<nav_msgs::msg::Odometry>(
      AgentTopic("vio/odometry"), "sensor", [this](const nav_msgs::msg::Odometry& m) { OnVio(m); });
  gnss_sub_ = CreateSubscription<sensor_msgs::msg::NavSatFix>(
      AgentTopic("gnss/fix"), "sensor", [this](const sensor_msgs::msg::NavSatFix& m) { OnGnss(m); });
  mag_sub_ = CreateSubscription<sensor_msgs::msg::MagneticField>(
      AgentTopic("magnetic_field"), "sensor",
      [this](const sensor_msgs::msg::MagneticField& m) { OnMag(m); });
  out_.header().frame_id("world");
  out_.child_frame_id(agent_id() + "/base_link");
  return CallbackReturn::kSuccess;
}

CallbackReturn StateEstimationComponent::OnCleanup() {
  imu_sub_.reset();
  vio_sub_.reset();
  gnss_sub_.reset();
  mag_sub_.reset();
  odometry_pub_.reset();
  status_pub_.reset();
  estimator_.reset();
  return CallbackReturn::kSuccess;
}

void StateEstimationComponent::OnImu(const sensor_msgs::msg::Imu& m) {
  ImuSample s;
  s.stamp_ns = StampNs(m.header().stamp());
  s.f_B = ToEigen(m.linear_acceleration());
  s.w_B = ToEigen(m.angular_velocity());
  // The estimator rejects and counts NaN / absurd samples; nothing is published for them.
  // Nor is anything published while the health is degraded (neither GNSS nor VIO usable, or the
  // covariance beyond its limit): consumers then see odometry loss and run their documented
  // fallbacks (position_control: hover, then descend; mission: land) instead of steering on an
  // estimate that may be drifting away.
  const uint64_t accepted_before = estimator_->counters().Accepted(Input::kImu);
  const auto e = estimator_->AddImu(s);
  if (e && e->health != Health::kDegraded) Publish(*e);
  const bool changed = LogHealthChange();
  // Estimator time: the newest accepted IMU stamp (a rejected sample's stamp is not trusted).
  if (estimator_->counters().Accepted(Input::kImu) > accepted_before) {
    status_time_ns_ = std::max(status_time_ns_, s.stamp_ns);
  }
  if (changed || !status_sent_ || status_time_ns_ >= next_status_ns_) {
    PublishStatus(e ? &*e : nullptr);
  }
}

void StateEstimationComponent::OnVio(const nav_msgs::msg::Odometry& m) {
  VioSample s;
  s.stamp_ns = StampNs(m.header().stamp());
  const auto& p = m.pose().pose();
  s.p_OB = ToEigen(p.position());
  s.q_OB = runtime::ToQuaternion(p.orientation());
  // nav_msgs twist is in the child frame (body); the estimator wants it in O.
  const double qn = s.q_OB.norm();
  s.has_velocity = std::isfinite(qn) && qn > 0.5;
  if (s.has_velocity) s.v_OB_O = s.q_OB.normalized() * ToEigen(m.twist().twist().linear());
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) s.pose_covariance(r, c) = m.pose().covariance()[6 * r + c];
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.velocity_covariance(r, c) = m.twist().covariance()[6 * r + c];
  }
  estimator_->AddVio(s);
}

void StateEstimationComponent::OnGnss(const sensor_msgs::msg::NavSatFix& m) {
  using sensor_msgs::msg::NavSatStatus_Constants::STATUS_FIX;
  using sensor_msgs::msg::NavSatStatus_Constants::STATUS_GBAS_FIX;
  GnssSample s;
  s.stamp_ns = StampNs(m.header().stamp());
  if (m.status().status() < STATUS_FIX) {
    s.fix_type = GnssFixType::kNoFix;
  } else if (m.status().status() == STATUS_GBAS_FIX) {
    const double sigma_h = std::sqrt(std::max(m.position_covariance()[0], m.position_covariance()[4]));
    s.fix_type = sigma_h > rtk_float_sigma_m_ ? GnssFixType::kRtkFloat : GnssFixType::kRtkFixed;
  } else {
    s.fix_type = GnssFixType::kSingle;
  }
  s.p_WA = enu_->GeodeticToEnu({m.latitude(), m.longitude(), m.altitude()});
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.covariance(r, c) = m.position_covariance()[3 * r + c];
  }
  estimator_->AddGnss(s);
}

void StateEstimationComponent::OnMag(const sensor_msgs::msg::MagneticField& m) {
  MagSample s;
  s.stamp_ns = StampNs(m.header().stamp());
  s.m_B = ToEigen(m.magnetic_field());
  estimator_->AddMag(s);
}

void StateEstimationComponent::Publish(const Estimate& e) {
  runtime::SetStampNs(out_.header().stamp(), e.stamp_ns);
  runtime::SetVector(out_.pose().pose().position(), e.p_WB);
  runtime::SetQuaternion(out_.pose().pose().orientation(), e.q_WB);
  runtime::SetVector(out_.twist().twist().linear(), e.v_WB_B);
  runtime::SetVector(out_.twist().twist().angular(), e.w_B);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      out_.pose().covariance()[6 * r + c] = e.pose_covariance(r, c);
      out_.twist().covariance()[6 * r + c] = e.twist_covariance(r, c);
    }
  }
  odometry_pub_->Publish(out_);
  ++published_;
}

void StateEstimationComponent::PublishStatus(const Estimate* e) {
  using runtime::SetStampNs;
  const Counters& c = estimator_->counters();
  const Health h = estimator_->health();
  magpie_msgs::msg::EstimatorStatus m;
  SetStampNs(m.header().stamp(), status_time_ns_);
  m.header().frame_id("world");
  m.agent_id(agent_id());
  m.health(static_cast<uint8_t>(h));
  m.health_name(ToString(h));
  m.odometry_published(e != nullptr && h != Health::kDegraded);
  if (e != nullptr) {
    m.position_stddev(std::sqrt(std::max(e->pose_covariance(0, 0), e->pose_covariance(1, 1))));
    m.yaw_stddev(std::sqrt(std::max(0.0, e->pose_covariance(5, 5))));
  }
  m.health_changes(health_changes_);
  m.imu_accepted(c.Accepted(Input::kImu));
  m.vio_accepted(c.Accepted(Input::kVio));
  m.gnss_accepted(c.Accepted(Input::kGnss));
  m.mag_accepted(c.Accepted(Input::kMag));
  m.imu_rejected(c.TotalRejected(Input::kImu));
  m.vio_rejected(c.TotalRejected(Input::kVio));
  m.gnss_rejected(c.TotalRejected(Input::kGnss));
  m.mag_rejected(c.TotalRejected(Input::kMag));
  m.gnss_gated(c.Rejected(Input::kGnss, RejectReason::kGated));
  m.vio_failures(c.vio_failures);
  m.vio_timeouts(c.vio_timeouts);
  m.gnss_recoveries(c.gnss_recoveries);
  status_pub_->Publish(m);
  status_sent_ = true;
  ++status_published_;
  next_status_ns_ = status_time_ns_ + status_period_ns_;
}

bool StateEstimationComponent::LogHealthChange() {
  const Health h = estimator_->health();
  if (h == last_health_) return false;
  ++health_changes_;
  // The counters say why (gated fixes, VIO declared divergent or stale, ...): one line.
  std::string counters = estimator_->counters().ToString();
  std::replace(counters.begin(), counters.end(), '\n', ' ');
  log().Info() << "health " << ToString(last_health_) << " -> " << ToString(h) << " ("
               << counters << ")";
  last_health_ = h;
  return true;
}

}  // namespace magpie::estimation
