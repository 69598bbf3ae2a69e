// The simulator as a component: owns a World (sim/world) and a RenderPool (sim/render) that
// renders every agent's camera frames, and talks to agents only through the topics real drivers
// and a flight controller use (docs/topics.md), so nothing in an agent's container knows it is
// simulated.
//
// Publishes per agent (stamp = measurement time, published when the driver would: stamp +
// latency): rt/<a>/imu, magnetic_field, gnss/fix, vio/odometry, battery, gripper/raw,
// camera/image_raw (+ camera/camera_info, latched); ground truth on rt/truth/<a>/odometry (for
// evaluation only); rt/clock when `publish_clock`.
// Subscribes per agent: rt/<a>/attitude_thrust_command (the FCU's input) and rt/<a>/gripper/pulse
// (the gripper MCU's input).
// `fcu: px4` (docs/sim.md "PX4 mode"): each vehicle is a PX4 v1.15 on the wire instead -- no
// attitude_thrust_command; it reads rt/<ns>/fmu/in/offboard_control_mode,
// vehicle_attitude_setpoint and vehicle_command and publishes rt/<ns>/fmu/out/vehicle_status,
// vehicle_command_ack and vehicle_odometry, <ns> = px4_namespace_prefix + (index + 1), through
// an emulated commander (px4_commander.hpp). The default, `fcu: direct`, is unchanged.
//
// One timer at the physics rate steps the world; under the lockstep executor the whole
// simulation is deterministic for a scenario and seed.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magpie/runtime/component.hpp"
#include "magpie/sim/camera_model.hpp"
#include "magpie/sim/fcu_failsafe.hpp"
#include "magpie/sim/px4_commander.hpp"
#include "magpie/sim/render_pool.hpp"
#include "magpie/sim/renderer.hpp"
#include "magpie/sim/world.hpp"
#include "magpie_msgs/msg/attitude_thrust_command.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "px4_msgs/msg/offboard_control_mode.hpp"
#include "px4_msgs/msg/sensor_combined.hpp"
#include "px4_msgs/msg/vehicle_attitude_setpoint.hpp"
#include "px4_msgs/msg/vehicle_command.hpp"
#include "px4_msgs/msg/vehicle_command_ack.hpp"
#include "px4_msgs/msg/vehicle_odometry.hpp"
#include "px4_msgs/msg/vehicle_status.hpp"
#include "rosgraph_msgs/msg/clock.hpp"
#include "sensor_msgs/msg/battery_state.hpp"
#include "sensor_msgs/msg/camera_info.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "sensor_msgs/msg/imu.hpp"
#include "sensor_msgs/msg/magnetic_field.hpp"
#include "sensor_msgs/msg/nav_sat_fix.hpp"

namespace magpie::sim {

// Per agent counters, for the report (messages published per topic kind).
struct BridgeCounters {
  uint64_t imu = 0, magnetometer = 0, gnss = 0, vio = 0, battery = 0, gripper = 0, images = 0;
  uint64_t commands = 0;           // attitude commands applied
  uint64_t commands_rejected = 0;  // non-finite or negative thrust: ignored
  uint64_t command_timeouts = 0;   // times the FCU's failsafe took over (hold, then land)
  uint64_t failsafe_resumptions = 0;  // times the stack took over again from the failsafe
  // fcu: px4 only (the emulated commander's, px4_commander.hpp)
  uint64_t px4_vehicle_commands = 0;  // VehicleCommands answered (each with an ack)
  uint64_t px4_commands_rejected = 0; // ... with a result other than ACCEPTED
  uint64_t px4_auto_disarms = 0;      // disarmed by the land detector or after a failsafe landing
};

class SimBridge : public runtime::Component {
 public:
  SimBridge() = default;
  // In-process use (the mission tool): a scenario already loaded, instead of the `scenario`
  // parameter.
  explicit SimBridge(Scenario scenario) : preset_(std::move(scenario)) {}

  World& world() { return *world_; }
  const World& world() const { return *world_; }
  const BridgeCounters& counters(int agent) const { return agents_[agent].counters; }
  // fcu: px4 -- the emulated PX4 of an agent (nullptr in the direct mode).
  const Px4Commander* px4(int agent) const { return agents_[agent].px4.get(); }
  bool px4_mode() const { return px4_mode_; }
  uint64_t frames_rendered() const { return frames_rendered_; }
  double camera_rate_hz() const { return camera_rate_hz_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  struct AgentIo {
    std::string id;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Imu>> imu;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::MagneticField>> mag;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::NavSatFix>> gnss;
    std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> vio;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::BatteryState>> battery;
    std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperState>> gripper;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Image>> image;
    std::shared_ptr<runtime::Publisher<sensor_msgs::msg::CameraInfo>> camera_info;
    std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> truth;
    std::shared_ptr<runtime::Subscription<magpie_msgs::msg::AttitudeThrustCommand>> command_sub;
    std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperCommand>> pulse_sub;
    int64_t last_command_ns = -1;
    AttitudeThrustInput last_command;  // the stack's, re-applied when it takes over again
    FcuFailsafe fcu;
    BridgeCounters counters;
    // fcu: px4
    std::unique_ptr<Px4Commander> px4;
    std::shared_ptr<runtime::Subscription<px4_msgs::msg::OffboardControlMode>> px4_mode_sub;
    std::shared_ptr<runtime::Subscription<px4_msgs::msg::VehicleAttitudeSetpoint>> px4_setpoint_sub;
    std::shared_ptr<runtime::Subscription<px4_msgs::msg::VehicleCommand>> px4_command_sub;
    std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleStatus>> px4_status_pub;
    std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleCommandAck>> px4_ack_pub;
    std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleOdometry>> px4_odometry_pub;
    // PX4 mode: the IMU goes out as PX4's sensor_combined (px4_bridge maps it to rt/<a>/imu).
    std::shared_ptr<runtime::Publisher<px4_msgs::msg::SensorCombined>> px4_imu_pub;
    // The frame being rendered: lent by the image publisher (its buffer comes back after the
    // subscribers are done with it), handed over without a copy.
    runtime::Publisher<sensor_msgs::msg::Image>::Loaned frame;
  };

  void Tick();
  void PublishSensors(int agent);
  void RenderCameras();
  void FinishFrames();  // renders what is left of the round, waits for it, publishes it
  void PublishFrame(int agent, int64_t stamp_ns);
  void PublishTruth(int agent);
  void OnCommand(int agent, const magpie_msgs::msg::AttitudeThrustCommand& c);
  void CheckCommandTimeout(int agent);
  void HoverCommand(int agent);
  void Px4Step(int agent);  // fcu: px4, each physics step
  void PublishPx4Status(int agent);
  void PublishPx4Odometry(int agent);

  std::optional<Scenario> preset_;
  std::unique_ptr<World> world_;
  std::vector<AgentIo> agents_;
  CameraModel camera_;
  RenderOptions render_options_;
  std::vector<Distractor> distractors_;
  // Frames exposed at frame_stamp_ns_ (-1: none pending) render in bands on the pool's
  // workers while the world steps on, and are published at the first tick at or after it +
  // camera_latency_ns_ (the executor thread renders the bands left then).
  std::unique_ptr<RenderPool> render_pool_;
  int64_t camera_latency_ns_ = 0;
  int64_t frame_stamp_ns_ = -1;
  std::shared_ptr<runtime::Timer> timer_;
  std::shared_ptr<runtime::Publisher<rosgraph_msgs::msg::Clock>> clock_pub_;
  SensorSamples samples_;
  int64_t camera_period_ns_ = 0, next_camera_ns_ = 0;
  int64_t truth_period_ns_ = 0, next_truth_ns_ = 0;
  double camera_rate_hz_ = 0.0;
  std::string idle_command_;
  bool px4_mode_ = false;
  int64_t px4_status_period_ns_ = 0, next_px4_status_ns_ = 0;
  int64_t px4_odometry_period_ns_ = 0, next_px4_odometry_ns_ = 0;
  bool stop_when_finished_ = true;
  uint64_t frames_rendered_ = 0;
};

}  // namespace magpie::sim
