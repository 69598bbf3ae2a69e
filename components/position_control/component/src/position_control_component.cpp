#include "magpie/position_control/position_control_component.hpp"

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>
#include <vector>

#include "magpie/planning/obstacle_map.hpp"
#include "magpie/position_control/options_yaml.hpp"

namespace magpie::control {
namespace {
using runtime::CallbackReturn;

using runtime::StampNs;
using runtime::ToEigen;
}  // namespace

uint32_t AgentNumericId(const std::string& agent_id) {
  uint32_t h = 2166136261u;
  for (unsigned char c : agent_id) {
    h ^= c;
    h *= 16777619u;
  }
  return h;
}

CallbackReturn PositionControlComponent::OnConfigure() {
  const std::string options_file = DeclareParameter<std::string>(
      "options_file", "", {"controller YAML (bringup/config/position_control.yaml format); empty: defaults", "", {}, {}, {}});
  const int64_t priority = DeclareParameter<int64_t>(
      "priority", 0, {"right of way: larger wins, ties go to the smaller agent id", "", -1e6, 1e6, {}});
  const double rate_hz = DeclareParameter<double>(
      "rate_hz", 100.0, {"control rate", "Hz", 10.0, 1000.0, {}});
  const double min_distance_m = DeclareParameter<double>(
      "min_distance_m", -1.0, {"separation kept to every agent; -1: the options file's", "m", -1.0, 20.0, {}});
  LandingOptions landing;
  landing.reference_timeout_s = DeclareParameter<double>(
      "reference_timeout_s", 1.0, {"no reference for this long: hold, or motors off if landed", "s", 0.05, 60.0, {}});
  landing.idle_altitude_m = DeclareParameter<double>(
      "idle_altitude_m", 0.3, {"a stale last reference at or below this world z means landed: motors off", "m", -1e4, 1e4, {}});
  landing.motor_ramp_s = DeclareParameter<double>(
      "motor_ramp_s", 2.0, {"thrust ramp-down after landing", "s", 0.0, 30.0, {}});
  landing.open_loop_landing_margin_s = DeclareParameter<double>(
      "open_loop_landing_margin_s", 10.0,
      {"odometry lost: motors off only after the open-loop descent from the last known height "
       "has lasted height / descend speed plus this", "s", 0.0, 600.0, {}});
  const bool enable_avoidance = DeclareParameter<bool>(
      "enable_avoidance", true, {"false only for negative-control experiments", "", {}, {}, {}});
  const std::string octomap_file = DeclareParameter<std::string>(
      "octomap_file", "", {"surveyed static obstacles (.bt), kept at static_clearance_m in every mode; empty: none", "", {}, {}, {}});
  PositionControllerOptions o;
  if (!options_file.empty()) {
    if (const std::string e = LoadPositionControllerYaml(options_file, &o); !e.empty()) {
      throw runtime::ParameterError(e);
    }
  }
  o.own_id = AgentNumericId(agent_id());
  o.own_priority = static_cast<int32_t>(priority);
  if (min_distance_m > 0) o.min_distance_m = min_distance_m;
  o.enable_avoidance = enable_avoidance;
  if (const std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);
  controller_ = std::make_unique<PositionController>(o);
  if (const std::string e = landing.Validate(); !e.empty()) throw runtime::ParameterError(e);
  const PositionController* controller = controller_.get();
  landing_ = std::make_unique<LandingLogic>(
      landing, [controller](double height_m) { return controller->OpenLoopDescentTimeS(height_m); });
  if (!octomap_file.empty()) {
    std::vector<common::Aabb> boxes;
    std::string error;
    if (!planning::LoadOccupiedBoxes(octomap_file, &boxes, &error)) {
      throw runtime::ParameterError("octomap_file: " + error);
    }
    const size_t kept = controller_->SetStaticObstacles(boxes);
    log().Info() << "static obstacles: " << kept << " boxes from " << octomap_file;
  }

  command_pub_ = CreatePublisher<magpie_msgs::msg::AttitudeThrustCommand>(
      AgentTopic("attitude_thrust_command"), "command");
  odometry_sub_ = CreateSubscription<nav_msgs::msg::Odometry>(
      AgentTopic("odometry"), "sensor", [this](const nav_msgs::msg::Odometry& m) { OnOdometry(m); });
  reference_sub_ = CreateSubscription<magpie_msgs::msg::PositionReference>(
      AgentTopic("position_reference"), "command",
      [this](const magpie_msgs::msg::PositionReference& m) { OnReference(m); });
  agents_sub_ = CreateSubscription<magpie_msgs::msg::AgentState>(
      SwarmTopic("agent_state"), "state",
      [this](const magpie_msgs::msg::AgentState& m, const runtime::MessageInfo& info) {
        // With security on, only the agent itself may speak for it (counted otherwise).
        if (context().SentBy(info, m.agent_id(), SwarmTopic("agent_state"))) OnAgentState(m);
      });
  timer_ = CreateTimer(1.0 / rate_hz, [this] { Tick(); });
  return CallbackReturn::kSuccess;
}

CallbackReturn PositionControlComponent::OnCleanup() {
  timer_.reset();
  odometry_sub_.reset();
  reference_sub_.reset();
  agents_sub_.reset();
  command_pub_.reset();
  landing_.reset();
  controller_.reset();
  agents_.clear();
  return CallbackReturn::kSuccess;
}

void PositionControlComponent::OnOdometry(const nav_msgs::msg::Odometry& m) {
  // A non-unit quaternion is left for the controller to reject (and count).
  const runtime::WorldOdometry w = runtime::ToWorldOdometry(m);
  Odometry o;
  o.stamp_ns = w.stamp_ns;
  o.p_WB = w.p_WB;
  o.q_WB = w.q_WB;
  o.v_WB_W = w.v_WB_W;
  controller_->SetOdometry(o);
}

void PositionControlComponent::OnReference(const magpie_msgs::msg::PositionReference& m) {
  PositionReference r;
  r.stamp_ns = StampNs(m.header().stamp());
  r.p_W = ToEigen(m.position());
  r.v_W = ToEigen(m.velocity());
  r.yaw_rad = m.yaw();
  r.max_speed_mps = m.max_speed();
  for (const auto& p : m.trajectory()) {
    TrajectoryPoint t;
    t.stamp_ns = r.stamp_ns + runtime::SToNs(p.time_from_start());
    t.p_W = ToEigen(p.position());
    t.v_W = ToEigen(p.velocity());
    r.trajectory.push_back(t);
  }
  if (controller_->SetReference(r)) {
    last_reference_ns_ = NowNs();
    last_reference_z_ = r.p_W.z();
  }
}

void PositionControlComponent::OnAgentState(const magpie_msgs::msg::AgentState& m) {
  if (m.agent_id() == agent_id()) return;
  AgentObstacle a;
  a.id = AgentNumericId(m.agent_id());
  a.stamp_ns = StampNs(m.header().stamp());
  a.p_W = ToEigen(m.position());
  a.v_W = ToEigen(m.velocity());
  a.priority = m.priority();
  agents_.Put(m.agent_id(), a, NowNs());  // the controller's filter drops stale / invalid / jumping ones
}

void PositionControlComponent::Tick() {
  std::vector<AgentObstacle> agents;
  agents.reserve(agents_.size());
  agents_.ForEach([&agents](const std::string&, const AgentObstacle& a) { agents.push_back(a); });
  controller_->SetAgentStates(agents);
  const int64_t now = NowNs();
  ControlOutput out = controller_->Compute(now);
  // Landed and motors off, or not (landing.hpp: the touchdown rules and why).
  const LandingDecision d = landing_->Update({now, last_reference_ns_, last_reference_z_,
                                              out.status.mode, out.status.odometry_lost_s,
                                              out.status.last_odometry_z_m});
  if (d.event != LandingEvent::kNone) log().Info() << ToString(d.event);
  const bool landed = d.motors_off;
  if (landed) {
    const auto& m = controller_->options().model;
    out.command = AttitudeThrustCommand{now, 0.0, 0.0, 0.0, d.hover_fraction * m.mass_kg * m.gravity_mps2};
  }
  last_status_ = out.status;
  if (out.status.mode != last_mode_) {
    log().Info() << "mode " << ToString(last_mode_) << " -> " << ToString(out.status.mode);
    last_mode_ = out.status.mode;
  }
  if (!landed && !out.publish) return;  // handed over: the FCU's failsafe has the vehicle
  magpie_msgs::msg::AttitudeThrustCommand c;
  runtime::SetStampNs(c.header().stamp(), now);
  c.header().frame_id(agent_id() + "/base_link");
  c.roll(out.command.roll_rad);
  c.pitch(out.command.pitch_rad);
  c.yaw_rate(out.command.yaw_rate_radps);
  c.thrust(out.command.thrust_n);
  command_pub_->Publish(c);
}

}  // namespace magpie::control
