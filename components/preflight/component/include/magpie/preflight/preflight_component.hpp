// preflight: the pre-flight checks of one MAV (PreflightChecker, preflight.hpp) on its topics.
//
//   in:  rt/<a>/imu, magnetic_field, vio/odometry, camera/image_raw, gripper/raw, battery
//        (rates), rt/<a>/gnss/fix (rate, status, horizontal covariance), rt/<a>/estimator/status
//        (health), rt/<a>/fcu/status (the flight controller link; with require_fcu)
//   out: rt/<a>/preflight/status (magpie_msgs/PreflightStatus, "latched"): ok and one line per
//        failed check, each second and on every change; the mission refuses to take off while
//        it is not ok (its require_preflight)
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magpie/preflight/preflight.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/estimator_status.hpp"
#include "magpie_msgs/msg/fcu_status.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"
#include "magpie_msgs/msg/preflight_status.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/battery_state.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "sensor_msgs/msg/imu.hpp"
#include "sensor_msgs/msg/magnetic_field.hpp"
#include "sensor_msgs/msg/nav_sat_fix.hpp"

namespace magpie::preflight {

class PreflightComponent : public runtime::Component {
 public:
  // The newest report (tests).
  const PreflightReport& report() const { return report_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void Tick();

  std::optional<PreflightChecker> checker_;
  PreflightReport report_;
  std::vector<std::string> published_failures_;
  bool published_ok_ = false;
  int64_t published_ns_ = -1;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::PreflightStatus>> status_pub_;
  std::vector<std::shared_ptr<runtime::SubscriptionBase>> subs_;
  std::shared_ptr<runtime::Timer> timer_;
};

}  // namespace magpie::preflight
