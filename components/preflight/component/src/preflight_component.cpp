#include "magpie/preflight/preflight_component.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "magpie/runtime/msg_convert.hpp"

namespace magpie::preflight {
namespace {
using runtime::CallbackReturn;
constexpr size_t kMaxFailures = 16;  // the IDL bound of PreflightStatus.failures
}  // namespace

CallbackReturn PreflightComponent::OnConfigure() {
  PreflightOptions o;
  for (int i = 0; i < kStreams; ++i) {
    const std::string name = StreamName(static_cast<Stream>(i));
    o.min_rate_hz[i] = DeclareParameter<double>(
        "min_" + name + "_hz", o.min_rate_hz[i],
        {"least rate of the " + name + " samples over window_s (0: not checked)", "Hz", 0.0, 10000.0, {}});
  }
  o.window_s = DeclareParameter<double>("window_s", o.window_s, {"rate window", "s", 0.01, 10.0, {}});
  o.require_estimator_nominal = DeclareParameter<bool>(
      "require_estimator_nominal", o.require_estimator_nominal, {"the estimator's health must be nominal", "", {}, {}, {}});
  o.estimator_timeout_s = DeclareParameter<double>(
      "estimator_timeout_s", o.estimator_timeout_s, {"its status older than this: unknown", "s", 0.01, 60.0, {}});
  o.min_gnss_status = static_cast<int>(DeclareParameter<int64_t>(
      "min_gnss_status", o.min_gnss_status,
      {"least NavSatStatus.status of the newest fix (-1 none, 0 fix, 1 SBAS, 2 RTK)", "", -1.0, 2.0, {}}));
  o.max_gnss_sigma_m = DeclareParameter<double>(
      "max_gnss_sigma_m", o.max_gnss_sigma_m,
      {"largest horizontal 1-sigma of the newest fix (RTK fixed ~0.02, float ~0.3; <= 0: not checked)", "m", -1.0,
       100.0, {}});
  o.require_fcu = DeclareParameter<bool>(
      "require_fcu", o.require_fcu, {"the flight controller's status (rt/<a>/fcu/status) must be fresh and good", "", {}, {}, {}});
  o.require_fcu_preflight = DeclareParameter<bool>(
      "require_fcu_preflight", o.require_fcu_preflight,
      {"with require_fcu: the FCU's own pre-flight checks must pass", "", {}, {}, {}});
  o.fcu_timeout_s = DeclareParameter<double>(
      "fcu_timeout_s", o.fcu_timeout_s, {"the FCU status older than this: no link", "s", 0.01, 60.0, {}});
  const double rate_hz = DeclareParameter<double>(
      "rate_hz", 5.0, {"how often the checks run (the status is published on change and each second)", "Hz", 0.1, 100.0, {}});
  if (const std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);
  checker_.emplace(o);

  status_pub_ = CreatePublisher<magpie_msgs::msg::PreflightStatus>(AgentTopic("preflight/status"), "latched");
  auto rate = [this](Stream s) { return [this, s](const auto&) { checker_->OnSample(s, NowNs()); }; };
  // Only the streams whose check is on are subscribed (the camera's images are shared, not
  // copied, inside a container).
  auto on = [&](Stream s) { return o.min_rate_hz[static_cast<int>(s)] > 0.0; };
  if (on(Stream::kImu)) subs_.push_back(CreateSubscription<sensor_msgs::msg::Imu>(AgentTopic("imu"), "sensor", rate(Stream::kImu)));
  if (on(Stream::kMagnetometer)) {
    subs_.push_back(CreateSubscription<sensor_msgs::msg::MagneticField>(AgentTopic("magnetic_field"), "sensor",
                                                                        rate(Stream::kMagnetometer)));
  }
  if (on(Stream::kVio)) {
    subs_.push_back(CreateSubscription<nav_msgs::msg::Odometry>(AgentTopic("vio/odometry"), "sensor", rate(Stream::kVio)));
  }
  if (on(Stream::kCamera)) {
    subs_.push_back(
        CreateSubscription<sensor_msgs::msg::Image>(AgentTopic("camera/image_raw"), "sensor", rate(Stream::kCamera)));
  }
  if (on(Stream::kGripper)) {
    subs_.push_back(
        CreateSubscription<magpie_msgs::msg::GripperState>(AgentTopic("gripper/raw"), "sensor", rate(Stream::kGripper)));
  }
  if (on(Stream::kBattery)) {
    subs_.push_back(
        CreateSubscription<sensor_msgs::msg::BatteryState>(AgentTopic("battery"), "sensor", rate(Stream::kBattery)));
  }
  // The fix: its rate, status and accuracy.
  subs_.push_back(CreateSubscription<sensor_msgs::msg::NavSatFix>(
      AgentTopic("gnss/fix"), "sensor", [this](const sensor_msgs::msg::NavSatFix& m) {
        GnssInput g;
        g.status = m.status().status();
        const auto& c = m.position_covariance();
        const double var = std::max(c[0], c[4]);
        g.sigma_h_m = m.position_covariance_type() != 0 && std::isfinite(var) && var >= 0.0 ? std::sqrt(var) : -1.0;
        checker_->OnGnss(NowNs(), g);
      }));
  subs_.push_back(CreateSubscription<magpie_msgs::msg::EstimatorStatus>(
      AgentTopic("estimator/status"), "latched", [this](const magpie_msgs::msg::EstimatorStatus& m) {
        checker_->OnEstimator(NowNs(), {m.health() == 1 /* HEALTH_NOMINAL */, m.health_name()});
      }));
  if (o.require_fcu) {
    subs_.push_back(CreateSubscription<magpie_msgs::msg::FcuStatus>(
        AgentTopic("fcu/status"), "latched", [this](const magpie_msgs::msg::FcuStatus& m) {
          checker_->OnFcu(NowNs(), {m.connected(), m.failsafe(), m.fcu_preflight_pass(), m.mode()});
        }));
  }
  timer_ = CreateTimer(1.0 / rate_hz, [this] { Tick(); });
  return CallbackReturn::kSuccess;
}

CallbackReturn PreflightComponent::OnCleanup() {
  timer_.reset();
  subs_.clear();
  status_pub_.reset();
  checker_.reset();
  return CallbackReturn::kSuccess;
}

void PreflightComponent::Tick() {
  const int64_t now = NowNs();
  report_ = checker_->Evaluate(now);
  const bool changed = published_ns_ < 0 || report_.ok != published_ok_ || report_.failures != published_failures_;
  if (changed && published_ns_ >= 0) {
    if (report_.ok) {
      log().Info() << "pre-flight checks pass (" << report_.checks << " checks)";
    } else if (published_ok_ || report_.failures.size() != published_failures_.size()) {
      std::ostringstream s;
      for (size_t i = 0; i < report_.failures.size(); ++i) s << (i ? "; " : "") << report_.failures[i];
      log().Warn() << "pre-flight checks fail: " << s.str();
    }
  }
  if (!changed && now - published_ns_ < 1'000'000'000) return;
  magpie_msgs::msg::PreflightStatus m;
  runtime::SetStampNs(m.header().stamp(), now);
  m.header().frame_id(agent_id());
  m.ok(report_.ok);
  m.checks(static_cast<uint32_t>(report_.checks));
  for (size_t i = 0; i < report_.failures.size() && i < kMaxFailures; ++i) m.failures().push_back(report_.failures[i]);
  status_pub_->Publish(m);
  published_ok_ = report_.ok;
  published_failures_ = report_.failures;
  published_ns_ = now;
}

}  // namespace magpie::preflight
