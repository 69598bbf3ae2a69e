#include "magpie/mission/mission_component.hpp"

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "magpie/planning/region_split.hpp"
#include "magpie/planning/sweep_planner.hpp"

namespace magpie::mission {
namespace {
using runtime::CallbackReturn;

using runtime::SetVector;
using runtime::StampNs;
using runtime::ToEigen;
constexpr size_t kMaxTrajectoryPoints = 100;  // PositionReference.idl: sequence<..., 100>
template <class H>
void SetStamp(H& header, int64_t ns) {
  runtime::SetStampNs(header.stamp(), ns);
}

planning::Polygon2 ToPolygon(const std::vector<double>& flat, const std::string& name) {
  if (flat.size() < 6 || flat.size() % 2 != 0) {
    throw runtime::ParameterError(name + ": expected x0, y0, x1, y1, ... (at least 3 vertices, metres), got " +
                                  std::to_string(flat.size()) + " numbers");
  }
  planning::Polygon2 p;
  for (size_t i = 0; i < flat.size(); i += 2) p.emplace_back(flat[i], flat[i + 1]);
  return p;
}

}  // namespace

CallbackReturn MissionComponent::OnConfigure() {
  MissionOptions o;
  o.agent_id = agent_id();
  const int64_t agent_index = DeclareParameter<int64_t>(
      "agent_index", 0, {"this agent's index in the team (which region it sweeps)", "", 0.0, 63.0, {}});
  const int64_t num_agents = DeclareParameter<int64_t>(
      "num_agents", 1, {"agents in the team (the arena is split into this many regions)", "", 1.0, 64.0, {}});
  const auto boundary = DeclareParameter<std::vector<double>>(
      "arena_boundary_m", {0, 0, 90, 0, 90, 60, 0, 60},
      {"arena polygon, counter-clockwise, ENU: x0, y0, x1, y1, ...", "m", -1e5, 1e5, {}});
  const auto region = DeclareParameter<std::vector<double>>(
      "region_m", {}, {"this agent's own convex region (empty: automatic equal-area split)", "m", -1e5, 1e5, {}});
  const auto team_regions = DeclareParameter<std::vector<double>>(
      "team_regions_m", {},
      {"every agent's manual region, for region takeover: per agent its vertex count n, then x0, y0 .. x(n-1), y(n-1) (empty: the automatic split)", "m", -1e5, 1e5, {}});
  o.takeover.enabled = DeclareParameter<bool>(
      "takeover", o.takeover.enabled, {"sweep the unswept regions of lost team members", "", {}, {}, {}});
  o.takeover.lost_timeout_s = DeclareParameter<double>(
      "takeover_lost_timeout_s", o.takeover.lost_timeout_s,
      {"a team member silent this long is lost", "s", 0.1, 600.0, {}});
  o.takeover.help_enabled = DeclareParameter<bool>(
      "takeover_help", o.takeover.help_enabled,
      {"with nothing left to do, sweep the tail of a live member's sweep instead of landing", "", {}, {}, {}});
  o.takeover.help_min_gain_m = DeclareParameter<double>(
      "takeover_help_min_gain_m", o.takeover.help_min_gain_m,
      {"help only when it shortens the member's remaining sweep path by this much", "m", 0.001, 1e4, {}});
  o.takeover.help_ahead_m = DeclareParameter<double>(
      "takeover_help_ahead_m", o.takeover.help_ahead_m,
      {"a cut inside the leg a member flies lies at least this far ahead of it", "m", 0.0, 1e3, {}});
  const auto drop = DeclareParameter<std::vector<double>>(
      "drop_zone_m", {45.0, -4.0, 0.5}, {"drop box centre x, y and top z, ENU", "m", -1e5, 1e5, {}});
  const auto drop_size = DeclareParameter<std::vector<double>>(
      "drop_size_m", {3.0, 3.0}, {"drop box x and y extent (other release points when one is occupied)", "m", 0.1, 100.0, {}});
  const double altitude = DeclareParameter<double>(
      "sweep_altitude_m", 8.0, {"search altitude z of eq. 1 (and take-off / transit)", "m", 1.0, 100.0, {}});
  planning::SweepOptions so;
  so.altitude_m = altitude;
  so.fov_x_rad = DeclareParameter<double>(
      "camera_fov_x_rad", 1.5708, {"camera field of view along image x", "rad", 0.1, 3.0, {}});
  so.fov_y_rad = DeclareParameter<double>(
      "camera_fov_y_rad", 1.287, {"camera field of view along image y", "rad", 0.1, 3.0, {}});
  so.overlap = DeclareParameter<double>(
      "overlap", 0.3, {"view overlap delta of eq. 1", "", 0.0, 0.95, {}});
  const std::string octomap_file = DeclareParameter<std::string>(
      "octomap_file", "", {"static obstacles (.bt); empty: none", "", {}, {}, {}});
  const double clearance = DeclareParameter<double>(
      "obstacle_clearance_m", 1.5, {"distance kept from static obstacles", "m", 0.0, 20.0, {}});
  o.pick_clearance_m = DeclareParameter<double>(
      "pick_clearance_m", o.pick_clearance_m,
      {"descent column above an object kept this far from obstacles, else no pick-up (0: no check)", "m", 0.0, 20.0, {}});
  o.cruise_speed_mps = DeclareParameter<double>(
      "cruise_speed_mps", 3.0, {"sweep speed (the camera searches)", "m/s", 0.1, 15.0, {}});
  o.transit_speed_mps = DeclareParameter<double>(
      "transit_speed_mps", 0.0,
      {"deliveries, the way back to the sweep, routes, revisits and the return home (0: "
       "cruise_speed_mps)", "m/s", 0.0, 15.0, {}});
  o.landed_height_m = DeclareParameter<double>(
      "landed_height_m", o.landed_height_m,
      {"landed below this body height above the ground (and |v| < 0.3 m/s): the vehicle's "
       "resting height plus the estimator's vertical error", "m", 0.01, 2.0, {}});
  o.land_fast_speed_mps = DeclareParameter<double>(
      "land_fast_speed_mps", 0.0,
      {"a landing's descent above land_slow_height_m (0: land_speed_mps all the way)", "m/s",
       0.0, 3.0, {}});
  o.land_slow_height_m = DeclareParameter<double>(
      "land_slow_height_m", o.land_slow_height_m,
      {"height above the ground below which a landing descends at land_speed_mps", "m", 0.0,
       100.0, {}});
  o.drop_height_m = DeclareParameter<double>(
      "drop_height_m", o.drop_height_m,
      {"gripper height above the drop box's top at release (the object falls the rest)", "m", 0.3,
       20.0, {}});
  o.release_max_speed_mps = DeclareParameter<double>(
      "release_max_speed_mps", o.release_max_speed_mps,
      {"release only at this horizontal speed or below", "m/s", 0.01, 5.0, {}});
  o.release_inset_m = DeclareParameter<double>(
      "release_inset_m", o.release_inset_m,
      {"release only while the object's predicted landing point (position + horizontal velocity x "
       "fall time) is this far inside the drop box",
       "m", 0.0, 50.0, {}});
  o.battery_low_v = DeclareParameter<double>(
      "battery_low_v", o.battery_low_v, {"land below this unless delivering", "V", 0.0, 100.0, {}});
  o.battery_critical_v = DeclareParameter<double>(
      "battery_critical_v", o.battery_critical_v, {"land below this even when delivering", "V", 0.0, 100.0, {}});
  o.require_preflight = DeclareParameter<bool>(
      "require_preflight", o.require_preflight,
      {"take off only while the pre-flight checks (rt/<a>/preflight/status) pass", "", {}, {}, {}});
  o.preflight_timeout_s = DeclareParameter<double>(
      "preflight_timeout_s", o.preflight_timeout_s, {"a pre-flight report older than this does not count", "s", 0.01, 60.0, {}});
  const double tick_rate_hz = DeclareParameter<double>(
      "tick_rate_hz", 20.0, {"FSM rate", "Hz", 1.0, 200.0, {}});
  const double agent_state_rate_hz = DeclareParameter<double>(
      "agent_state_rate_hz", 10.0, {"AgentState broadcast rate (WiFi)", "Hz", 0.5, 100.0, {}});
  auto_start_ = DeclareParameter<bool>(
      "auto_start", true, {"take off by itself after start_delay_s (else wait for a command)", "", {}, {}, {}});
  const double start_delay_s = DeclareParameter<double>(
      "start_delay_s", 2.0, {"delay before the automatic start", "s", 0.0, 3600.0, {}});
  priority_ = static_cast<int32_t>(DeclareParameter<int64_t>(
      "priority", 0, {"right of way announced in AgentState (larger wins)", "", -1e6, 1e6, {}}));
  o.takeoff_altitude_m = altitude;
  o.transit_altitude_m = altitude;
  if (drop.size() != 3) throw runtime::ParameterError("drop_zone_m: expected x, y, top z");
  o.drop_box_W = {drop[0], drop[1], drop[2]};
  if (drop_size.size() != 2) throw runtime::ParameterError("drop_size_m: expected x, y extent");
  o.drop.box_size_m = {drop_size[0], drop_size[1]};
  if (agent_index >= num_agents) {
    throw runtime::ParameterError("agent_index: expected < num_agents (" + std::to_string(num_agents) + ")");
  }
  if (const std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);

  // Every member's region (the takeover needs them all): the manual ones, or the automatic
  // split every agent computes alike. This agent's is the one at agent_index.
  const planning::Polygon2 arena = ToPolygon(boundary, "arena_boundary_m");
  std::vector<planning::Region> team;
  if (!team_regions.empty()) {
    for (size_t k = 0; k < team_regions.size();) {
      const double nv = team_regions[k];
      if (!(nv >= 3 && nv == std::floor(nv) && k + 1 + 2 * static_cast<size_t>(nv) <= team_regions.size())) {
        throw runtime::ParameterError("team_regions_m: at element " + std::to_string(k) +
                                      ": expected a vertex count >= 3 followed by that many x, y pairs");
      }
      const auto first = team_regions.begin() + static_cast<long>(k + 1);
      planning::Region r;
      r.cells = {ToPolygon(std::vector<double>(first, first + 2 * static_cast<long>(nv)), "team_regions_m")};
      r.area_m2 = std::abs(planning::SignedArea(r.cells.front()));
      team.push_back(r);
      k += 1 + 2 * static_cast<size_t>(nv);
    }
    if (static_cast<int64_t>(team.size()) != num_agents) {
      throw runtime::ParameterError("team_regions_m: expected " + std::to_string(num_agents) +
                                    " regions (num_agents), got " + std::to_string(team.size()));
    }
    if (!region.empty() && ToPolygon(region, "region_m") != team[agent_index].cells.front()) {
      throw runtime::ParameterError("region_m: differs from team_regions_m's region " +
                                    std::to_string(agent_index) + " (give one of them)");
    }
  } else if (!region.empty()) {
    planning::Region r;
    r.cells = {ToPolygon(region, "region_m")};
    r.area_m2 = std::abs(planning::SignedArea(r.cells.front()));
    team.assign(static_cast<size_t>(num_agents), planning::Region());
    team[static_cast<size_t>(agent_index)] = r;  // the others unknown: no takeover
  } else {
    planning::RegionSplitResult split = planning::SplitArena(arena, static_cast<int>(num_agents), {});
    if (!split.ok) throw runtime::ParameterError("arena_boundary_m: " + split.error);
    team = split.regions;
  }
  const planning::Region own = team[static_cast<size_t>(agent_index)];
  if (!octomap_file.empty()) {
    planning::ObstacleMapOptions mo;
    mo.clearance_m = clearance;
    Eigen::Vector2d lo = arena.front(), hi = lo;
    for (const auto& p : arena) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    mo.min_W = {lo.x() - 15.0, lo.y() - 15.0, 0.5};
    mo.max_W = {hi.x() + 15.0, hi.y() + 15.0, altitude + 6.0};
    std::string error;
    map_ = planning::ObstacleMap::FromFile(octomap_file, mo, &error);
    if (!map_) throw runtime::ParameterError("octomap_file: " + error);
  }
  // The sweeps start near where the agents will be: a region's point nearest the drop zone is a
  // good proxy before the first odometry (agents start beside the landing zone). Every agent
  // plans every member's sweep alike (same parameters), which is what the takeover relies on.
  std::vector<planning::SweepPlan> plans(team.size());
  bool team_known = true;
  for (size_t j = 0; j < team.size(); ++j) {
    if (team[j].cells.empty()) {
      team_known = false;
      continue;
    }
    plans[j] = planning::PlanSweep(team[j], o.drop_box_W.head<2>(), so);
    if (!plans[j].ok) {
      if (j == static_cast<size_t>(agent_index)) throw runtime::ParameterError("sweep plan: " + plans[j].error);
      team_known = false;
      continue;
    }
    if (map_) map_->RouteAroundObstacles({o.drop_box_W.x(), o.drop_box_W.y(), altitude}, &plans[j]);
  }
  plan_ = plans[static_cast<size_t>(agent_index)];
  std::string error;
  logic_ = MissionLogic::Create(o, plan_, map_.get(), &error);
  if (!logic_) throw runtime::ParameterError(error);
  if (team_known && team.size() > 1 && !logic_->SetTeam(plans, static_cast<int>(agent_index), &error)) {
    throw runtime::ParameterError(error);
  }
  agent_index_ = static_cast<int>(agent_index);
  if (!octomap_file.empty()) {
    std::vector<common::Aabb> boxes;
    if (!planning::LoadOccupiedBoxes(octomap_file, &boxes, &error)) {
      throw runtime::ParameterError("octomap_file: " + error);
    }
    logic_->SetStaticObstacles(std::move(boxes));
  }
  log().Info() << "region of " << own.area_m2 << " m^2, " << plan_.waypoints.size()
               << " waypoints, line spacing " << plan_.line_spacing_m << " m, path "
               << plan_.length_m << " m";

  reference_pub_ = CreatePublisher<magpie_msgs::msg::PositionReference>(AgentTopic("position_reference"), "command");
  gripper_pub_ = CreatePublisher<magpie_msgs::msg::GripperCommand>(AgentTopic("gripper_command"), "command");
  agent_state_pub_ = CreatePublisher<magpie_msgs::msg::AgentState>(SwarmTopic("agent_state"), "state");
  status_pub_ = CreatePublisher<magpie_msgs::msg::MissionStatus>(AgentTopic("mission_status"), "latched");
  odometry_sub_ = CreateSubscription<nav_msgs::msg::Odometry>(
      AgentTopic("odometry"), "sensor", [this](const nav_msgs::msg::Odometry& m) {
        const runtime::WorldOdometry w = runtime::ToWorldOdometry(m);
        VehicleState& v = in_.vehicle;
        v.stamp_ns = w.stamp_ns;
        v.p_WB = w.p_WB;
        v.v_WB_W = w.v_WB_W;
        const Eigen::Vector3d x_W = w.q_WB.normalized() * Eigen::Vector3d::UnitX();
        v.yaw_rad = std::atan2(x_W.y(), x_W.x());
        const auto& cov = m.pose().covariance();
        const double var_h = std::max(cov[0], cov[7]);
        position_stddev_m_ = std::isfinite(var_h) && var_h > 0.0 ? std::sqrt(var_h) : 0.0;
        in_.has_vehicle = true;
      });
  tracks_sub_ = CreateSubscription<magpie_msgs::msg::ObjectTracks>(
      AgentTopic("object_tracks"), "sensor", [this](const magpie_msgs::msg::ObjectTracks& m) {
        in_.tracks.clear();
        const int64_t stamp = StampNs(m.header().stamp());
        for (const auto& t : m.tracks()) {
          if (!t.confirmed()) continue;
          TrackedObject obj;
          obj.track_id = t.id();
          obj.stamp_ns = stamp;
          obj.p_WO = ToEigen(t.position());
          obj.v_WO_W = ToEigen(t.velocity());
          obj.color = t.color();
          obj.time_since_update_s = t.time_since_update();
          in_.tracks.push_back(obj);
        }
      });
  gripper_sub_ = CreateSubscription<magpie_msgs::msg::GripperState>(
      AgentTopic("gripper/state"), "sensor", [this](const magpie_msgs::msg::GripperState& m) {
        using magpie_msgs::msg::GripperState_Constants::MAGNET_ON;
        using magpie_msgs::msg::GripperState_Constants::MAGNET_SWITCHING_ON;
        in_.gripper.stamp_ns = StampNs(m.header().stamp());
        in_.gripper.contact = m.contact();
        in_.gripper.hall_contacts = m.hall_contacts();
        in_.gripper.magnet_on = m.magnet() == MAGNET_ON || m.magnet() == MAGNET_SWITCHING_ON;
        in_.has_gripper = true;
      });
  battery_sub_ = CreateSubscription<sensor_msgs::msg::BatteryState>(
      AgentTopic("battery"), "sensor", [this](const sensor_msgs::msg::BatteryState& m) {
        in_.battery.stamp_ns = StampNs(m.header().stamp());
        in_.battery.voltage_v = m.voltage();
        in_.has_battery = true;
        const float pct = m.percentage();
        battery_percentage_ = std::isfinite(pct) ? std::clamp(pct, 0.0f, 1.0f) : 0.0f;
      });
  preflight_sub_ = CreateSubscription<magpie_msgs::msg::PreflightStatus>(
      AgentTopic("preflight/status"), "latched", [this](const magpie_msgs::msg::PreflightStatus& m) {
        in_.preflight.stamp_ns = NowNs();
        in_.preflight.ok = m.ok();
        in_.preflight.failures = static_cast<int>(m.failures().size());
        in_.preflight.first_failure = m.failures().empty() ? std::string() : m.failures().front();
        in_.has_preflight = true;
      });
  estimator_status_sub_ = CreateSubscription<magpie_msgs::msg::EstimatorStatus>(
      AgentTopic("estimator/status"), "latched", [this](const magpie_msgs::msg::EstimatorStatus& m) {
        using namespace magpie_msgs::msg::AgentState_Constants;
        if (m.health() > HEALTH_DEGRADED) {
          ++estimator_status_rejected_;
          return;
        }
        if (m.health() != estimator_health_ && m.health() == HEALTH_DEGRADED) {
          log().Warn() << "estimator degraded (position sigma " << m.position_stddev()
                       << " m, GNSS gated " << m.gnss_gated() << ", VIO failures "
                       << m.vio_failures() << "): its odometry stops, the mission lands";
        }
        estimator_health_ = m.health();
      });
  agents_sub_ = CreateSubscription<magpie_msgs::msg::AgentState>(
      SwarmTopic("agent_state"), "state",
      [this](const magpie_msgs::msg::AgentState& m, const runtime::MessageInfo& info) {
        if (m.agent_id() == agent_id()) return;
        // With security on, only the agent itself may speak for it (counted otherwise).
        if (!context().SentBy(info, m.agent_id(), SwarmTopic("agent_state"))) return;
        PeerState p;
        p.agent_id = m.agent_id();
        p.stamp_ns = StampNs(m.header().stamp());
        p.p_WB = ToEigen(m.position());
        p.claim.active = m.has_claim();
        p.claim.p_WO = ToEigen(m.claim_position());
        p.claim.color = m.claim_color();
        p.claim.priority = m.claim_priority();
        p.claim.carrying = m.claim_carrying();
        p.team_index = m.team_index();
        p.sweep_next_index = m.sweep_next_index();
        p.sweep_waypoints = m.sweep_waypoints();
        p.sweep_end = m.sweep_end_index();
        p.help_region = m.helping() ? m.help_region() : -1;
        p.help_begin = m.help_begin_index();
        p.help_next = m.help_next_index();
        p.help_begin_fraction = std::isfinite(m.help_begin_fraction())
                                    ? std::clamp<double>(m.help_begin_fraction(), 0.0, 0.99)
                                    : 0.0;
        p.sweep_end_fraction = std::isfinite(m.sweep_end_fraction())
                                   ? std::clamp<double>(m.sweep_end_fraction(), 0.0, 0.99)
                                   : 0.0;
        p.on_ground = m.mode() == magpie_msgs::msg::AgentState_Constants::MODE_LANDED;
        peers_.Put(p.agent_id, p, NowNs());  // ordered by when we heard it, not by its own stamp
      });
  command_filter_ = std::make_unique<CommandFilter>(agent_id());
  command_sub_ = CreateSubscription<magpie_msgs::msg::MissionCommand>(
      SwarmTopic("mission_command"), "mission_command",
      [this](const magpie_msgs::msg::MissionCommand& m) {
        CommandSample s;
        s.issuer = m.issuer();
        s.sequence = m.sequence_number();
        s.code = m.command();
        s.target = m.target();
        s.stamp_ns = StampNs(m.header().stamp());
        OperatorCommand c;
        std::string why;
        if (command_filter_->Accept(s, &c, &why)) {
          pending_commands_.push_back(c);
        } else if (!why.empty()) {
          log().Warn() << "mission command rejected: " << why;
        }
      });
  start_ns_ = NowNs() + runtime::SToNs(start_delay_s);
  agent_state_period_ns_ = runtime::SToNs(1.0 / agent_state_rate_hz);
  next_agent_state_ns_ = next_status_ns_ = 0;
  timer_ = CreateTimer(1.0 / tick_rate_hz, [this] { Tick(); });
  return CallbackReturn::kSuccess;
}

CallbackReturn MissionComponent::OnCleanup() {
  timer_.reset();
  odometry_sub_.reset();
  tracks_sub_.reset();
  gripper_sub_.reset();
  battery_sub_.reset();
  preflight_sub_.reset();
  agents_sub_.reset();
  estimator_status_sub_.reset();
  command_sub_.reset();
  command_filter_.reset();
  pending_commands_.clear();
  reference_pub_.reset();
  gripper_pub_.reset();
  agent_state_pub_.reset();
  status_pub_.reset();
  logic_.reset();
  map_.reset();
  peers_.clear();
  return CallbackReturn::kSuccess;
}

void MissionComponent::Tick() {
  const int64_t now = NowNs();
  in_.stamp_ns = now;
  in_.peers.clear();
  peers_.ForEach([this](const std::string&, const PeerState& p) { in_.peers.push_back(p); });  // the logic drops stale ones
  in_.command = Command::kNone;
  if (auto_start_ && !started_ && now >= start_ns_ && in_.has_vehicle) {
    // The logic says whether it would take off (the pre-flight checks among its reasons); until
    // it would, the automatic start waits, saying why when the reason changes.
    const std::string why = logic_->StartBlocker();
    if (why.empty() || !logic_->options().require_preflight) {
      in_.command = Command::kStart;
      started_ = true;
    } else if (why != auto_start_blocker_) {
      log().Warn() << "automatic start waits: " << why;
      auto_start_blocker_ = why;
    }
  }
  in_.operator_commands.swap(pending_commands_);
  pending_commands_.clear();
  const MissionOutput out = logic_->Tick(in_);
  if (out.reference.valid) {
    magpie_msgs::msg::PositionReference r;
    SetStamp(r.header(), out.reference.stamp_ns);
    r.header().frame_id("world");
    SetVector(r.position(), out.reference.p_W);
    SetVector(r.velocity(), out.reference.v_W);
    r.yaw(out.reference.yaw_rad);
    r.max_speed(out.reference.max_speed_mps);
    for (const ReferencePoint& p : out.reference.trajectory) {
      if (r.trajectory().size() == kMaxTrajectoryPoints) break;  // the IDL bound
      magpie_msgs::msg::PositionReferencePoint q;
      q.time_from_start(p.t_s);
      SetVector(q.position(), p.p_W);
      SetVector(q.velocity(), p.v_W);
      q.yaw(out.reference.yaw_rad);
      r.trajectory().push_back(q);
    }
    reference_pub_->Publish(r);
  }
  if (out.gripper.action != GripperAction::kNone) {
    magpie_msgs::msg::GripperCommand g;
    SetStamp(g.header(), now);
    g.action(static_cast<uint8_t>(out.gripper.action));
    gripper_pub_->Publish(g);
  }
  // Every logged event of this tick: transitions, and events that keep the mode (a refused
  // command, a new sweep pass, a retry round for blacklisted objects).
  if (out.status.transitions_total != logged_transitions_) {
    logged_transitions_ = out.status.transitions_total;
    for (const auto& t : out.status.recent_transitions) {
      if (t.stamp_ns != now) continue;
      log().Info() << ModeName(t.from) << " -> " << ModeName(t.to) << ": " << t.reason;
    }
  }
  if (out.status.claims_discredited != logged_discredited_) {
    logged_discredited_ = out.status.claims_discredited;
    log().Warn() << "a peer's claim no longer counts (" << logged_discredited_ << " so far): "
                 << out.status.last_discredited;
  }
  last_ = out;
  if (now >= next_agent_state_ns_) {
    next_agent_state_ns_ = now + agent_state_period_ns_;
    PublishAgentState();
  }
  if (out.transitioned || now >= next_status_ns_) {
    next_status_ns_ = now + runtime::kNsPerS;
    PublishStatus(out);
  }
}

void MissionComponent::PublishAgentState() {
  using namespace magpie_msgs::msg::AgentState_Constants;
  if (!in_.has_vehicle) return;  // nothing to tell before the first state estimate
  magpie_msgs::msg::AgentState s;
  s.agent_id(agent_id());
  SetStamp(s.header(), in_.vehicle.stamp_ns);
  s.header().frame_id("world");
  SetVector(s.position(), in_.vehicle.p_WB);
  SetVector(s.velocity(), in_.vehicle.v_WB_W);
  s.yaw(in_.vehicle.yaw_rad);
  s.mode(AgentStateModeCode(last_.mode));
  s.estimator_health(estimator_health_);
  s.position_stddev(position_stddev_m_);
  s.battery_percentage(battery_percentage_);
  s.battery_voltage(static_cast<float>(in_.battery.voltage_v));
  s.has_claim(last_.claim.active);
  SetVector(s.claim_position(), last_.claim.p_WO);
  s.claim_color(last_.claim.color);
  s.claim_priority(last_.claim.priority);
  s.claim_carrying(last_.claim.carrying);
  s.priority(priority_);
  s.team_index(agent_index_);
  s.sweep_next_index(static_cast<uint32_t>(last_.status.sweep_next_index));
  s.sweep_waypoints(static_cast<uint32_t>(last_.status.sweep_waypoints));
  s.sweep_end_index(static_cast<uint32_t>(last_.status.sweep_end));
  s.helping(last_.status.help_region >= 0);
  s.help_region(last_.status.help_region);
  s.help_begin_index(static_cast<uint32_t>(last_.status.help_begin));
  s.help_next_index(static_cast<uint32_t>(last_.status.help_next));
  s.help_begin_fraction(static_cast<float>(last_.status.help_begin_fraction));
  s.sweep_end_fraction(static_cast<float>(last_.status.sweep_end_fraction));
  agent_state_pub_->Publish(s);
}

void MissionComponent::PublishStatus(const MissionOutput& out) {
  magpie_msgs::msg::MissionStatus m;
  SetStamp(m.header(), NowNs());
  m.agent_id(agent_id());
  m.mode(AgentStateModeCode(out.mode));
  m.state(ModeName(out.mode));
  if (!out.status.recent_transitions.empty()) {
    const Transition& t = out.status.recent_transitions.back();
    m.previous_state(ModeName(t.from));
    m.transition_reason(t.reason);
  }
  m.objects_delivered(static_cast<uint32_t>(out.status.objects_delivered));
  m.failed_grasps(static_cast<uint32_t>(out.status.grasp_failures));
  m.sweep_progress(static_cast<float>(out.status.sweep_progress));
  m.battery_percentage(battery_percentage_);
  m.command_issuer(out.status.last_command.issuer);
  m.command_sequence(out.status.last_command.sequence);
  m.command(static_cast<uint8_t>(out.status.last_command.command));
  m.command_result(out.status.last_command_result);
  status_pub_->Publish(m);
}

}  // namespace magpie::mission
