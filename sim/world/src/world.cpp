#include "magpie/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

uint64_t AgentSeed(uint64_t seed, const std::string& id, const char* what) {
  return common::DeriveSeed(seed, "agent/" + id + "/" + what);
}

VehicleTruth TruthOf(const Multicopter& mc, int64_t stamp_ns) {
  VehicleTruth t;
  t.stamp_ns = stamp_ns;
  t.p_WB = mc.state().p_WB;
  t.v_WB_W = mc.state().v_WB_W;
  t.q_WB = mc.state().q_WB;
  t.w_B = mc.state().w_B;
  t.specific_force_B = mc.specific_force_B();
  return t;
}

MulticopterState StartState(const AgentSpec& spec) {
  MulticopterState s;
  s.p_WB = spec.start;
  s.q_WB = QuaternionFromRollPitchYaw(0.0, 0.0, spec.start_yaw_rad);
  return s;
}

}  // namespace

void SensorSamples::clear() {
  imu.clear();
  magnetometer.clear();
  vio.clear();
  gps.clear();
  battery.clear();
  gripper.clear();
}

size_t SensorSamples::total() const {
  return imu.size() + magnetometer.size() + vio.size() + gps.size() + battery.size() +
         gripper.size();
}

struct World::Agent {
  Agent(const AgentSpec& spec, uint64_t seed, const common::LocalEnuFrame& enu)
      : vehicle(spec.vehicle, StartState(spec)),
        battery(spec.battery),
        gripper(spec.gripper, AgentSeed(seed, spec.id, "gripper")),
        imu(spec.sensors.imu, AgentSeed(seed, spec.id, "imu")),
        magnetometer(spec.sensors.magnetometer, AgentSeed(seed, spec.id, "magnetometer")),
        vio(spec.sensors.vio, TruthOf(vehicle, 0), AgentSeed(seed, spec.id, "vio")),
        gps(spec.sensors.gps, enu, AgentSeed(seed, spec.id, "gps")),
        battery_sensor(spec.sensors.battery, AgentSeed(seed, spec.id, "battery")),
        T_BC(spec.camera.T_BC()) {}

  Multicopter vehicle;
  Battery battery;
  Gripper gripper;
  ImuModel imu;
  MagnetometerModel magnetometer;
  VioModel vio;
  GpsModel gps;
  BatterySensorModel battery_sensor;
  Eigen::Isometry3d T_BC;
  AttitudeThrustInput input;
  FerrousContact contact;  // of the last step, for the Hall sensors
  SensorCounts counts;
  bool crash_recorded = false;
  bool in_obstacle_contact = false;
  bool gripper_failed = false;  // the EPM ignores pulses (scenario gripper_failure)
  std::vector<bool> in_vehicle_contact;
};

World::World(const Scenario& scenario, uint64_t seed)
    : scenario_(scenario),
      enu_(scenario.geodetic_origin),
      obstacles_(scenario.boxes, scenario.cylinders),
      wind_(scenario.wind, common::DeriveSeed(seed, "wind")),
      object_rng_(common::DeriveSeed(seed, "objects")),
      step_ns_(
          std::max<int64_t>(1, static_cast<int64_t>(std::llround(1e9 / scenario.physics_rate_hz)))),
      dt_s_(step_ns_ * 1e-9) {
  for (const auto& spec : scenario_.agents) {
    agents_.push_back(std::make_unique<Agent>(spec, seed, enu_));
    agents_.back()->in_vehicle_contact.assign(scenario_.agents.size(), false);
  }
  for (size_t i = 0; i < scenario_.objects.size(); ++i) {
    ObjectState o;
    o.id = static_cast<int>(i);
    o.spec = scenario_.objects[i];
    o.p_W = Eigen::Vector3d(o.spec.position.x(), o.spec.position.y(), o.spec.thickness_m);
    o.heading_rad = o.spec.heading_rad;
    if (o.spec.kind == ObjectKind::kMoving) {
      o.v_W =
          Eigen::Vector3d(std::cos(o.heading_rad), std::sin(o.heading_rad), 0.0) * o.spec.speed_mps;
    }
    objects_.push_back(o);
  }
  score_.objects_total = static_cast<int>(objects_.size());
  score_.min_separation_m = kInf;
  score_.min_separation_airborne_m = kInf;
  UpdateContacts();  // initial separation
  for (auto& a : agents_) a->crash_recorded = a->vehicle.state().crashed;
  SampleSensors();  // the t = 0 samples, so every sensor's stamps sit on its rate grid
}

World::~World() = default;

void World::SetAttitudeThrust(int agent, const AttitudeThrustInput& input) {
  if (agent >= 0 && agent < num_agents()) agents_[agent]->input = input;
}

void World::SetGripper(int agent, const GripperCommand& command) {
  if (agent >= 0 && agent < num_agents() && !agents_[agent]->gripper_failed) {
    agents_[agent]->gripper.SetCommand(command);
  }
}

void World::SetGripperFailure(int agent, bool failed) {
  if (agent >= 0 && agent < num_agents()) agents_[agent]->gripper_failed = failed;
}

void World::SetGpsMode(int agent, GpsFixMode mode) {
  if (agent >= 0 && agent < num_agents()) agents_[agent]->gps.SetMode(mode);
}

void World::InjectGpsJump(int agent, const Eigen::Vector3d& offset_W_m, double duration_s) {
  if (agent >= 0 && agent < num_agents()) {
    agents_[agent]->gps.InjectJump(offset_W_m, duration_s, now_ns_);
  }
}

void World::SetVioDivergence(int agent, bool diverging) {
  if (agent >= 0 && agent < num_agents()) agents_[agent]->vio.SetDivergence(diverging);
}

void World::SetVioOutage(int agent, bool outage) {
  if (agent >= 0 && agent < num_agents()) agents_[agent]->vio.SetOutage(outage);
}

const MulticopterState& World::vehicle_state(int agent) const {
  return agents_.at(agent)->vehicle.state();
}
const Multicopter& World::vehicle(int agent) const { return agents_.at(agent)->vehicle; }
const Battery& World::battery(int agent) const { return agents_.at(agent)->battery; }
const Gripper& World::gripper(int agent) const { return agents_.at(agent)->gripper; }
const VioModel& World::vio(int agent) const { return agents_.at(agent)->vio; }

VehicleTruth World::truth(int agent) const { return TruthOf(agents_.at(agent)->vehicle, now_ns_); }

Eigen::Isometry3d World::T_WC(int agent) const {
  const auto& s = agents_.at(agent)->vehicle.state();
  Eigen::Isometry3d t_wb = Eigen::Isometry3d::Identity();
  t_wb.linear() = s.q_WB.toRotationMatrix();
  t_wb.translation() = s.p_WB;
  return t_wb * agents_.at(agent)->T_BC;
}

double World::gripper_retraction_m(int agent) const {
  const auto& a = *agents_.at(agent);
  const auto& s = a.vehicle.state();
  const Eigen::Matrix3d r_wb = s.q_WB.toRotationMatrix();
  const Eigen::Vector3d nominal = s.p_WB + r_wb * a.gripper.options().p_BG_m;
  double surface = 0.0;  // the ground
  const int held = a.gripper.held_object();
  if (held >= 0) {
    surface = objects_[held].spec.thickness_m;  // the held disc's bottom rests on the ground
  } else {
    for (const auto& o : objects_) {
      if (o.status != ObjectStatus::kOnGround) continue;
      if ((o.p_W.head<2>() - nominal.head<2>()).norm() <= 0.5 * o.spec.diameter_m) {
        surface = std::max(surface, o.p_W.z());
      }
    }
  }
  const double up_z = r_wb(2, 2);
  if (nominal.z() >= surface || up_z <= 0.1) return 0.0;
  return std::min(a.gripper.options().shaft_travel_m, (surface - nominal.z()) / up_z);
}

Eigen::Vector3d World::p_WG(int agent) const {
  const auto& a = *agents_.at(agent);
  const auto& s = a.vehicle.state();
  const Eigen::Matrix3d r_wb = s.q_WB.toRotationMatrix();
  return s.p_WB + r_wb * a.gripper.options().p_BG_m + gripper_retraction_m(agent) * r_wb.col(2);
}

std::vector<RenderDisc> World::RenderDiscs() const {
  std::vector<RenderDisc> out;
  for (const auto& o : objects_) {
    if (o.status == ObjectStatus::kDelivered) continue;
    RenderDisc d;
    d.id = o.id;
    d.p_W = o.p_W;
    d.diameter_m = o.spec.diameter_m;
    d.color = o.spec.color;
    d.carried = o.status == ObjectStatus::kCarried;
    d.carrier = o.carrier;
    if (d.carried) d.normal_W = agents_[o.carrier]->vehicle.state().q_WB * Eigen::Vector3d::UnitZ();
    out.push_back(d);
  }
  return out;
}

bool World::finished() const {
  if (time_limit_reached()) return true;
  if (score_.objects_total > 0 && score_.delivered() == score_.objects_total) return true;
  return std::all_of(agents_.begin(), agents_.end(),
                     [](const auto& a) { return a->vehicle.state().crashed; });
}

bool World::ExportOctomap(const std::string& path, std::string* error, double resolution_m,
                          size_t* occupied_voxels) const {
  const double res = resolution_m > 0.0 ? resolution_m : scenario_.octomap_resolution_m;
  return obstacles_.ExportOctomap(path, res, error, occupied_voxels);
}

void World::TakeSensorSamples(int agent, SensorSamples* out) {
  if (agent < 0 || agent >= num_agents()) return;
  Agent& a = *agents_[agent];
  const int64_t before[6] = {
      static_cast<int64_t>(out->imu.size()),     static_cast<int64_t>(out->magnetometer.size()),
      static_cast<int64_t>(out->vio.size()),     static_cast<int64_t>(out->gps.size()),
      static_cast<int64_t>(out->battery.size()), static_cast<int64_t>(out->gripper.size())};
  a.imu.Pop(now_ns_, &out->imu);
  a.magnetometer.Pop(now_ns_, &out->magnetometer);
  a.vio.Pop(now_ns_, &out->vio);
  a.gps.Pop(now_ns_, &out->gps);
  a.battery_sensor.Pop(now_ns_, &out->battery);
  a.gripper.Pop(now_ns_, &out->gripper);
  a.counts.imu += static_cast<int64_t>(out->imu.size()) - before[0];
  a.counts.magnetometer += static_cast<int64_t>(out->magnetometer.size()) - before[1];
  a.counts.vio += static_cast<int64_t>(out->vio.size()) - before[2];
  a.counts.gps += static_cast<int64_t>(out->gps.size()) - before[3];
  a.counts.battery += static_cast<int64_t>(out->battery.size()) - before[4];
  a.counts.gripper += static_cast<int64_t>(out->gripper.size()) - before[5];
}

const SensorCounts& World::sensor_counts(int agent) const { return agents_.at(agent)->counts; }

void World::Step(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || dt_s > 1e6) return;
  requested_ns_ = std::max(requested_ns_, now_ns_) + std::llround(dt_s * 1e9);
  StepTo(requested_ns_);
}

void World::StepTo(int64_t t_ns) {
  requested_ns_ = std::max(requested_ns_, t_ns);
  while (now_ns_ + step_ns_ <= t_ns) StepOnce();
}

void World::ApplyEvents() {
  // Restores of timed faults first.
  for (auto it = pending_restores_.begin(); it != pending_restores_.end();) {
    if (it->first <= now_ns_) {
      const int agent = it->second.first;
      if (it->second.second == 0) agents_[agent]->gps.SetMode(GpsFixMode::kFix);
      if (it->second.second == 1) agents_[agent]->vio.SetOutage(false);
      if (it->second.second == 2) agents_[agent]->vio.SetDivergence(false);
      if (it->second.second == 3) agents_[agent]->gripper_failed = false;
      it = pending_restores_.erase(it);
    } else {
      ++it;
    }
  }
  while (next_event_ < scenario_.events.size() &&
         std::llround(scenario_.events[next_event_].t_s * 1e9) <= now_ns_) {
    const ScenarioEvent& e = scenario_.events[next_event_++];
    if (e.agent < 0 || e.agent >= num_agents() || !std::isfinite(e.duration_s)) continue;
    const int64_t end_ns = now_ns_ + std::llround(e.duration_s * 1e9);
    switch (e.type) {
      case ScenarioEvent::Type::kGpsMode:
        agents_[e.agent]->gps.SetMode(e.gps_mode);
        if (e.duration_s > 0.0) pending_restores_.push_back({end_ns, {e.agent, 0}});
        break;
      case ScenarioEvent::Type::kGpsJump:
        agents_[e.agent]->gps.InjectJump(e.gps_jump_m, e.duration_s, now_ns_);
        break;
      case ScenarioEvent::Type::kVioOutage:
        agents_[e.agent]->vio.SetOutage(true);
        pending_restores_.push_back({end_ns, {e.agent, 1}});
        break;
      case ScenarioEvent::Type::kVioDivergence:
        agents_[e.agent]->vio.SetDivergence(true);
        pending_restores_.push_back({end_ns, {e.agent, 2}});
        break;
      case ScenarioEvent::Type::kGripperFailure:
        agents_[e.agent]->gripper_failed = true;
        if (e.duration_s > 0.0) pending_restores_.push_back({end_ns, {e.agent, 3}});
        break;
      case ScenarioEvent::Type::kKill:
      case ScenarioEvent::Type::kFreeze:
      case ScenarioEvent::Type::kLinkLoss:
      case ScenarioEvent::Type::kOperatorCommand:
      case ScenarioEvent::Type::kFaultyMember:
      case ScenarioEvent::Type::kIntruder:
        break;  // the agent's flight stack or its link, not the world: the mission runner's
    }
  }
}

void World::UpdateContacts() {
  const double t = now_s();
  for (size_t i = 0; i < agents_.size(); ++i) {
    Agent& a = *agents_[i];
    const auto& si = a.vehicle.state();
    const double ri = a.vehicle.params().collision_radius_m;
    const bool hit = obstacles_.Collides(si.p_WB, ri);
    if (hit && !a.in_obstacle_contact) {
      score_.collisions.push_back({t, static_cast<int>(i), -1, "obstacle"});
      a.vehicle.Crash("collision with an obstacle");
      // Inelastic impact: the obstacle stops the horizontal motion; the wreck falls.
      a.vehicle.SetVelocity(Eigen::Vector3d(0.0, 0.0, si.v_WB_W.z()));
    }
    a.in_obstacle_contact = hit;
    for (size_t j = i + 1; j < agents_.size(); ++j) {
      Agent& b = *agents_[j];
      const auto& sj = b.vehicle.state();
      const double d = (si.p_WB - sj.p_WB).norm();
      score_.min_separation_m = std::min(score_.min_separation_m, d);
      if (!si.on_ground && !sj.on_ground) {
        score_.min_separation_airborne_m = std::min(score_.min_separation_airborne_m, d);
      }
      const bool touch = d < ri + b.vehicle.params().collision_radius_m;
      if (touch && !a.in_vehicle_contact[j]) {
        score_.collisions.push_back({t, static_cast<int>(i), static_cast<int>(j), "vehicle"});
        a.vehicle.Crash("collision with " + scenario_.agents[j].id);
        b.vehicle.Crash("collision with " + scenario_.agents[i].id);
        // Equal masses, inelastic: both keep the mean velocity.
        const Eigen::Vector3d v = 0.5 * (si.v_WB_W + sj.v_WB_W);
        a.vehicle.SetVelocity(v);
        b.vehicle.SetVelocity(v);
      }
      a.in_vehicle_contact[j] = touch;
      b.in_vehicle_contact[i] = touch;
    }
  }
}

FerrousContact World::NearestContact(int agent, int* object_id, bool* eligible) const {
  const Agent& a = *agents_[agent];
  const GripperOptions& g = a.gripper.options();
  const auto& s = a.vehicle.state();
  const Eigen::Matrix3d r_wb = s.q_WB.toRotationMatrix();
  const Eigen::Vector3d face = s.p_WB + r_wb * g.p_BG_m;
  const Eigen::Vector3d v_face = s.v_WB_W + r_wb * s.w_B.cross(g.p_BG_m);
  FerrousContact best;
  *object_id = -1;
  *eligible = false;
  double best_gap = kInf;
  for (const auto& o : objects_) {
    if (o.status == ObjectStatus::kDelivered || o.status == ObjectStatus::kFalling) continue;
    if (o.status == ObjectStatus::kCarried && o.carrier != agent) continue;
    const double radius = 0.5 * o.spec.diameter_m;
    const Eigen::Vector2d offset_W = o.p_W.head<2>() - face.head<2>();
    if (offset_W.norm() > radius + 0.05) continue;
    const double gap =
        o.status == ObjectStatus::kCarried ? 0.0 : std::max(0.0, face.z() - o.p_W.z());
    if (gap > 0.1 || gap >= best_gap) continue;
    best_gap = gap;
    best.present = true;
    best.gap_m = gap;
    best.radius_m = radius;
    best.offset_B_m =
        (r_wb.transpose() * Eigen::Vector3d(offset_W.x(), offset_W.y(), 0.0)).head<2>();
    *object_id = o.id;
    const bool touching =
        gap <= g.contact_tolerance_m && offset_W.norm() <= g.attach_offset_fraction * radius;
    const bool slow = (v_face - o.v_W).norm() <= g.max_attach_speed_mps;
    *eligible = o.status == ObjectStatus::kOnGround && touching && slow;
  }
  return best;
}

void World::StepGrippers(double dt_s) {
  for (int i = 0; i < num_agents(); ++i) {
    Agent& a = *agents_[i];
    a.gripper.Step(dt_s);
    const int held = a.gripper.held_object();
    if (held >= 0 && a.gripper.magnet() == MagnetState::kOff) {
      ObjectState& o = objects_[held];
      o.status = ObjectStatus::kFalling;
      o.carrier = -1;
      o.last_carrier = i;
      o.v_W = a.vehicle.state().v_WB_W;
      a.gripper.set_held_object(-1);
    }
    int id = -1;
    bool eligible = false;
    a.contact = NearestContact(i, &id, &eligible);
    if (a.gripper.held_object() >= 0) continue;
    const bool can_attach = eligible && a.gripper.magnet() == MagnetState::kOn;
    if (can_attach && !a.gripper.attempt_active()) {
      a.gripper.set_attempt_active(true);
      const bool failed =
          a.gripper.attempt_rng().Bernoulli(a.gripper.options().paint_failure_probability);
      a.gripper.CountAttempt(failed);
      ++score_.grasp_attempts;
      if (failed) {
        ++score_.grasp_failures;
      } else {
        ObjectState& o = objects_[id];
        o.status = ObjectStatus::kCarried;
        o.carrier = i;
        a.gripper.set_held_object(id);
      }
    } else if (!can_attach) {
      a.gripper.set_attempt_active(false);
    }
  }
}

void World::StepObjects(double dt_s) {
  for (auto& o : objects_) {
    switch (o.status) {
      case ObjectStatus::kOnGround:
        if (o.spec.kind == ObjectKind::kMoving) {
          StepMovingObject(scenario_.moving_objects, scenario_.boundary, dt_s, object_rng_, &o,
                           &obstacles_);
        }
        break;
      case ObjectStatus::kCarried: {
        const auto& s = agents_[o.carrier]->vehicle.state();
        o.p_W = p_WG(o.carrier);
        o.v_W = s.v_WB_W;
        break;
      }
      case ObjectStatus::kFalling:
        o.v_W.z() -= kGravity * dt_s;
        o.p_W += o.v_W * dt_s;
        if (o.p_W.z() <= o.spec.thickness_m) {
          o.p_W.z() = o.spec.thickness_m;
          o.v_W.setZero();
          if (scenario_.drop_zone.Contains(o.p_W.head<2>())) {
            o.status = ObjectStatus::kDelivered;
            DeliveryRecord rec{o.id, o.spec.color, o.spec.kind, o.last_carrier, now_s() + dt_s};
            score_.deliveries.push_back(rec);
            ++score_.delivered_by_color[o.spec.color];
            ++score_.delivered_by_kind[ObjectKindName(o.spec.kind)];
            score_.mission_time_s = rec.t_s;
          } else {
            o.status = ObjectStatus::kOnGround;
            ++score_.objects_dropped_outside;
          }
        }
        break;
      case ObjectStatus::kDelivered:
        break;
    }
  }
}

void World::SampleSensors() {
  for (auto& ap : agents_) {
    Agent& a = *ap;
    const VehicleTruth t = TruthOf(a.vehicle, now_ns_);
    a.imu.Update(t);
    a.magnetometer.Update(t);
    a.vio.Update(t);
    a.gps.Update(t);
    a.battery_sensor.Update(now_ns_, a.battery);
    a.gripper.UpdateSensor(now_ns_, a.contact);
  }
}

void World::StepOnce() {
  wind_.Step(dt_s_);
  const Eigen::Vector3d wind = wind_.wind_W_mps();
  for (auto& ap : agents_) {
    Agent& a = *ap;
    AttitudeThrustInput u = a.input;
    if (a.battery.depleted()) u.thrust_n = 0.0;  // the FCU cuts the motors
    const int held = a.gripper.held_object();
    const double payload = held >= 0 ? objects_[held].spec.mass_kg : 0.0;
    a.vehicle.Step(dt_s_, u, wind, payload);
    a.battery.Step(dt_s_, a.vehicle.electrical_power_w());
  }
  UpdateContacts();
  StepGrippers(dt_s_);
  StepObjects(dt_s_);
  now_ns_ += step_ns_;
  for (size_t i = 0; i < agents_.size(); ++i) {
    Agent& a = *agents_[i];
    if (a.vehicle.state().crashed && !a.crash_recorded) {
      a.crash_recorded = true;
      score_.crashes.push_back({now_s(), static_cast<int>(i), a.vehicle.crash_reason()});
    }
  }
  if (score_.deliveries.empty()) score_.mission_time_s = now_s();
  ApplyEvents();  // faults scheduled at t affect the samples taken at t
  SampleSensors();
}

}  // namespace magpie::sim
