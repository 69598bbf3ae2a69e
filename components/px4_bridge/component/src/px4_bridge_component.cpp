#include "magpie/px4_bridge/px4_bridge_component.hpp"

#include "magpie/px4/px4_defs.hpp"
#include "magpie/runtime/msg_convert.hpp"

namespace magpie::px4 {
namespace {
using runtime::CallbackReturn;
}  // namespace

uint64_t Px4BridgeComponent::NowUs() const {
  const int64_t ns = NowNs();
  return ns > 0 ? static_cast<uint64_t>(ns / 1000) : 0;
}

CallbackReturn Px4BridgeComponent::OnConfigure() {
  const std::string ns = DeclareParameter<std::string>(
      "namespace", "",
      {"PX4's uXRCE-DDS client namespace (UXRCE_DDS_NS / -n): topics rt/<namespace>/fmu/...; empty: rt/fmu/...",
       "", {}, {}, {}});
  ThrustMapping mapping;
  mapping.hover_thrust = DeclareParameter<double>(
      "hover_thrust", mapping.hover_thrust,
      {"normalised collective thrust that hovers the vehicle (PX4 MPC_THR_HOVER)", "", 0.05, 0.95, {}});
  mapping.hover_thrust_n = DeclareParameter<double>(
      "hover_thrust_n", mapping.hover_thrust_n,
      {"collective thrust that hover_thrust produces: the weight m g of the vehicle MPC_THR_HOVER was identified with", "N", 0.1, 1000.0, {}});
  const double rate_hz = DeclareParameter<double>(
      "rate_hz", 50.0, {"client step rate (acks, retries, heartbeat pacing)", "Hz", 10.0, 1000.0, {}});
  OffboardClientOptions o;
  o.heartbeat_rate_hz = DeclareParameter<double>(
      "heartbeat_rate_hz", o.heartbeat_rate_hz, {"OffboardControlMode rate (PX4 needs >= 2 Hz)", "Hz", 2.0, 100.0, {}});
  o.stack_timeout_s = DeclareParameter<double>(
      "stack_timeout_s", o.stack_timeout_s,
      {"no attitude_thrust_command this long: stop the heartbeat (PX4 then fails safe)", "s", 0.01, 5.0, {}});
  o.stream_before_switch_s = DeclareParameter<double>(
      "stream_before_switch_s", o.stream_before_switch_s,
      {"heartbeats and setpoints streamed this long before asking for offboard", "s", 0.0, 10.0, {}});
  o.ack_timeout_s = DeclareParameter<double>(
      "ack_timeout_s", o.ack_timeout_s, {"wait this long for a VehicleCommandAck before sending again", "s", 0.01, 10.0, {}});
  o.retry_interval_s = DeclareParameter<double>(
      "retry_interval_s", o.retry_interval_s, {"after a rejected command, before the next attempt", "s", 0.0, 10.0, {}});
  o.max_attempts = static_cast<int>(DeclareParameter<int64_t>(
      "max_attempts", o.max_attempts, {"attempts per command before giving up", "", 1.0, 100.0, {}}));
  o.arm_thrust_fraction = DeclareParameter<double>(
      "arm_thrust_fraction", o.arm_thrust_fraction,
      {"arm when the stack asks for at least this fraction of hover_thrust_n", "", 0.0, 2.0, {}});
  o.target_system = static_cast<uint8_t>(DeclareParameter<int64_t>(
      "target_system", o.target_system, {"PX4's MAV_SYS_ID (1 + instance in multi-vehicle SITL)", "", 0.0, 255.0, {}}));
  o.target_component = static_cast<uint8_t>(DeclareParameter<int64_t>(
      "target_component", o.target_component, {"PX4's MAVLink component (1: autopilot)", "", 0.0, 255.0, {}}));
  o.source_system = static_cast<uint8_t>(DeclareParameter<int64_t>(
      "source_system", o.source_system, {"our VehicleCommand.source_system", "", 0.0, 255.0, {}}));
  o.source_component = static_cast<uint16_t>(DeclareParameter<int64_t>(
      "source_component", o.source_component, {"our VehicleCommand.source_component", "", 0.0, 65535.0, {}}));
  const bool publish_imu = DeclareParameter<bool>(
      "publish_imu", true, {"publish PX4's IMU (sensor_combined) as rt/<a>/imu", "", {}, {}, {}});
  const std::string timestamps = DeclareParameter<std::string>(
      "px4_timestamps", "estimate",
      {"PX4's timestamps: synced (already the container's clock: the simulator, UXRCE_DDS_SYNCT on the same "
       "time base) or estimate (offset from the smallest arrival delay over 2 s)",
       "", {}, {}, {"synced", "estimate"}});
  px4_clock_ = Px4Clock(timestamps == "synced" ? Px4Clock::Mode::kSynced : Px4Clock::Mode::kEstimate);
  if (const std::string e = mapping.Validate(); !e.empty()) throw runtime::ParameterError(e);
  if (const std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);
  client_ = std::make_unique<OffboardClient>(o, mapping);

  mode_pub_ = CreatePublisher<px4_msgs::msg::OffboardControlMode>(Px4Topic(ns, "in", "offboard_control_mode"), "sensor");
  setpoint_pub_ = CreatePublisher<px4_msgs::msg::VehicleAttitudeSetpoint>(
      Px4Topic(ns, "in", "vehicle_attitude_setpoint"), "sensor");
  command_pub_ = CreatePublisher<px4_msgs::msg::VehicleCommand>(Px4Topic(ns, "in", "vehicle_command"), "sensor");
  fcu_pub_ = CreatePublisher<magpie_msgs::msg::FcuStatus>(AgentTopic("fcu/status"), "latched");
  imu_published_ = imu_rejected_ = 0;
  if (publish_imu) {
    imu_pub_ = CreatePublisher<sensor_msgs::msg::Imu>(AgentTopic("imu"), "sensor");
    imu_sub_ = CreateSubscription<px4_msgs::msg::SensorCombined>(
        Px4Topic(ns, "out", "sensor_combined"), "sensor",
        [this](const px4_msgs::msg::SensorCombined& m) { OnSensorCombined(m); });
  }
  fcu_published_ns_ = -1;
  stack_sub_ = CreateSubscription<magpie_msgs::msg::AttitudeThrustCommand>(
      AgentTopic("attitude_thrust_command"), "command",
      [this](const magpie_msgs::msg::AttitudeThrustCommand& m) { OnCommand(m); });
  status_sub_ = CreateSubscription<px4_msgs::msg::VehicleStatus>(
      Px4Topic(ns, "out", "vehicle_status"), "sensor", [this](const px4_msgs::msg::VehicleStatus& m) {
        client_->OnStatus(NowNs(), {m.arming_state(), m.nav_state(), m.nav_state_user_intention(),
                                    m.failsafe(), m.pre_flight_checks_pass()});
        Log();
      });
  ack_sub_ = CreateSubscription<px4_msgs::msg::VehicleCommandAck>(
      Px4Topic(ns, "out", "vehicle_command_ack"), "sensor", [this](const px4_msgs::msg::VehicleCommandAck& m) {
        client_->OnAck(NowNs(), {m.command(), m.result(), m.result_param1(), m.target_system(),
                                 m.target_component()});
        Log();
      });
  odometry_sub_ = CreateSubscription<px4_msgs::msg::VehicleOdometry>(
      Px4Topic(ns, "out", "vehicle_odometry"), "sensor", [this](const px4_msgs::msg::VehicleOdometry& m) {
        if (m.pose_frame() != kPoseFrameNed) return;  // FRD world frames carry no heading
        const auto& q = m.q();
        client_->OnOdometry(NowNs(), Eigen::Quaterniond(q[0], q[1], q[2], q[3]));
      });
  timer_ = CreateTimer(1.0 / rate_hz, [this] { Tick(); });
  log().Info() << "PX4 on " << Px4Topic(ns, "in", "...") << " / " << Px4Topic(ns, "out", "...")
               << ", target system " << static_cast<int>(o.target_system) << ", hover thrust "
               << mapping.hover_thrust << " = " << mapping.hover_thrust_n << " N";
  return CallbackReturn::kSuccess;
}

CallbackReturn Px4BridgeComponent::OnCleanup() {
  timer_.reset();
  stack_sub_.reset();
  status_sub_.reset();
  ack_sub_.reset();
  odometry_sub_.reset();
  mode_pub_.reset();
  setpoint_pub_.reset();
  command_pub_.reset();
  fcu_pub_.reset();
  imu_sub_.reset();
  imu_pub_.reset();
  client_.reset();
  return CallbackReturn::kSuccess;
}

void Px4BridgeComponent::OnCommand(const magpie_msgs::msg::AttitudeThrustCommand& m) {
  const std::optional<AttitudeSetpoint> s =
      client_->OnStackCommand(NowNs(), {m.roll(), m.pitch(), m.yaw_rate(), m.thrust()});
  if (!s) return;
  px4_msgs::msg::VehicleAttitudeSetpoint& out = setpoint_msg_;
  out.timestamp(NowUs());
  out.roll_body(s->roll_body);
  out.pitch_body(s->pitch_body);
  out.yaw_body(s->yaw_body);
  out.yaw_sp_move_rate(s->yaw_sp_move_rate);
  out.q_d(s->q_d);
  out.thrust_body(s->thrust_body);
  out.reset_integral(false);
  out.fw_control_yaw_wheel(false);
  setpoint_pub_->Publish(out);
}

void Px4BridgeComponent::Tick() {
  const OffboardClient::Output out = client_->Step(NowNs());
  if (out.heartbeat) {
    px4_msgs::msg::OffboardControlMode m;
    m.timestamp(NowUs());
    m.attitude(true);  // position, velocity, acceleration, body_rate, thrust_and_torque, direct_actuator: false
    mode_pub_->Publish(m);
  }
  if (out.command) {
    const CommandOutput& c = *out.command;
    px4_msgs::msg::VehicleCommand m;
    m.timestamp(NowUs());
    m.param1(c.param1);
    m.param2(c.param2);
    m.param3(c.param3);
    m.param4(c.param4);
    m.param5(c.param5);
    m.param6(c.param6);
    m.param7(c.param7);
    m.command(c.command);
    m.target_system(c.target_system);
    m.target_component(c.target_component);
    m.source_system(c.source_system);
    m.source_component(c.source_component);
    m.confirmation(c.confirmation);
    m.from_external(c.from_external);
    command_pub_->Publish(m);
  }
  PublishLink();
  Log();
}

void Px4BridgeComponent::OnSensorCombined(const px4_msgs::msg::SensorCombined& m) {
  const int64_t now = NowNs();
  px4_clock_.Observe(now, m.timestamp());
  SensorCombinedInput in;
  in.timestamp_us = m.timestamp();
  in.gyro_rad = m.gyro_rad();
  in.gyro_integral_dt_us = m.gyro_integral_dt();
  in.accelerometer_timestamp_relative_us = m.accelerometer_timestamp_relative();
  in.accelerometer_m_s2 = m.accelerometer_m_s2();
  in.accelerometer_integral_dt_us = m.accelerometer_integral_dt();
  in.accelerometer_clipping = m.accelerometer_clipping();
  in.gyro_clipping = m.gyro_clipping();
  std::string why;
  const std::optional<ImuSample> s = MapSensorCombined(in, now, px4_clock_, &why);
  if (!s) {
    ++imu_rejected_;
    if (why != imu_reject_reason_) log().Warn() << "sensor_combined rejected: " << why << " (" << imu_rejected_ << " so far)";
    imu_reject_reason_ = why;
    return;
  }
  sensor_msgs::msg::Imu& out = imu_msg_;
  runtime::SetStampNs(out.header().stamp(), s->stamp_ns);
  out.header().frame_id(agent_id() + "/imu");
  out.orientation_covariance()[0] = -1.0;  // no orientation from this driver
  runtime::SetVector(out.angular_velocity(), s->gyro_B_radps);
  runtime::SetVector(out.linear_acceleration(), s->accel_B_mps2);
  if (imu_pub_->Publish(out)) ++imu_published_;
}

void Px4BridgeComponent::PublishLink() {
  const int64_t now = NowNs();
  const OffboardClient::Link l = client_->link(now);
  magpie_msgs::msg::FcuStatus m;
  m.connected(l.connected);
  m.armed(l.connected && l.armed);
  m.offboard(l.connected && l.offboard);
  m.failsafe(l.connected && l.failsafe);
  m.fcu_preflight_pass(l.connected && l.fcu_preflight_pass);
  m.mode(l.status_known ? NavStateName(l.nav_state) : "");
  m.phase(ToString(client_->phase()));
  const bool changed = m.connected() != fcu_msg_.connected() || m.armed() != fcu_msg_.armed() ||
                       m.offboard() != fcu_msg_.offboard() || m.failsafe() != fcu_msg_.failsafe() ||
                       m.fcu_preflight_pass() != fcu_msg_.fcu_preflight_pass() || m.mode() != fcu_msg_.mode() ||
                       m.phase() != fcu_msg_.phase();
  if (fcu_published_ns_ >= 0 && !changed && now - fcu_published_ns_ < 500'000'000) return;
  runtime::SetStampNs(m.header().stamp(), now);
  m.header().frame_id(agent_id() + "/fcu");
  fcu_pub_->Publish(m);
  fcu_msg_ = m;
  fcu_published_ns_ = now;
}

void Px4BridgeComponent::Log() {
  for (const std::string& e : client_->TakeEvents()) {
    const bool bad = e.rfind("gave up", 0) == 0 || e.rfind("PX4 failsafe:", 0) == 0;
    if (bad) {
      log().Warn() << e;
    } else {
      log().Info() << e;
    }
  }
}

}  // namespace magpie::px4
