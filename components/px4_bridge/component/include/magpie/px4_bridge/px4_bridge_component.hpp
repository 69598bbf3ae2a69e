// px4_bridge: the flight stack's link to a PX4 flight controller over uXRCE-DDS (PX4 v1.15
// px4_msgs, topic names of its uXRCE-DDS client). A thin adapter around magpie::px4::OffboardClient:
// messages in -> library -> messages out; every decision is the library's.
//
//   in:  rt/<a>/attitude_thrust_command (magpie_msgs/AttitudeThrustCommand, command): the stack
//        rt/[<ns>/]fmu/out/vehicle_status (px4_msgs/VehicleStatus, sensor)
//        rt/[<ns>/]fmu/out/vehicle_command_ack (px4_msgs/VehicleCommandAck, sensor)
//        rt/[<ns>/]fmu/out/vehicle_odometry (px4_msgs/VehicleOdometry, sensor): PX4's yaw
//        rt/[<ns>/]fmu/out/sensor_combined (px4_msgs/SensorCombined, sensor): PX4's IMU
//   out: rt/[<ns>/]fmu/in/offboard_control_mode (px4_msgs/OffboardControlMode, sensor): heartbeat
//        rt/[<ns>/]fmu/in/vehicle_attitude_setpoint (px4_msgs/VehicleAttitudeSetpoint, sensor)
//        rt/[<ns>/]fmu/in/vehicle_command (px4_msgs/VehicleCommand, sensor)
//        rt/<a>/fcu/status (magpie_msgs/FcuStatus, latched): the link, at 2 Hz and on change
//        rt/<a>/imu (sensor_msgs/Imu, sensor): PX4's IMU in FLU on the container's clock
//        (publish_imu; samples failing MapSensorCombined are rejected and counted)
// QoS: PX4's client reads fmu/in best-effort, volatile, and writes fmu/out best-effort,
// transient-local, keep-last: the "sensor" profile (best-effort, volatile, keep-last 1) matches
// both directions.
// Parameters (units in OnConfigure): namespace, hover_thrust, hover_thrust_n, rate_hz,
// heartbeat_rate_hz, stack_timeout_s, stream_before_switch_s, ack_timeout_s, retry_interval_s,
// max_attempts, arm_thrust_fraction, target_system, target_component, source_system,
// source_component.
#pragma once

#include <memory>
#include <string>

#include "magpie/px4/offboard_client.hpp"
#include "magpie/px4/sensors.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/attitude_thrust_command.hpp"
#include "magpie_msgs/msg/fcu_status.hpp"
#include "px4_msgs/msg/offboard_control_mode.hpp"
#include "px4_msgs/msg/sensor_combined.hpp"
#include "sensor_msgs/msg/imu.hpp"
#include "px4_msgs/msg/vehicle_attitude_setpoint.hpp"
#include "px4_msgs/msg/vehicle_command.hpp"
#include "px4_msgs/msg/vehicle_command_ack.hpp"
#include "px4_msgs/msg/vehicle_odometry.hpp"
#include "px4_msgs/msg/vehicle_status.hpp"

namespace magpie::px4 {

class Px4BridgeComponent : public runtime::Component {
 public:
  const OffboardClient* client() const { return client_.get(); }
  uint64_t imu_published() const { return imu_published_; }
  uint64_t imu_rejected() const { return imu_rejected_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void OnCommand(const magpie_msgs::msg::AttitudeThrustCommand& m);
  void Tick();
  void Log();
  void PublishLink();
  void OnSensorCombined(const px4_msgs::msg::SensorCombined& m);
  uint64_t NowUs() const;

  std::unique_ptr<OffboardClient> client_;
  std::shared_ptr<runtime::Publisher<px4_msgs::msg::OffboardControlMode>> mode_pub_;
  std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleAttitudeSetpoint>> setpoint_pub_;
  std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleCommand>> command_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::FcuStatus>> fcu_pub_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Imu>> imu_pub_;
  std::shared_ptr<runtime::Subscription<px4_msgs::msg::SensorCombined>> imu_sub_;
  Px4Clock px4_clock_;
  uint64_t imu_published_ = 0, imu_rejected_ = 0;
  std::string imu_reject_reason_;  // the last, logged when it changes
  sensor_msgs::msg::Imu imu_msg_;  // reused
  magpie_msgs::msg::FcuStatus fcu_msg_;  // the last published
  int64_t fcu_published_ns_ = -1;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::AttitudeThrustCommand>> stack_sub_;
  std::shared_ptr<runtime::Subscription<px4_msgs::msg::VehicleStatus>> status_sub_;
  std::shared_ptr<runtime::Subscription<px4_msgs::msg::VehicleCommandAck>> ack_sub_;
  std::shared_ptr<runtime::Subscription<px4_msgs::msg::VehicleOdometry>> odometry_sub_;
  std::shared_ptr<runtime::Timer> timer_;
  px4_msgs::msg::VehicleAttitudeSetpoint setpoint_msg_;
};

}  // namespace magpie::px4
