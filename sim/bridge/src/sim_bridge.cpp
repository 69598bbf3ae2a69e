#include "magpie/sim/sim_bridge.hpp"

#include "magpie/runtime/msg_convert.hpp"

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

  agents_.clear();
  agents_.resize(world_->num_agents());
  for (int i = 0; i < world_->num_agents(); ++i) {
    AgentIo& a = agents_[i];
    a.id = world_->agent_id(i);
    a.fcu = FcuFailsafe(fcu);
    const std::string ns = "rt/" + a.id + "/";
    a.imu = CreatePublisher<sensor_msgs::msg::Imu>(ns + "imu", "sensor");
    a.mag = CreatePublisher<sensor_msgs::msg::MagneticField>(ns + "magnetic_field", "sensor");
    a.gnss = CreatePublisher<sensor_msgs::msg::NavSatFix>(ns + "gnss/fix", "sensor");
    a.vio = CreatePublisher<nav_msgs::msg::Odometry>(ns + "vio/odometry", "sensor");
    a.battery = CreatePublisher<sensor_msgs::msg::BatteryState>(ns + "battery", "sensor");
    a.gripper = CreatePublisher<magpie_msgs::msg::GripperState>(ns + "gripper/raw", "sensor");
    a.truth = CreatePublisher<nav_msgs::msg::Odometry>("rt/truth/" + a.id + "/odometry", "sensor");
    if (camera_rate_hz_ > 0.0) {
      a.image = CreatePublisher<sensor_msgs::msg::Image>(ns + "camera/image_raw", "sensor");
      a.camera_info = CreatePublisher<sensor_msgs::msg::CameraInfo>(ns + "camera/camera_info", "latched");
      a.image_msg.width(camera_.width);
      a.image_msg.height(camera_.height);
      a.image_msg.encoding("rgb8");
      a.image_msg.step(static_cast<uint32_t>(camera_.width * 3));
      a.image_msg.data().resize(static_cast<size_t>(camera_.width) * camera_.height * 3);
    }
    a.command_sub = CreateSubscription<magpie_msgs::msg::AttitudeThrustCommand>(
        ns + "attitude_thrust_command", "command",
        [this, i](const magpie_msgs::msg::AttitudeThrustCommand& c) { OnCommand(i, c); });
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
    CheckCommandTimeout(i);
    PublishSensors(i);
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
  for (const auto& s : samples_.imu) {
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
    // Rendered straight into the message's buffer (no copy).
    f.image = cv::Mat(camera_.height, camera_.width, CV_8UC3, a.image_msg.data().data());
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
  SetHeader(a.image_msg.header(), stamp_ns, a.id + "/camera");
  // Frames nobody subscribed to are rendered (the camera runs) but not serialised.
  if (a.image->matched_readers() > 0) a.image->Publish(a.image_msg);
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
