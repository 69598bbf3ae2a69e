// state_estimation component: the thin adapter around magpie::estimation::Estimator.
//
//   in:  rt/<a>/imu (sensor_msgs/Imu, sensor)             -> Estimator::AddImu
//        rt/<a>/vio/odometry (nav_msgs/Odometry, sensor)   -> AddVio (twist in body -> O frame)
//        rt/<a>/gnss/fix (sensor_msgs/NavSatFix, sensor)   -> ENU about `geodetic_origin` -> AddGnss
//        rt/<a>/magnetic_field (sensor_msgs/MagneticField, sensor) -> AddMag
//   out: rt/<a>/odometry (nav_msgs/Odometry, sensor) at IMU rate once initialised and while not
//        degraded: pose of
//        <a>/base_link in world (ENU), twist in base_link, covariances; nothing before that.
//        rt/<a>/estimator/status (magpie_msgs/EstimatorStatus, latched) on every health change
//        and every `status_period_s` of estimator time, also before initialisation and while
//        degraded: health, 1-sigma position / yaw, accepted / rejected counters per input.
//        Health changes are also logged with the counters.
#pragma once

#include <memory>

#include "magpie/common/geodesy.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie/state_estimation/estimator.hpp"
#include "magpie_msgs/msg/estimator_status.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/imu.hpp"
#include "sensor_msgs/msg/magnetic_field.hpp"
#include "sensor_msgs/msg/nav_sat_fix.hpp"

namespace magpie::estimation {

class StateEstimationComponent : public runtime::Component {
 public:
  const Estimator* estimator() const { return estimator_.get(); }
  uint64_t published() const { return published_; }
  uint64_t status_published() const { return status_published_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void OnImu(const sensor_msgs::msg::Imu& m);
  void OnVio(const nav_msgs::msg::Odometry& m);
  void OnGnss(const sensor_msgs::msg::NavSatFix& m);
  void OnMag(const sensor_msgs::msg::MagneticField& m);
  void Publish(const Estimate& e);
  void PublishStatus(const Estimate* e);  // e: this IMU sample's estimate, null if none
  bool LogHealthChange();                 // true when the health changed

  std::unique_ptr<Estimator> estimator_;
  std::unique_ptr<common::LocalEnuFrame> enu_;
  double rtk_float_sigma_m_ = 0.1;
  std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> odometry_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::EstimatorStatus>> status_pub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::Imu>> imu_sub_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> vio_sub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::NavSatFix>> gnss_sub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::MagneticField>> mag_sub_;
  nav_msgs::msg::Odometry out_;
  Health last_health_ = Health::kNotInitialised;
  uint64_t published_ = 0;
  uint64_t status_published_ = 0;
  uint32_t health_changes_ = 0;
  int64_t status_period_ns_ = 0;
  int64_t status_time_ns_ = 0;   // newest accepted IMU stamp
  int64_t next_status_ns_ = 0;
  bool status_sent_ = false;
};

}  // namespace magpie::estimation
