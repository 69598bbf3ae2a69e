#include "magpie/sim/sim_bridge.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include "magpie/px4/frames.hpp"
#include "magpie/px4/px4_defs.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>


namespace magpie::sim {
namespace {
using runtime::CallbackReturn;

using runtime::SetQuaternion;
using runtime::SetVector;

template <class Header>
void SetHeader(Header& h, int64_t stamp_ns, const std::string& frame) {
  runtime::SetStampNs(h.stamp(), stamp_ns);
  h.frame_id(frame);
}

// The scenario's camera clutter, as the renderer draws it.
std::vector<Distractor> ToRenderDistractors(const std::vector<DistractorSpec>& specs) {
  std::vector<Distractor> out;
  for (const auto& d : specs) {
    Distractor r;
    switch (d.kind) {
      case DistractorKind::kSquare: r.kind = Distractor::kSquare; break;
      case DistractorKind::kRectangle: r.kind = Distractor::kRectangle; break;
      case DistractorKind::kTriangle: r.kind = Distractor::kTriangle; break;
      case DistractorKind::kStripe: r.kind = Distractor::kStripe; break;
    }
    r.center_W = {d.position.x(), d.position.y(), 0.0};
    r.size_m = d.size_m;
    r.aspect = d.aspect;
    r.yaw_rad = d.yaw_rad;
    r.color = d.color;
    out.push_back(r);
  }
  return out;
}

}  // namespace

CallbackReturn SimBridge::OnConfigure() {
  const std::string scenario_path = DeclareParameter<std::string>(
      "scenario", "", {"scenario YAML (docs/scenarios.md); required unless preset", "", {}, {}, {}});
  const int64_t seed = DeclareParameter<int64_t>(
      "seed", -1, {"RNG seed; -1 = the scenario's seed", "", -1.0, {}, {}});
  camera_rate_hz_ = DeclareParameter<double>(
      "camera_rate_hz", 15.0, {"downward camera frame rate (0 = no camera)", "Hz", 0.0, 60.0, {}});
  const int64_t width = DeclareParameter<int64_t>(
      "camera_width", 1024, {"image width (1024x768 default, 2048x1536 option)", "px", 16.0, 8192.0, {}});
  const int64_t height = DeclareParameter<int64_t>(
      "camera_height", 768, {"image height", "px", 16.0, 8192.0, {}});
  const double truth_rate_hz = DeclareParameter<double>(
      "truth_rate_hz", 50.0, {"ground-truth publish rate (evaluation only)", "Hz", 1.0, 1000.0, {}});
  const bool publish_clock = DeclareParameter<bool>(
      "publish_clock", false, {"publish rt/clock each step (agents in other processes)", "", {}, {}, {}});
  idle_command_ = DeclareParameter<std::string>(
      "idle_command", "idle",
      {"what a vehicle never commanded does: idle (motors off) or hover (built-in, 2 m)", "", {}, {},
       {"idle", "hover"}});
  FcuFailsafeOptions fcu;
  fcu.command_timeout_s = DeclareParameter<double>(
      "command_timeout_s", fcu.command_timeout_s,
      {"FCU failsafe: hold, then land, when no attitude command came for this long", "s", 0.01, 10.0, {}});
  fcu.hold_s = DeclareParameter<double>(
      "failsafe_hold_s", fcu.hold_s, {"FCU failsafe: hover in place this long before landing", "s", 0.0, 60.0, {}});
  fcu.land_speed_mps = DeclareParameter<double>(
      "failsafe_land_speed_mps", fcu.land_speed_mps, {"FCU failsafe descent speed", "m/s", 0.1, 3.0, {}});
  fcu.resume_s = DeclareParameter<double>(
      "failsafe_resume_s", fcu.resume_s,
      {"commands back without a gap this long before the stack takes over again", "s", 0.0, 60.0, {}});
  const std::string fcu_kind = DeclareParameter<std::string>(
      "fcu", "direct",
      {"what each vehicle's flight controller speaks: direct (rt/<a>/attitude_thrust_command) or "
       "px4 (PX4 v1.15 over uXRCE-DDS: px4_msgs on rt/<ns>/fmu/..., docs/sim.md PX4 mode)",
       "", {}, {}, {"direct", "px4"}});
  const std::string px4_prefix = DeclareParameter<std::string>(
      "px4_namespace_prefix", "px4_",
      {"fcu px4: agent i's topics are rt/<prefix><i+1>/fmu/... and its MAV_SYS_ID i+1 (empty: "
       "rt/fmu/..., one agent only)", "", {}, {}, {}});
  Px4CommanderOptions px4_options;
  px4_options.offboard_loss_timeout_s = DeclareParameter<double>(
      "px4_offboard_loss_timeout_s", px4_options.offboard_loss_timeout_s,
      {"fcu px4: offboard lost after this long without an OffboardControlMode (COM_OF_LOSS_T)", "s", 0.01, 10.0, {}});
  const double px4_hover_thrust = DeclareParameter<double>(
      "px4_hover_thrust", 0.0,
      {"fcu px4: normalised hover thrust of the emulated PX4 (MPC_THR_HOVER); 0: the vehicle's "
       "own, m g / (6 rotor_max_thrust_n), i.e. normalised thrust 1 = every rotor at its maximum",
       "", 0.0, 0.95, {}});
  const double px4_status_rate_hz = DeclareParameter<double>(
      "px4_status_rate_hz", 5.0, {"fcu px4: VehicleStatus rate (and at each change)", "Hz", 0.5, 100.0, {}});
  const double px4_odometry_rate_hz = DeclareParameter<double>(
      "px4_odometry_rate_hz", 100.0, {"fcu px4: VehicleOdometry rate", "Hz", 1.0, 400.0, {}});
  const int render_threads = static_cast<int>(DeclareParameter<int64_t>(
      "render_threads", 1,
      {"worker threads rendering the camera frames in bands besides the executor thread (which "
       "renders the bands left when it needs the frames)",
       "",
       0.0,
       64.0,
       {}}));
  const int render_bands = static_cast<int>(DeclareParameter<int64_t>(
      "render_bands", 4,
      {"bands of rows each frame is split into, the unit of work of the render threads", "", 1.0,
       64.0, {}}));
  camera_latency_ns_ = runtime::SToNs(DeclareParameter<double>(
      "camera_latency_s", 0.03,
      {"exposure to publication: frames are stamped at exposure and render on the render "
       "threads while the world steps on (0: rendered and published in the exposure tick)",
       "s",
       0.0,
       1.0,
       {}}));
  stop_when_finished_ = DeclareParameter<bool>(
      "stop_when_finished", true,
      {"stop the container when all objects are delivered, all crashed or the time limit", "", {}, {}, {}});
  const std::string octomap_file = DeclareParameter<std::string>(
      "octomap_file", "", {"export the static obstacles as OctoMap .bt here (empty: no)", "", {}, {}, {}});

  Scenario scenario;
  if (preset_) {
    scenario = *preset_;
  } else {
    if (scenario_path.empty()) {
      throw std::runtime_error("parameter scenario: expected a scenario file, got nothing");
    }
    std::optional<uint64_t> seed_override;
    if (seed >= 0) seed_override = static_cast<uint64_t>(seed);
    ScenarioLoadResult r = LoadScenarioFile(scenario_path, seed_override);
    if (!r.ok()) {
      std::string text;
      for (const auto& e : r.errors) text += (text.empty() ? "" : " | ") + e;
      throw std::runtime_error(text);
    }
    scenario = *r.scenario;
  }
  world_ = std::make_unique<World>(scenario, seed >= 0 ? static_cast<uint64_t>(seed) : scenario.seed);
  if (!octomap_file.empty()) {
    std::string error;
    if (!world_->ExportOctomap(octomap_file, &error)) throw std::runtime_error(error);
  }

  camera_ = CameraModel::Default(static_cast<int>(width), static_cast<int>(height));
  render_options_ = RenderOptions();
  render_options_.ground_seed = world_->scenario().seed;

  px4_mode_ = fcu_kind == "px4";
  if (px4_mode_ && px4_prefix.empty() && world_->num_agents() > 1) {
    throw std::runtime_error("parameter px4_namespace_prefix: expected a prefix with " +
                             std::to_string(world_->num_agents()) + " agents, got nothing");
  }
  px4_status_period_ns_ = runtime::SToNs(1.0 / px4_status_rate_hz);
  px4_odometry_period_ns_ = runtime::SToNs(1.0 / px4_odometry_rate_hz);
  next_px4_status_ns_ = next_px4_odometry_ns_ = 0;
  agents_.clear();
  agents_.resize(world_->num_agents());
  for (int i = 0; i < world_->num_agents(); ++i) {
    AgentIo& a = agents_[i];
    a.id = world_->agent_id(i);
    a.fcu = FcuFailsafe(fcu);
    const std::string ns = "rt/" + a.id + "/";
    if (!px4_mode_) a.imu = CreatePublisher<sensor_msgs::msg::Imu>(ns + "imu", "sensor");
    a.mag = CreatePublisher<sensor_msgs::msg::MagneticField>(ns + "magnetic_field", "sensor");
    a.gnss = CreatePublisher<sensor_msgs::msg::NavSatFix>(ns + "gnss/fix", "sensor");
    a.vio = CreatePublisher<nav_msgs::msg::Odometry>(ns + "vio/odometry", "sensor");
    a.battery = CreatePublisher<sensor_msgs::msg::BatteryState>(ns + "battery", "sensor");
    a.gripper = CreatePublisher<magpie_msgs::msg::GripperState>(ns + "gripper/raw", "sensor");
    a.truth = CreatePublisher<nav_msgs::msg::Odometry>("rt/truth/" + a.id + "/odometry", "sensor");
    if (camera_rate_hz_ > 0.0) {
      a.image = CreatePublisher<sensor_msgs::msg::Image>(ns + "camera/image_raw", "sensor");
      a.camera_info = CreatePublisher<sensor_msgs::msg::CameraInfo>(ns + "camera/camera_info", "latched");
    }
    if (px4_mode_) {
      // The vehicle is a PX4: px4_msgs in and out, no attitude_thrust_command (sim.md PX4 mode).
      const auto& v = world_->scenario().agents[i].vehicle;
      Px4CommanderOptions o = px4_options;
      o.failsafe = fcu;
      o.thrust.hover_thrust_n = v.mass_kg * 9.80665;
      o.thrust.hover_thrust = px4_hover_thrust > 0.0
                                  ? px4_hover_thrust
                                  : o.thrust.hover_thrust_n / (6.0 * v.rotor_max_thrust_n);
      o.system_id = static_cast<uint8_t>(i + 1);
      if (const std::string e = o.Validate(); !e.empty()) {
        throw std::runtime_error("agent " + a.id + ": emulated PX4: " + e);
      }
      a.px4 = std::make_unique<Px4Commander>(o);
      const std::string px4_ns = px4_prefix.empty() ? "" : px4_prefix + std::to_string(i + 1);
      a.px4_status_pub = CreatePublisher<px4_msgs::msg::VehicleStatus>(
          px4::Px4Topic(px4_ns, "out", "vehicle_status"), "sensor");
      a.px4_ack_pub = CreatePublisher<px4_msgs::msg::VehicleCommandAck>(
          px4::Px4Topic(px4_ns, "out", "vehicle_command_ack"), "sensor");
      a.px4_odometry_pub = CreatePublisher<px4_msgs::msg::VehicleOdometry>(
          px4::Px4Topic(px4_ns, "out", "vehicle_odometry"), "sensor");
      a.px4_imu_pub = CreatePublisher<px4_msgs::msg::SensorCombined>(
          px4::Px4Topic(px4_ns, "out", "sensor_combined"), "sensor");
      a.px4_mode_sub = CreateSubscription<px4_msgs::msg::OffboardControlMode>(
          px4::Px4Topic(px4_ns, "in", "offboard_control_mode"), "sensor",
          [this, i](const px4_msgs::msg::OffboardControlMode& m) {
            agents_[i].px4->OnOffboardControlMode(world_->now_ns(), m.position(), m.velocity(),
                                                  m.acceleration(), m.attitude(), m.body_rate(),
                                                  m.thrust_and_torque(), m.direct_actuator());
          });
      a.px4_setpoint_sub = CreateSubscription<px4_msgs::msg::VehicleAttitudeSetpoint>(
          px4::Px4Topic(px4_ns, "in", "vehicle_attitude_setpoint"), "sensor",
          [this, i](const px4_msgs::msg::VehicleAttitudeSetpoint& m) {
            px4::AttitudeSetpoint s;
            s.roll_body = m.roll_body();
            s.pitch_body = m.pitch_body();
            s.yaw_body = m.yaw_body();
            s.yaw_sp_move_rate = m.yaw_sp_move_rate();
            s.q_d = m.q_d();
            s.thrust_body = m.thrust_body();
            AgentIo& io = agents_[i];
            if (io.px4->OnAttitudeSetpoint(world_->now_ns(), s)) {
              ++io.counters.commands;
            } else {
              ++io.counters.commands_rejected;
            }
          });
      a.px4_command_sub = CreateSubscription<px4_msgs::msg::VehicleCommand>(
          px4::Px4Topic(px4_ns, "in", "vehicle_command"), "sensor",
          [this, i](const px4_msgs::msg::VehicleCommand& m) {
            AgentIo& io = agents_[i];
            Px4CommandIn c;
            c.command = m.command();
            c.param1 = m.param1();
            c.param2 = m.param2();
            c.param3 = m.param3();
            c.param4 = m.param4();
            c.param5 = m.param5();
            c.param6 = m.param6();
            c.param7 = m.param7();
            c.target_system = m.target_system();
            c.target_component = m.target_component();
            c.source_system = m.source_system();
            c.source_component = m.source_component();
            const std::optional<Px4AckOut> ack = io.px4->OnCommand(world_->now_ns(), c, world_->vehicle_state(i));
            if (!ack) return;
            ++io.counters.px4_vehicle_commands;
            if (ack->result != px4::kResultAccepted) ++io.counters.px4_commands_rejected;
            px4_msgs::msg::VehicleCommandAck out;
            out.timestamp(static_cast<uint64_t>(world_->now_ns() / 1000));
            out.command(ack->command);
            out.result(ack->result);
            out.result_param1(ack->result_param1);
            out.result_param2(0);
            out.target_system(ack->target_system);
            out.target_component(ack->target_component);
            out.from_external(false);
            io.px4_ack_pub->Publish(out);
            if (ack->result != px4::kResultAccepted) {
              log().Info() << io.id << ": PX4: command " << ack->command << " "
                           << px4::ResultName(ack->result);
            }
          });
    } else {
      a.command_sub = CreateSubscription<magpie_msgs::msg::AttitudeThrustCommand>(
          ns + "attitude_thrust_command", "command",
          [this, i](const magpie_msgs::msg::AttitudeThrustCommand& c) { OnCommand(i, c); });
    }
    a.pulse_sub = CreateSubscription<magpie_msgs::msg::GripperCommand>(
        ns + "gripper/pulse", "command", [this, i](const magpie_msgs::msg::GripperCommand& c) {
          GripperCommand g;
          g.magnet_on = c.action() != magpie_msgs::msg::GripperCommand_Constants::ACTION_DEMAGNETIZE;
          world_->SetGripper(i, g);
        });
  }
  render_pool_.reset();
  if (camera_rate_hz_ > 0.0) {
    render_pool_ = std::make_unique<RenderPool>(camera_, render_options_, render_threads,
                                                render_bands);
  }
  distractors_ = ToRenderDistractors(world_->distractors());
  if (publish_clock) clock_pub_ = CreatePublisher<rosgraph_msgs::msg::Clock>("rt/clock", "sensor");
  camera_period_ns_ = camera_rate_hz_ > 0.0 ? runtime::SToNs(1.0 / camera_rate_hz_) : 0;
  truth_period_ns_ = runtime::SToNs(1.0 / truth_rate_hz);
  next_camera_ns_ = next_truth_ns_ = 0;
  timer_ = CreateTimer(runtime::NsToS(world_->physics_step_ns()), [this] { Tick(); });
  log().Info() << "scenario '" << world_->scenario().name << "': " << world_->num_agents()
               << " agents, " << world_->objects().size() << " objects, physics "
               << world_->scenario().physics_rate_hz << " Hz, camera " << camera_.width << "x"
               << camera_.height << " at " << camera_rate_hz_ << " Hz";
  return CallbackReturn::kSuccess;
}

CallbackReturn SimBridge::OnCleanup() {
  render_pool_.reset();  // finishes a pending round: the workers write into agents_' buffers
  frame_stamp_ns_ = -1;
  agents_.clear();
  timer_.reset();
  clock_pub_.reset();
  world_.reset();
  return CallbackReturn::kSuccess;
}

void SimBridge::Tick() {
  world_->StepOnce();
  const int64_t now = world_->now_ns();
  for (int i = 0; i < world_->num_agents(); ++i) {
    if (px4_mode_) {
      Px4Step(i);
    } else {
      CheckCommandTimeout(i);
    }
    PublishSensors(i);
  }
  if (px4_mode_) {
    const bool status_due = now >= next_px4_status_ns_;
    if (status_due) next_px4_status_ns_ += px4_status_period_ns_;
    for (int i = 0; i < world_->num_agents(); ++i) {
      // At the rate, and at once after a change (arming, mode, failsafe).
      if (agents_[i].px4->TakeStatusChanged() || status_due) PublishPx4Status(i);
    }
    if (now >= next_px4_odometry_ns_) {
      next_px4_odometry_ns_ += px4_odometry_period_ns_;
      for (int i = 0; i < world_->num_agents(); ++i) PublishPx4Odometry(i);
    }
  }
  if (frame_stamp_ns_ >= 0 && now >= frame_stamp_ns_ + camera_latency_ns_) FinishFrames();
  if (camera_period_ns_ > 0 && now >= next_camera_ns_) {
    next_camera_ns_ += camera_period_ns_;
    RenderCameras();
  }
  if (now >= next_truth_ns_) {
    next_truth_ns_ += truth_period_ns_;
    for (int i = 0; i < world_->num_agents(); ++i) PublishTruth(i);
  }
  if (clock_pub_) {
    rosgraph_msgs::msg::Clock c;
    runtime::SetStampNs(c.clock(), now);
    clock_pub_->Publish(c);
  }
  if (stop_when_finished_ && world_->finished()) {
    log().Info() << "world finished at t = " << world_->now_s() << " s: "
                 << world_->score().delivered() << "/" << world_->score().objects_total
                 << " objects delivered";
    RequestShutdown();
  }
}

void SimBridge::PublishSensors(int agent) {
  AgentIo& a = agents_[agent];
  samples_.clear();
  world_->TakeSensorSamples(agent, &samples_);
  const double imu_period_us = 1e6 / world_->scenario().agents[agent].sensors.imu.rate_hz;
  for (const auto& s : samples_.imu) {
    if (a.px4_imu_pub) {
      // PX4's SensorCombined: FRD, float, its timestamp the sample time (PX4's clock is the
      // world's here), each sensor's period as its integration time.
      px4_msgs::msg::SensorCombined m;
      m.timestamp(static_cast<uint64_t>(s.stamp_ns / 1000));
      const Eigen::Vector3d w = px4::FluToFrd(s.gyro_B_radps), f = px4::FluToFrd(s.accel_B_mps2);
      m.gyro_rad({static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z())});
      m.gyro_integral_dt(static_cast<uint32_t>(std::lround(imu_period_us)));
      m.accelerometer_timestamp_relative(0);
      m.accelerometer_m_s2({static_cast<float>(f.x()), static_cast<float>(f.y()), static_cast<float>(f.z())});
      m.accelerometer_integral_dt(static_cast<uint32_t>(std::lround(imu_period_us)));
      a.px4_imu_pub->Publish(m);
      ++a.counters.imu;
      continue;
    }
    sensor_msgs::msg::Imu m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/imu");
    m.orientation_covariance()[0] = -1.0;  // no orientation estimate from this driver
    SetVector(m.angular_velocity(), s.gyro_B_radps);
    SetVector(m.linear_acceleration(), s.accel_B_mps2);
    a.imu->Publish(m);
    ++a.counters.imu;
  }
  for (const auto& s : samples_.magnetometer) {
    sensor_msgs::msg::MagneticField m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/imu");
    SetVector(m.magnetic_field(), s.field_B_t);
    a.mag->Publish(m);
    ++a.counters.magnetometer;
  }
  for (const auto& s : samples_.gps) {
    sensor_msgs::msg::NavSatFix m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/gnss");
    m.status().status(static_cast<int8_t>(NavSatStatusOf(s.mode)));
    m.status().service(sensor_msgs::msg::NavSatStatus_Constants::SERVICE_GPS);
    m.latitude(s.position.latitude_deg);
    m.longitude(s.position.longitude_deg);
    m.altitude(s.position.altitude_m);
    for (int k = 0; k < 3; ++k) m.position_covariance()[4 * k] = s.position_std_enu_m[k] * s.position_std_enu_m[k];
    m.position_covariance_type(sensor_msgs::msg::NavSatFix_Constants::COVARIANCE_TYPE_DIAGONAL_KNOWN);
    a.gnss->Publish(m);
    ++a.counters.gnss;
  }
  for (const auto& s : samples_.vio) {
    nav_msgs::msg::Odometry m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/vio_odom");
    m.child_frame_id(a.id + "/base_link");
    SetVector(m.pose().pose().position(), s.p_OB);
    SetQuaternion(m.pose().pose().orientation(), s.q_OB);
    SetVector(m.twist().twist().linear(), s.v_OB_B);
    SetVector(m.twist().twist().angular(), s.w_B);
    for (int k = 0; k < 3; ++k) {
      m.pose().covariance()[7 * k] = s.position_std_m * s.position_std_m;
      m.pose().covariance()[7 * (k + 3)] = s.attitude_std_rad * s.attitude_std_rad;
      m.twist().covariance()[7 * k] = s.velocity_std_mps * s.velocity_std_mps;
    }
    a.vio->Publish(m);
    ++a.counters.vio;
  }
  for (const auto& s : samples_.battery) {
    sensor_msgs::msg::BatteryState m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/battery");
    m.voltage(static_cast<float>(s.voltage_v));
    m.current(static_cast<float>(-s.current_a));  // ROS: negative while discharging
    m.charge(static_cast<float>(s.charge_ah));
    m.capacity(static_cast<float>(s.capacity_ah));
    m.design_capacity(static_cast<float>(s.capacity_ah));
    m.percentage(static_cast<float>(s.percentage));
    m.temperature(std::nanf(""));
    m.power_supply_status(sensor_msgs::msg::BatteryState_Constants::POWER_SUPPLY_STATUS_DISCHARGING);
    m.power_supply_health(sensor_msgs::msg::BatteryState_Constants::POWER_SUPPLY_HEALTH_GOOD);
    m.power_supply_technology(sensor_msgs::msg::BatteryState_Constants::POWER_SUPPLY_TECHNOLOGY_LIPO);
    m.present(true);
    a.battery->Publish(m);
    ++a.counters.battery;
  }
  for (const auto& s : samples_.gripper) {
    magpie_msgs::msg::GripperState m;
    SetHeader(m.header(), s.stamp_ns, a.id + "/gripper");
    m.magnet(static_cast<uint8_t>(s.magnet));
    for (int k = 0; k < 4; ++k) m.hall()[k] = static_cast<float>(s.hall_t[k] * 1e3);  // T -> mT
    m.contact(false);  // raw MCU data: the gripper component infers contact
    a.gripper->Publish(m);
    ++a.counters.gripper;
  }
}

void SimBridge::RenderCameras() {
  if (frame_stamp_ns_ >= 0) FinishFrames();  // latency >= period: the previous round first
  // The world is read here, on the executor thread; the pool's threads only read these copies.
  Scene scene;
  for (const auto& d : world_->RenderDiscs()) {
    Disc disc;
    disc.center_W = d.p_W;
    disc.normal_W = d.normal_W;
    disc.diameter_m = d.diameter_m;
    disc.color = d.color;
    scene.discs.push_back(disc);
  }
  scene.distractors = distractors_;
  std::vector<RenderPool::Frame> frames(world_->num_agents());
  for (int i = 0; i < world_->num_agents(); ++i) {
    AgentIo& a = agents_[i];
    RenderPool::Frame& f = frames[i];
    f.T_WC = world_->T_WC(i);
    f.seed = (static_cast<uint64_t>(i) << 40) ^ a.counters.images;
    // Retraction rounded to 5 mm: the renderer caches the gripper's image per value.
    f.gripper_retraction_m =
        std::clamp(std::round(world_->gripper_retraction_m(i) / 0.005) * 0.005, 0.0, 0.5);
    // Rendered straight into the buffer of the message to publish (no copy).
    a.frame = a.image->Loan();
    a.frame->width(camera_.width);
    a.frame->height(camera_.height);
    a.frame->encoding("rgb8");
    a.frame->step(static_cast<uint32_t>(camera_.width * 3));
    a.frame->data().resize(static_cast<size_t>(camera_.width) * camera_.height * 3);
    f.image = cv::Mat(camera_.height, camera_.width, CV_8UC3, a.frame->data().data());
  }
  frame_stamp_ns_ = world_->now_ns();
  // Bands go to the pool's workers at once; the executor thread steps the world meanwhile and
  // renders the bands left when the frames are due (at once with latency 0). Each band gives
  // the same bytes on any thread and the frames are published on the executor thread in agent
  // order at a fixed simulated time, so the run stays deterministic.
  render_pool_->Start(scene, std::move(frames));
  if (camera_latency_ns_ == 0) FinishFrames();
}

void SimBridge::FinishFrames() {
  render_pool_->Finish();
  for (int i = 0; i < world_->num_agents(); ++i) PublishFrame(i, frame_stamp_ns_);
  frame_stamp_ns_ = -1;
}

void SimBridge::PublishFrame(int agent, int64_t stamp_ns) {
  AgentIo& a = agents_[agent];
  if (a.counters.images == 0) {
    sensor_msgs::msg::CameraInfo info;
    SetHeader(info.header(), stamp_ns, a.id + "/camera");
    info.width(camera_.width);
    info.height(camera_.height);
    info.distortion_model("plumb_bob");
    info.d().assign(camera_.d.begin(), camera_.d.end());
    info.k() = {camera_.fx, 0.0, camera_.cx, 0.0, camera_.fy, camera_.cy, 0.0, 0.0, 1.0};
    info.r() = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    info.p() = {camera_.fx, 0.0, camera_.cx, 0.0, 0.0, camera_.fy, camera_.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
    a.camera_info->Publish(info);
  }
  SetHeader(a.frame->header(), stamp_ns, a.id + "/camera");
  // Frames nobody subscribed to are rendered (the camera runs) but not handed over.
  if (a.image->matched_readers() > 0) {
    a.image->Publish(std::move(a.frame));
  } else {
    a.frame.reset();  // back to the publisher's pool
  }
  ++a.counters.images;
  ++frames_rendered_;
}

void SimBridge::PublishTruth(int agent) {
  const MulticopterState& s = world_->vehicle_state(agent);
  nav_msgs::msg::Odometry m;
  SetHeader(m.header(), world_->now_ns(), "world");
  m.child_frame_id(agents_[agent].id + "/base_link");
  SetVector(m.pose().pose().position(), s.p_WB);
  SetQuaternion(m.pose().pose().orientation(), s.q_WB);
  SetVector(m.twist().twist().linear(), s.q_WB.conjugate() * s.v_WB_W);
  SetVector(m.twist().twist().angular(), s.w_B);
  agents_[agent].truth->Publish(m);
}

void SimBridge::OnCommand(int agent, const magpie_msgs::msg::AttitudeThrustCommand& c) {
  AgentIo& a = agents_[agent];
  const bool ok = std::isfinite(c.roll()) && std::isfinite(c.pitch()) &&
                  std::isfinite(c.yaw_rate()) && std::isfinite(c.thrust()) && c.thrust() >= 0.0 &&
                  std::abs(c.roll()) < M_PI_2 && std::abs(c.pitch()) < M_PI_2;
  if (!ok) {
    ++a.counters.commands_rejected;
    return;
  }
  a.last_command = {c.roll(), c.pitch(), c.yaw_rate(), c.thrust()};
  a.last_command_ns = world_->now_ns();
  if (a.fcu.mode() == FcuMode::kOffboard) world_->SetAttitudeThrust(agent, a.last_command);
  ++a.counters.commands;
}

void SimBridge::CheckCommandTimeout(int agent) {
  AgentIo& a = agents_[agent];
  if (a.last_command_ns < 0) {
    if (idle_command_ == "hover") HoverCommand(agent);
    return;
  }
  // The flight controller's own failsafe (fcu_failsafe.hpp): hold, land, disarm; the stack
  // takes over again only from a safe state.
  const FcuMode before = a.fcu.mode();
  AttitudeThrustInput u;
  const bool failsafe =
      a.fcu.Step(world_->now_ns(), a.last_command_ns, world_->vehicle_state(agent),
                 world_->scenario().agents[agent].vehicle.mass_kg, 0.0, &u);
  if (failsafe) world_->SetAttitudeThrust(agent, u);
  if (a.fcu.mode() == before) return;
  log().Warn() << a.id << ": FCU " << ToString(before) << " -> " << ToString(a.fcu.mode());
  if (before == FcuMode::kOffboard) ++a.counters.command_timeouts;
  if (a.fcu.mode() == FcuMode::kOffboard) {
    ++a.counters.failsafe_resumptions;
    world_->SetAttitudeThrust(agent, a.last_command);
  }
}

void SimBridge::Px4Step(int agent) {
  AgentIo& a = agents_[agent];
  if (!a.px4->ever_heard() && idle_command_ == "hover") {
    HoverCommand(agent);  // magpie_sim alone: no companion yet
    return;
  }
  const FcuMode before = a.px4->failsafe_mode();
  const uint64_t disarms = a.px4->counters().auto_disarms;
  AttitudeThrustInput u;
  a.px4->Step(world_->now_ns(), world_->vehicle_state(agent),
              world_->scenario().agents[agent].vehicle.mass_kg, 0.0, &u);
  world_->SetAttitudeThrust(agent, u);
  const FcuMode after = a.px4->failsafe_mode();
  if (before == FcuMode::kOffboard && after != FcuMode::kOffboard) ++a.counters.command_timeouts;
  if (before != FcuMode::kOffboard && after == FcuMode::kOffboard) ++a.counters.failsafe_resumptions;
  a.counters.px4_auto_disarms += a.px4->counters().auto_disarms - disarms;
  for (const std::string& e : a.px4->TakeEvents()) log().Info() << a.id << ": PX4: " << e;
}

void SimBridge::PublishPx4Status(int agent) {
  const Px4StatusOut& s = agents_[agent].px4->status();
  px4_msgs::msg::VehicleStatus m;
  m.timestamp(static_cast<uint64_t>(world_->now_ns() / 1000));
  m.armed_time(s.armed_time_us);
  m.takeoff_time(s.takeoff_time_us);
  m.arming_state(s.arming_state);
  m.latest_arming_reason(s.latest_arming_reason);
  m.latest_disarming_reason(s.latest_disarming_reason);
  m.nav_state_timestamp(s.nav_state_timestamp_us);
  m.nav_state_user_intention(s.nav_state_user_intention);
  m.nav_state(s.nav_state);
  m.executor_in_charge(0);
  const uint32_t offboard_bit = 1u << px4::kNavStateOffboard;
  m.valid_nav_states_mask(offboard_bit);
  m.can_set_nav_states_mask(offboard_bit);
  m.failure_detector_status(0);
  m.hil_state(1);  // HIL_STATE_ON: a simulator's
  m.vehicle_type(px4::kVehicleTypeRotaryWing);
  m.failsafe(s.failsafe);
  m.system_type(px4::kMavTypeHexarotor);
  m.system_id(static_cast<uint8_t>(agent + 1));
  m.component_id(1);
  m.power_input_valid(true);
  m.pre_flight_checks_pass(s.pre_flight_checks_pass);
  agents_[agent].px4_status_pub->Publish(m);
}

void SimBridge::PublishPx4Odometry(int agent) {
  // PX4's own estimate (EKF2); here the vehicle state, as for the FCU's failsafe.
  const MulticopterState& s = world_->vehicle_state(agent);
  px4_msgs::msg::VehicleOdometry m;
  const uint64_t t_us = static_cast<uint64_t>(world_->now_ns() / 1000);
  m.timestamp(t_us);
  m.timestamp_sample(t_us);
  m.pose_frame(px4::kPoseFrameNed);
  const Eigen::Vector3d p = px4::EnuToNed(s.p_WB);
  const Eigen::Vector3d v = px4::EnuToNed(s.v_WB_W);
  const Eigen::Vector3d w = px4::FluToFrd(s.w_B);
  m.position({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
  m.q(px4::ToPx4Quaternion(px4::AttitudeEnuFluToNedFrd(s.q_WB)));
  m.velocity_frame(px4::kVelocityFrameNed);
  m.velocity({static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())});
  m.angular_velocity({static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z())});
  m.position_variance({1e-4f, 1e-4f, 1e-4f});
  m.orientation_variance({1e-6f, 1e-6f, 1e-6f});
  m.velocity_variance({1e-4f, 1e-4f, 1e-4f});
  m.reset_counter(0);
  m.quality(100);
  agents_[agent].px4_odometry_pub->Publish(m);
}

void SimBridge::HoverCommand(int agent) {
  // Built-in hover for `magpie_sim` alone (simulator-internal, so it may use the truth):
  // climb to 2 m above the start and hold.
  const MulticopterState& s = world_->vehicle_state(agent);
  const double mass = world_->scenario().agents[agent].vehicle.mass_kg;
  const double z_ref = world_->scenario().agents[agent].start.z() + 2.0;
  const double az = 2.0 * (z_ref - s.p_WB.z()) - 2.5 * s.v_WB_W.z();
  const double thrust = mass * (9.80665 + std::clamp(az, -3.0, 3.0));
  world_->SetAttitudeThrust(agent, {0.0, 0.0, 0.0, std::max(0.0, thrust)});
}

}  // namespace magpie::sim
