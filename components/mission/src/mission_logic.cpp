#include "magpie/mission/mission_logic.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace magpie::mission {
namespace {

constexpr double kNsPerS = 1e9;

int64_t ToNs(double s) { return static_cast<int64_t>(std::llround(s * kNsPerS)); }

bool InFlight(Mode m) { return m != Mode::kIdle && m != Mode::kLanded; }

// Holding (or about to hold) an object: battery-low landing waits until it is released.
bool Delivering(Mode m) {
  return m == Mode::kVerifyGrasp || m == Mode::kDeliver || m == Mode::kRelease;
}

std::string Fmt(double v, int precision = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

std::string Describe(const TrackedObject& t) {
  return t.color + " object at (" + Fmt(t.p_WO.x(), 1) + ", " + Fmt(t.p_WO.y(), 1) + ")";
}

}  // namespace

const char* ModeName(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return "idle";
    case Mode::kTakeOff: return "take_off";
    case Mode::kExplore: return "explore";
    case Mode::kServo: return "servo";
    case Mode::kGrasp: return "grasp";
    case Mode::kVerifyGrasp: return "verify_grasp";
    case Mode::kDeliver: return "deliver";
    case Mode::kRelease: return "release";
    case Mode::kRecover: return "recover";
    case Mode::kLand: return "land";
    case Mode::kLanded: return "landed";
    case Mode::kPaused: return "paused";
    case Mode::kReturn: return "return";
  }
  return "unknown";
}

const char* CommandName(Command command) {
  switch (command) {
    case Command::kNone: return "none";
    case Command::kStart: return "start";
    case Command::kPause: return "pause";
    case Command::kResume: return "resume";
    case Command::kReturnAndLand: return "return_and_land";
    case Command::kLand: return "land";
  }
  return "unknown";
}

uint8_t AgentStateModeCode(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return 0;
    case Mode::kTakeOff: return 1;
    case Mode::kExplore: return 2;
    case Mode::kServo: return 3;
    case Mode::kGrasp: return 4;
    case Mode::kVerifyGrasp: return 4;
    case Mode::kDeliver: return 5;
    case Mode::kRelease: return 6;
    case Mode::kRecover: return 3;
    case Mode::kLand: return 7;
    case Mode::kLanded: return 8;
    case Mode::kPaused: return 10;
    case Mode::kReturn: return 11;
  }
  return 0;
}

std::string MissionOptions::Validate() const {
  std::ostringstream err;
  auto bad = [&err](const std::string& name, double v, const std::string& range) {
    err << name << " = " << v << ", expected " << range;
  };
  auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
  auto open_lo = [](double v, double lo, double hi) { return v > lo && v <= hi; };
  if (agent_id.empty()) {
    err << "agent_id is empty, expected a non-empty agent name";
  } else if (!open_lo(takeoff_altitude_m, 0.5, 200.0)) {
    bad("takeoff_altitude_m", takeoff_altitude_m, "(0.5, 200] m");
  } else if (!open_lo(transit_altitude_m, 0.5, 200.0)) {
    bad("transit_altitude_m", transit_altitude_m, "(0.5, 200] m");
  } else if (!open_lo(climb_speed_mps, 0.0, 5.0)) {
    bad("climb_speed_mps", climb_speed_mps, "(0, 5] m/s");
  } else if (!open_lo(cruise_speed_mps, 0.0, 15.0)) {
    bad("cruise_speed_mps", cruise_speed_mps, "(0, 15] m/s");
  } else if (!(transit_speed_mps >= 0.0 && transit_speed_mps <= 15.0)) {
    bad("transit_speed_mps", transit_speed_mps, "[0, 15] m/s (0: cruise_speed_mps)");
  } else if (!open_lo(cruise_accel_mps2, 0.0, 10.0)) {
    bad("cruise_accel_mps2", cruise_accel_mps2, "(0, 10] m/s^2");
  } else if (!open_lo(lookahead_m, 0.0, 50.0)) {
    bad("lookahead_m", lookahead_m, "(0, 50] m");
  } else if (!open_lo(waypoint_tolerance_m, 0.0, 10.0)) {
    bad("waypoint_tolerance_m", waypoint_tolerance_m, "(0, 10] m");
  } else if (!in(ground_z_m, -1e4, 1e4)) {
    bad("ground_z_m", ground_z_m, "[-1e4, 1e4] m");
  } else if (!open_lo(land_speed_mps, 0.0, 3.0)) {
    bad("land_speed_mps", land_speed_mps, "(0, 3] m/s");
  } else if (!(land_fast_speed_mps >= 0.0 && land_fast_speed_mps <= 3.0)) {
    bad("land_fast_speed_mps", land_fast_speed_mps, "[0, 3] m/s (0: land_speed_mps)");
  } else if (!(land_slow_height_m >= 0.0 && land_slow_height_m <= 100.0)) {
    bad("land_slow_height_m", land_slow_height_m, "[0, 100] m");
  } else if (!open_lo(landed_height_m, 0.0, 2.0)) {
    bad("landed_height_m", landed_height_m, "(0, 2] m");
  } else if (!in(battery_low_v, 0.0, 100.0)) {
    bad("battery_low_v", battery_low_v, "[0, 100] V");
  } else if (!in(battery_critical_v, 0.0, battery_low_v)) {
    bad("battery_critical_v", battery_critical_v, "[0, battery_low_v] V");
  } else if (!open_lo(odometry_timeout_s, 0.0, 10.0)) {
    bad("odometry_timeout_s", odometry_timeout_s, "(0, 10] s");
  } else if (!open_lo(preflight_timeout_s, 0.0, 60.0)) {
    bad("preflight_timeout_s", preflight_timeout_s, "(0, 60] s");
  } else if (!open_lo(track_timeout_s, 0.0, 10.0)) {
    bad("track_timeout_s", track_timeout_s, "(0, 10] s");
  } else if (!in(blind_height_m, 0.0, 5.0)) {
    bad("blind_height_m", blind_height_m, "[0, 5] m");
  } else if (!in(blind_track_timeout_s, 0.0, 20.0)) {
    bad("blind_track_timeout_s", blind_track_timeout_s, "[0, 20] s");
  } else if (!in(recover_retry_altitude_m, 0.5, 100.0)) {
    bad("recover_retry_altitude_m", recover_retry_altitude_m, "[0.5, 100] m");
  } else if (!in(servo_track_timeout_s, 0.0, 20.0)) {
    bad("servo_track_timeout_s", servo_track_timeout_s, "[0, 20] s");
  } else if (min_hall_contacts < 1 || min_hall_contacts > 4) {
    bad("min_hall_contacts", min_hall_contacts, "[1, 4]");
  } else if (!in(contact_loss_grace_s, 0.0, 5.0)) {
    bad("contact_loss_grace_s", contact_loss_grace_s, "[0, 5] s");
  } else if (!in(contact_wait_s, 0.0, 20.0)) {
    bad("contact_wait_s", contact_wait_s, "[0, 20] s");
  } else if (!in(verify_height_m, 0.2, 20.0)) {
    bad("verify_height_m", verify_height_m, "[0.2, 20] m");
  } else if (!in(verify_hold_s, 0.0, 10.0)) {
    bad("verify_hold_s", verify_hold_s, "[0, 10] s");
  } else if (const std::string d = drop.Validate(); !d.empty()) {
    err << d;
  } else if (!(drop_approach_radius_m > 0.0 && drop_approach_radius_m <= 100.0)) {
    bad("drop_approach_radius_m", drop_approach_radius_m, "(0, 100] m");
  } else if (!drop_box_W.allFinite()) {
    err << "drop_box_W is not finite, expected ENU metres";
  } else if (!in(drop_height_m, 0.3, 20.0)) {
    bad("drop_height_m", drop_height_m, "[0.3, 20] m");
  } else if (!open_lo(drop_tolerance_m, 0.0, 5.0)) {
    bad("drop_tolerance_m", drop_tolerance_m, "(0, 5] m");
  } else if (!in(wait_clearance_m, 0.0, 50.0)) {
    bad("wait_clearance_m", wait_clearance_m, "[0, 50] m");
  } else if (!in(release_max_speed_mps, 0.01, 5.0)) {
    bad("release_max_speed_mps", release_max_speed_mps, "[0.01, 5] m/s");
  } else if (!(release_inset_m >= 0.0 && release_inset_m < 0.5 * drop.box_size_m.minCoeff())) {
    bad("release_inset_m", release_inset_m, "[0, min(drop.box_size_m) / 2) m");
  } else if (!in(drop_exclusion_radius_m, 0.0, 50.0)) {
    bad("drop_exclusion_radius_m", drop_exclusion_radius_m, "[0, 50] m");
  } else if (!in(carried_ignore_radius_m, 0.0, 10.0)) {
    bad("carried_ignore_radius_m", carried_ignore_radius_m, "[0, 10] m");
  } else if (!open_lo(release_wait_s, 0.0, 10.0)) {
    bad("release_wait_s", release_wait_s, "(0, 10] s");
  } else if (release_retries < 0 || release_retries > 10) {
    bad("release_retries", release_retries, "[0, 10]");
  } else if (transition_log_size < 1 || transition_log_size > 1000) {
    bad("transition_log_size", transition_log_size, "[1, 1000]");
  } else if (sweep_passes < 1 || sweep_passes > 100) {
    bad("sweep_passes", sweep_passes, "[1, 100]");
  } else if (blacklist_retry_rounds < 0 || blacklist_retry_rounds > 10) {
    bad("blacklist_retry_rounds", blacklist_retry_rounds, "[0, 10]");
  } else if (!in(pick_clearance_m, 0.0, 20.0)) {
    bad("pick_clearance_m", pick_clearance_m, "[0, 20] m");
  } else if (!open_lo(blocked_follow_s, 0.0, 1e4)) {
    bad("blocked_follow_s", blocked_follow_s, "(0, 1e4] s");
  } else if (!in(static_speed_mps, 0.0, 10.0)) {
    bad("static_speed_mps", static_speed_mps, "[0, 10] m/s");
  } else {
    const std::pair<const char*, double> entries[] = {
        {"timeouts.takeoff_s", timeouts.takeoff_s}, {"timeouts.explore_s", timeouts.explore_s},
        {"timeouts.servo_s", timeouts.servo_s},     {"timeouts.grasp_s", timeouts.grasp_s},
        {"timeouts.verify_s", timeouts.verify_s},   {"timeouts.deliver_s", timeouts.deliver_s},
        {"timeouts.release_s", timeouts.release_s}, {"timeouts.recover_s", timeouts.recover_s},
        {"timeouts.land_s", timeouts.land_s},       {"timeouts.return_s", timeouts.return_s}};
    for (const auto& [name, v] : entries) {
      if (!open_lo(v, 0.0, 1e5)) {
        bad(name, v, "(0, 1e5] s");
        return err.str();
      }
    }
    std::string sub = servo.Validate();
    if (!sub.empty()) return "servo." + sub;
    sub = claims.Validate();
    if (!sub.empty()) return "claims." + sub;
    sub = memory.Validate();
    if (!sub.empty()) return "memory." + sub;
    sub = takeover.Validate();
    if (!sub.empty()) return "takeover." + sub;
  }
  return err.str();
}

std::unique_ptr<MissionLogic> MissionLogic::Create(const MissionOptions& options,
                                                   planning::SweepPlan sweep,
                                                   const planning::ObstacleMap* map,
                                                   std::string* error) {
  std::string why = options.Validate();
  if (why.empty() && !sweep.ok) why = "sweep plan: " + (sweep.error.empty() ? "not ok" : sweep.error);
  if (!why.empty()) {
    if (error) *error = why;
    return nullptr;
  }
  return std::unique_ptr<MissionLogic>(new MissionLogic(options, std::move(sweep), map));
}

MissionLogic::MissionLogic(const MissionOptions& options, planning::SweepPlan sweep,
                           const planning::ObstacleMap* map)
    : options_(options), sweep_(std::move(sweep)), map_(map), memory_(options.memory) {
  status_.sweep_waypoints = sweep_.waypoints.size();
  own_end_ = tail_done_from_ = sweep_.waypoints.size();
}

// ---------------------------------------------------------------------------------------------
// Inputs

std::string MissionLogic::StartBlocker() const {
  if (!vehicle_fresh_) return "no fresh vehicle state";
  if (battery_low_) return "battery low (" + Fmt(battery_v_) + " V)";
  if (options_.require_preflight) {
    if (!have_preflight_) return "pre-flight checks: no report";
    const double age_s = static_cast<double>(now_ns_ - preflight_.stamp_ns) * 1e-9;
    if (age_s > options_.preflight_timeout_s) return "pre-flight checks: report " + Fmt(age_s) + " s old";
    if (!preflight_.ok) {
      return "pre-flight checks: " + (preflight_.first_failure.empty() ? std::string("failed") : preflight_.first_failure) +
             (preflight_.failures > 1 ? " (and " + std::to_string(preflight_.failures - 1) + " more)" : "");
    }
  }
  return "";
}

void MissionLogic::ReadInputs(const MissionInputs& in) {
  if (in.has_vehicle) {
    const VehicleState& v = in.vehicle;
    if (v.p_WB.allFinite() && v.v_WB_W.allFinite() && std::isfinite(v.yaw_rad)) {
      vehicle_ = v;
      have_vehicle_ = true;
    } else {
      ++status_.rejected_inputs;
    }
  }
  vehicle_fresh_ = have_vehicle_ && now_ns_ - vehicle_.stamp_ns <= ToNs(options_.odometry_timeout_s);
  if (in.has_preflight) {
    preflight_ = in.preflight;
    have_preflight_ = true;
  }
  if (in.has_gripper) {
    if (in.gripper.hall_contacts >= 0 && in.gripper.hall_contacts <= 4) {
      gripper_ = in.gripper;
    } else {
      ++status_.rejected_inputs;
    }
  }
  if (in.has_battery) {
    if (std::isfinite(in.battery.voltage_v) && in.battery.voltage_v >= 0.0) {
      battery_v_ = in.battery.voltage_v;
      battery_low_ = battery_v_ < options_.battery_low_v;
      battery_critical_ = battery_v_ < options_.battery_critical_v;
    } else {
      ++status_.rejected_inputs;
    }
  }
  const bool carrying = Delivering(mode_);
  std::vector<TrackedObject> tracks;
  tracks.reserve(in.tracks.size());
  for (const auto& t : in.tracks) {
    if (!t.p_WO.allFinite() || !t.v_WO_W.allFinite() || t.stamp_ns > now_ns_ + ToNs(1.0)) {
      ++status_.rejected_inputs;
      continue;
    }
    // Objects already in the drop box.
    if ((t.p_WO.head<2>() - options_.drop_box_W.head<2>()).norm() <=
        options_.drop_exclusion_radius_m) {
      continue;
    }
    // The object in our own gripper.
    if (carrying && have_vehicle_ &&
        (t.p_WO.head<2>() - vehicle_.p_WB.head<2>()).norm() <= options_.carried_ignore_radius_m) {
      continue;
    }
    tracks.push_back(t);
  }
  memory_.Update(tracks, now_ns_);
}

void MissionLogic::HandleCommand(Command command, const OperatorCommand* op) {
  if (command == Command::kNone) return;
  const std::string by =
      op != nullptr ? " (" + op->issuer + " #" + std::to_string(op->sequence) + ")" : "";
  std::string result;
  // A no-op: counted; an operator's is logged too, so that its MissionStatus says why.
  auto ignore = [&](const std::string& why) {
    ++status_.ignored_commands;
    result = "ignored: " + why;
    if (op != nullptr) Enter(mode_, std::string(CommandName(command)) + " command" + by + " " + result);
  };
  auto accept = [&](Mode to, const std::string& reason) {
    const Mode from = mode_;
    if (to == Mode::kPaused) {
      Pause(reason + by);
    } else if (from == Mode::kPaused && to == paused_from_) {
      Resume(reason + by);
    } else {
      Enter(to, reason + by);
    }
    result = std::string("accepted: ") + ModeName(from) + " -> " + ModeName(mode_);
  };
  switch (command) {
    case Command::kNone:
      return;
    case Command::kStart:
      if (InFlight(mode_)) {
        ++status_.ignored_commands;  // already flying: a no-op, not an error
        result = "ignored: in flight";
      } else if (const std::string why = StartBlocker(); !why.empty()) {
        ++status_.ignored_commands;
        result = "refused: " + why;
        Enter(mode_, "start refused: " + why + by);
      } else {
        accept(Mode::kTakeOff, "start command");
      }
      break;
    case Command::kLand:
      if (!InFlight(mode_)) {
        ignore("on the ground");
      } else if (mode_ == Mode::kLand) {
        ignore("already landing");
      } else {
        accept(Mode::kLand, "land command");
      }
      break;
    case Command::kPause:
      if (!InFlight(mode_)) {
        ignore("on the ground");
      } else if (mode_ == Mode::kPaused) {
        ignore("already paused");
      } else {
        accept(Mode::kPaused, "pause command");
      }
      break;
    case Command::kResume:
      if (mode_ != Mode::kPaused) {
        ignore("not paused");
      } else {
        accept(paused_from_, "resume command");
      }
      break;
    case Command::kReturnAndLand: {
      if (!InFlight(mode_)) {
        ignore("on the ground");
        break;
      }
      if (mode_ == Mode::kPaused) Resume("resume for the return command" + by);
      if (mode_ == Mode::kLand) {
        ignore("already landing");
      } else if (mode_ == Mode::kReturn) {
        ignore("already returning");
      } else if (Delivering(mode_)) {
        // The object in hand goes into the box first: not dropped from the air, not landed on.
        return_pending_ = true;
        result = "accepted: return after the delivery in hand";
        Enter(mode_, "return command" + by + ": after the delivery in hand");
      } else {
        accept(Mode::kReturn, "return command");
      }
      break;
    }
  }
  if (op != nullptr) {
    status_.last_command = *op;
    status_.last_command_result = result;
    ++status_.operator_commands;
  }
}

void MissionLogic::LogTransition(Mode to, const std::string& reason) {
  status_.recent_transitions.push_back(Transition{mode_, to, reason, now_ns_});
  while (static_cast<int>(status_.recent_transitions.size()) > options_.transition_log_size) {
    status_.recent_transitions.erase(status_.recent_transitions.begin());
  }
  ++status_.transitions_total;
  last_output_.transitioned = true;  // published (MissionStatus) whether or not the mode changes
}

void MissionLogic::Pause(const std::string& reason) {
  LogTransition(Mode::kPaused, reason);
  paused_from_ = mode_;
  paused_elapsed_ns_ = now_ns_ - mode_since_ns_;
  mode_ = Mode::kPaused;
  mode_since_ns_ = now_ns_;
  pause_hold_W_ = vehicle_.p_WB;
  pause_yaw_ = vehicle_.yaw_rad;
}

void MissionLogic::Resume(const std::string& reason) {
  LogTransition(paused_from_, reason);
  mode_ = paused_from_;
  // The state's timeout does not run while paused; its dwell conditions (centred, holding,
  // waiting for contact) start again, and path following continues from where the vehicle is.
  mode_since_ns_ = now_ns_ - paused_elapsed_ns_;
  centred_since_ns_ = -1;
  hold_since_ns_ = -1;
  bottom_since_ns_ = -1;
  contact_lost_since_ns_ = -1;
  segment_start_ = vehicle_.p_WB;
}

// ---------------------------------------------------------------------------------------------
// Helpers

double MissionLogic::Elapsed() const {
  return static_cast<double>(now_ns_ - mode_since_ns_) / kNsPerS;
}

double MissionLogic::Timeout(Mode m) const {
  const MissionTimeouts& t = options_.timeouts;
  switch (m) {
    case Mode::kTakeOff: return t.takeoff_s;
    case Mode::kExplore: return t.explore_s;
    case Mode::kServo: return t.servo_s;
    case Mode::kGrasp: return t.grasp_s;
    case Mode::kVerifyGrasp: return t.verify_s;
    case Mode::kDeliver: return t.deliver_s;
    case Mode::kRelease: return t.release_s;
    case Mode::kRecover: return t.recover_s;
    case Mode::kLand: return t.land_s;
    case Mode::kReturn: return t.return_s;
    case Mode::kIdle:
    case Mode::kLanded:
    case Mode::kPaused: return std::numeric_limits<double>::infinity();  // wait for an operator
  }
  return std::numeric_limits<double>::infinity();
}

bool MissionLogic::ContactLostTooLong() {
  if (Contact()) {
    contact_lost_since_ns_ = -1;
    return false;
  }
  if (contact_lost_since_ns_ < 0) contact_lost_since_ns_ = now_ns_;
  return now_ns_ - contact_lost_since_ns_ > ToNs(options_.contact_loss_grace_s);
}

bool MissionLogic::Reached(const Eigen::Vector3d& p) const {
  return (vehicle_.p_WB - p).norm() <= options_.waypoint_tolerance_m;
}

Eigen::Vector3d MissionLogic::GripperNow() const {
  return GripperPosition(options_.servo, vehicle_.p_WB, vehicle_.yaw_rad);
}

void MissionLogic::Pulse(MagnetCommand magnet) {
  gripper_cmd_.action = magnet == MagnetCommand::kOff ? GripperAction::kDemagnetize
                        : gripper_cmd_.magnet == MagnetCommand::kOn ? GripperAction::kRemagnetize
                                                                    : GripperAction::kMagnetize;
  gripper_cmd_.magnet = magnet;
  ++gripper_cmd_.pulse_seq;
  last_pulse_ns_ = now_ns_;
}

bool MissionLogic::PeerBeatsObject(const MissionInputs& in, const TrackedObject& t) const {
  Claim would;
  would.active = true;
  would.p_WO = t.p_WO;
  would.color = t.color;
  would.priority = ClaimPriority(vehicle_.p_WB, t.p_WO);
  return WinningPeer(in.peers, now_ns_, would, options_.agent_id, options_.claims) != nullptr;
}

double MissionLogic::DescentClearance(const Eigen::Vector3d& p_WO) const {
  // The vehicle centre's column: from its height at the grasp (the gripper on the object) up
  // to the transit altitude; against the mapped obstacles and the lost members' vehicles.
  const double z_lo = p_WO.z() - options_.servo.p_BG.z();
  const double z_hi = std::max(z_lo, options_.ground_z_m + options_.transit_altitude_m);
  double d = std::numeric_limits<double>::infinity();
  for (const auto* boxes : {&static_boxes_, &lost_vehicles_}) {
    for (const auto& b : *boxes) {
      const Eigen::Vector2d q =
          p_WO.head<2>().cwiseMax(b.lo_W.head<2>()).cwiseMin(b.hi_W.head<2>());
      const double dxy = (p_WO.head<2>() - q).norm();
      const double dz = std::max({0.0, b.lo_W.z() - z_hi, z_lo - b.hi_W.z()});
      d = std::min(d, std::hypot(dxy, dz));
    }
  }
  return d;
}

int MissionLogic::SelectCandidate(const MissionInputs& in) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (const auto& o : memory_.objects()) {
    if (o.blacklisted || o.yielded_until_ns > now_ns_) continue;
    if (!memory_.Fresh(o.id, now_ns_, options_.track_timeout_s)) continue;
    if (o.last.v_WO_W.head<2>().norm() < options_.static_speed_mps &&
        DescentBlocked(o.last.p_WO)) {
      // A static object whose descent would enter the obstacle clearance: never attempted.
      memory_.Find(o.id)->blacklisted = true;
      Enter(mode_, "object " + std::to_string(o.id) + " blacklisted: its descent passes " +
                       Fmt(DescentClearance(o.last.p_WO), 1) + " m from an obstacle (" +
                       Fmt(options_.pick_clearance_m, 1) + " m needed)");
      continue;
    }
    if (PeerBeatsObject(in, o.last)) {
      // Someone better placed already goes for it: leave it alone for a while.
      memory_.Find(o.id)->yielded_until_ns = now_ns_ + ToNs(options_.claims.yield_hold_s);
      continue;
    }
    const double d = (o.last.p_WO.head<2>() - vehicle_.p_WB.head<2>()).norm();
    if (d < best_d) {
      best_d = d;
      best = o.id;
    }
  }
  return best;
}

void MissionLogic::FailTarget() {
  ++status_.grasp_failures;
  memory_.RecordFailure(target_id_);
}

std::vector<Eigen::Vector3d> MissionLogic::Transit(const Eigen::Vector3d& from,
                                                   const Eigen::Vector3d& to) {
  if (map_ == nullptr || map_->SegmentFree(from, to)) return {to};
  const planning::PathResult path = map_->FindPath(from, to);
  if (!path.ok) return {};
  return std::vector<Eigen::Vector3d>(path.points_W.begin() + 1, path.points_W.end());
}

bool MissionLogic::SetTeam(std::vector<planning::SweepPlan> plans, int own_index,
                           std::string* error) {
  if (own_index < 0 || own_index >= static_cast<int>(plans.size())) {
    if (error) *error = "team: own index " + std::to_string(own_index) + " not in [0, " +
                        std::to_string(plans.size()) + ")";
    return false;
  }
  team_plans_ = std::move(plans);
  own_index_ = own_index;
  return true;
}

void MissionLogic::UpdateTakeover(const MissionInputs& in) {
  if (team_plans_.empty() || !options_.takeover.enabled) return;
  if (now_ns_ - awake_since_ns_ < ToNs(options_.takeover.lost_timeout_s)) return;
  const int n = static_cast<int>(team_plans_.size());
  std::vector<MemberState> members(n);
  std::vector<size_t> next(n, 0);
  std::vector<std::string> names(n);
  std::vector<Eigen::Vector3d> last_p(n, Eigen::Vector3d::Constant(std::nan("")));
  std::vector<Claim> last_claim(n);
  std::vector<int64_t> last_stamp(n, 0);
  for (int i = 0; i < n; ++i) names[i] = "team member " + std::to_string(i);
  for (const auto& p : in.peers) {
    const int j = p.team_index;
    if (j < 0 || j >= n || j == own_index_ || p.stamp_ns < members[j].last_heard_ns) continue;
    MemberState& m = members[j];
    m.index = j;
    m.last_heard_ns = p.stamp_ns;
    m.sweep_next_index = p.sweep_next_index;
    m.sweep_waypoints = p.sweep_waypoints;
    m.sweep_end = p.sweep_end;
    m.on_ground = p.on_ground;
    m.help_region = p.help_region;
    m.help_begin = p.help_begin;
    m.help_next = p.help_next;
    m.help_begin_fraction = p.help_begin_fraction;
    m.sweep_end_fraction = p.sweep_end_fraction;
    m.p_W = p.p_WB.head<2>();
    names[j] = p.agent_id;
    last_p[j] = p.p_WB;
    last_claim[j] = p.claim;
    last_stamp[j] = p.stamp_ns;
    // Its progress counts only if its plan is ours of its region (same parameters everywhere);
    // otherwise its whole region is the remainder.
    next[j] = p.sweep_waypoints == team_plans_[j].waypoints.size() ? p.sweep_next_index : 0;
  }
  const double flight_s =
      flight_since_ns_ < 0 ? 0.0 : static_cast<double>(now_ns_ - flight_since_ns_) / kNsPerS;
  const std::vector<int> lost = LostMembers(members, own_index_, now_ns_, flight_s,
                                            options_.takeover);
  for (int j = 0; j < n; ++j) {
    if (members[j].index >= 0) member_names_[j] = names[j];
  }
  members_ = std::move(members);
  if (lost == lost_) return;
  std::vector<TakeoverPiece> pieces = SplitRemainder(team_plans_, lost, next, own_index_);
  // Progress on a piece we already had carries over.
  std::vector<size_t> piece_next(pieces.size());
  std::vector<bool> started(pieces.size(), false);
  for (size_t k = 0; k < pieces.size(); ++k) {
    piece_next[k] = pieces[k].begin;
    for (size_t o = 0; o < pieces_.size(); ++o) {
      if (pieces_[o].region == pieces[k].region && piece_next_[o] >= pieces[k].begin &&
          piece_next_[o] <= pieces[k].end) {
        piece_next[k] = piece_next_[o];
        started[k] = piece_started_[o];
      }
    }
  }
  std::string note = "team: ";
  for (size_t k = 0; k < lost.size(); ++k) note += (k ? ", " : "") + names[lost[k]];
  note += lost.empty() ? "nobody lost" : " lost";
  for (size_t k = 0; k < pieces.size(); ++k) {
    note += (k ? ", " : "; taking over ") + names[pieces[k].region] + "'s waypoints " +
            std::to_string(pieces[k].begin) + "-" + std::to_string(pieces[k].end - 1);
  }
  // What a newly lost member had claimed but not picked is ours to find: remembered, revisited
  // once the sweep (and the pieces taken over) is done. Every survivor does it; the claims
  // protocol decides who picks. (A disc on a lost member's gripper stays with its vehicle.)
  for (int j : lost) {
    if (std::find(lost_.begin(), lost_.end(), j) != lost_.end()) continue;
    const Claim& c = last_claim[j];
    if (!c.active || c.carrying || !c.p_WO.allFinite()) continue;
    memory_.Inherit(c.p_WO, c.color, last_stamp[j]);
    note += "; " + names[j] + "'s " + c.color + " object at (" + Fmt(c.p_WO.x(), 1) + ", " +
            Fmt(c.p_WO.y(), 1) + ") to revisit";
  }
  lost_ = lost;
  lost_vehicles_.clear();
  const double r = options_.takeover.lost_vehicle_radius_m;
  for (int j : lost) {
    if (!last_p[j].allFinite()) continue;
    common::Aabb b;
    b.lo_W << last_p[j].x() - r, last_p[j].y() - r, options_.ground_z_m;
    b.hi_W << last_p[j].x() + r, last_p[j].y() + r,
        std::max(options_.ground_z_m + 1.0, last_p[j].z() + 0.5);
    lost_vehicles_.push_back(b);
  }
  pieces_ = std::move(pieces);
  piece_next_ = std::move(piece_next);
  piece_started_ = std::move(started);
  Enter(mode_, note);
}

Eigen::Vector3d MissionLogic::WaitPoint(const MissionInputs& in) const {
  // At the sweep altitude (not where a servo approach left us, low above an object), and out of
  // the way of the objects peers go for: a hover above a peer's pick-up blocked its climb with
  // the object (the avoidance has no way around a vehicle parked straight above).
  Eigen::Vector3d w = vehicle_.p_WB;
  w.z() = std::max(w.z(), options_.takeoff_altitude_m);
  const double r = options_.wait_clearance_m;
  for (int pass = 0; pass < 3 && r > 0.0; ++pass) {
    for (const PeerState& p : in.peers) {
      if (!p.claim.active || !p.claim.p_WO.allFinite()) continue;
      const Eigen::Vector2d d = w.head<2>() - p.claim.p_WO.head<2>();
      const double n = d.norm();
      if (n >= r) continue;
      const Eigen::Vector2d dir = n > 1e-6 ? Eigen::Vector2d(d / n) : Eigen::Vector2d(1.0, 0.0);
      w.head<2>() = p.claim.p_WO.head<2>() + dir * r;
    }
  }
  return w;
}

std::string MissionLogic::MemberName(int index) const {
  const auto it = member_names_.find(index);
  return it != member_names_.end() ? it->second : "team member " + std::to_string(index);
}

void MissionLogic::UpdateHelp() {
  if (members_.empty()) return;
  // As a helper: withdraw an offer that no longer stands (the member lost, not stopping at its
  // begin, or a helper with a smaller index on it); once done, the offer is announced until the
  // member counts the tail as flown (its progress then passes the begin).
  if (help_.region >= 0 && !HelpStands(help_, members_, lost_, own_index_)) {
    if (HelpOpen()) {
      Enter(mode_, "help on " + MemberName(help_.region) + "'s waypoints withdrawn (" +
                       (std::find(lost_.begin(), lost_.end(), help_.region) != lost_.end()
                            ? "it is lost"
                            : "it flies them itself or another agent helps it") +
                       ")");
    }
    help_ = TakeoverPiece();
    help_next_ = 0;
    waiting_for_helper_ = waiting_for_claims_ = false;
  }
  // As the helped member: an offer covers [its cut, our tail cut) (the helper took the rest of
  // our sweep as it was then); done once the helper's progress reaches the tail's index.
  const size_t n = sweep_.waypoints.size();
  const size_t tail = tail_done_from_;
  const double tail_f = tail_done_fraction_;
  auto pos = [](size_t k, double f) {  // a cut's place along the sweep, in waypoint indices
    return f > 0.0 ? static_cast<double>(k) - 1.0 + f : static_cast<double>(k);
  };
  const MemberState* h = StandingOffer(members_, lost_, own_index_, tail);
  const double offer_at = h != nullptr ? pos(h->help_begin, h->help_begin_fraction) : 0.0;
  const bool applies =
      h != nullptr && offer_at < pos(tail, tail_f) && offer_at > ProgressPosition();
  size_t end = tail;
  double end_f = tail_f;
  int helper = -1;
  if (applies && h->help_next >= tail) {
    tail_done_from_ = end = h->help_begin;
    tail_done_fraction_ = end_f = h->help_begin_fraction;
  } else if (applies) {
    end = h->help_begin;
    end_f = h->help_begin_fraction;
    helper = h->index;
  }
  if (end != own_end_ || end_f != own_end_fraction_) own_end_reached_ = false;
  own_end_fraction_ = end_f;
  if (end == own_end_ && helper == helper_index_) return;
  const std::string inside =
      end_f > 0.0 ? " (from " + Fmt(100.0 * end_f, 0) + " % of the leg into " +
                        std::to_string(end) + ")"
                  : "";
  std::string note;
  if (helper >= 0) {
    note = MemberName(helper) + " sweeps our waypoints " + std::to_string(end) + "-" +
           std::to_string(tail - 1) + inside;
  } else if (end < tail) {
    note = "waypoints " + std::to_string(end) + "-" + std::to_string(tail - 1) + inside +
           " swept by " + MemberName(h->index);
  } else if (end < n) {
    note = "waypoints " + std::to_string(end) + "-" + std::to_string(n - 1) +
           " were swept by helpers; the helper of the rest is lost or withdrew";
  } else {
    note = "our whole sweep is ours again (the helper is lost or withdrew)";
  }
  own_end_ = end;
  helper_index_ = helper;
  if (helper < 0) waiting_for_helper_ = waiting_for_claims_ = false;
  Enter(mode_, note);
}

int MissionLogic::OpenPiece() const {
  for (size_t k = 0; k < pieces_.size(); ++k) {
    if (piece_next_[k] < pieces_[k].end) return static_cast<int>(k);
  }
  return -1;
}

const planning::Waypoint* MissionLogic::TakeoverWaypoint() const {
  const int k = OpenPiece();
  return k < 0 ? nullptr : &team_plans_[pieces_[k].region].waypoints[piece_next_[k]];
}

bool MissionLogic::ExploreTarget(Eigen::Vector3d* target, double* yaw) const {
  *yaw = yaw_hold_;
  if (route_index_ < route_.size()) {
    *target = route_[route_index_];
    if (progress_.next_index < sweep_.waypoints.size()) {
      *yaw = sweep_.waypoints[progress_.next_index].yaw_rad;
    }
    return true;
  }
  if (progress_.has_resume_point) {
    *target = progress_.resume_W;
    if (progress_.next_index < sweep_.waypoints.size()) {
      *yaw = sweep_.waypoints[progress_.next_index].yaw_rad;
    }
    return true;
  }
  if (OwnSweepTarget(target, yaw)) return true;
  // Our own region done: the pieces of lost members' regions, then the piece of a live member's
  // sweep we offered to fly.
  if (const planning::Waypoint* w = TakeoverWaypoint()) {
    *target = w->p_W;
    *yaw = w->yaw_rad;
    return true;
  }
  if (HelpOpen()) {
    *target = HelpTarget();
    *yaw = team_plans_[help_.region].waypoints[help_next_].yaw_rad;
    return true;
  }
  return false;
}

bool MissionLogic::OwnSweepTarget(Eigen::Vector3d* p, double* yaw) const {
  const size_t next = progress_.next_index;
  if (own_end_fraction_ > 0.0 && next == own_end_ && next < sweep_.waypoints.size()) {
    if (own_end_reached_) return false;
    *p = CutPoint(sweep_, own_end_, own_end_fraction_);
    *yaw = sweep_.waypoints[next].yaw_rad;
    return true;
  }
  if (next >= own_end_ || next >= sweep_.waypoints.size()) return false;
  *p = sweep_.waypoints[next].p_W;
  *yaw = sweep_.waypoints[next].yaw_rad;
  return true;
}

const Eigen::Vector3d MissionLogic::HelpTarget() const {
  const planning::SweepPlan& plan = team_plans_[help_.region];
  if (help_next_ == help_.begin && help_.begin_fraction > 0.0 && !help_reached_start_) {
    return CutPoint(plan, help_.begin, help_.begin_fraction);
  }
  return plan.waypoints[help_next_].p_W;
}

double MissionLogic::ProgressPosition() const {
  const size_t next = progress_.next_index;
  if (next == 0 || sweep_.waypoints.empty()) return 0.0;
  if (next >= sweep_.waypoints.size()) return static_cast<double>(sweep_.waypoints.size());
  const Eigen::Vector3d& p = progress_.has_resume_point ? progress_.resume_W : vehicle_.p_WB;
  const Eigen::Vector2d a = sweep_.waypoints[next - 1].p_W.head<2>();
  const Eigen::Vector2d b = sweep_.waypoints[next].p_W.head<2>();
  const double len2 = (b - a).squaredNorm();
  const double t = len2 > 1e-9 ? std::clamp((p.head<2>() - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
  return static_cast<double>(next) - 1.0 + t;
}

void MissionLogic::AdvanceExplore() {
  Eigen::Vector3d target;
  double yaw;
  if (!ExploreTarget(&target, &yaw)) return;
  segment_start_ = target;
  if (route_index_ < route_.size()) {
    ++route_index_;
  } else if (progress_.has_resume_point) {
    progress_.has_resume_point = false;
  } else if (!OwnSweepDone()) {
    if (own_end_fraction_ > 0.0 && progress_.next_index == own_end_) {
      own_end_reached_ = true;  // at the cut point: a helper sweeps on from here
    } else {
      ++progress_.next_index;
    }
  } else if (const int k = OpenPiece(); k >= 0) {
    ++piece_next_[k];
  } else if (HelpOpen()) {
    if (help_next_ == help_.begin && help_.begin_fraction > 0.0 && !help_reached_start_) {
      help_reached_start_ = true;
      return;
    }
    ++help_next_;
    if (!HelpOpen()) Enter(mode_, "swept " + MemberName(help_.region) + "'s waypoints " +
                                      std::to_string(help_.begin) + "-" +
                                      std::to_string(help_.end - 1));
  }
}

double MissionLogic::LandSpeed() const {
  const bool high = z_ramp_ - options_.ground_z_m > options_.land_slow_height_m;
  return high && options_.land_fast_speed_mps > 0.0 ? options_.land_fast_speed_mps
                                                    : options_.land_speed_mps;
}

double MissionLogic::TransitSpeed() const {
  return options_.transit_speed_mps > 0.0 ? options_.transit_speed_mps : options_.cruise_speed_mps;
}

PositionReference MissionLogic::Carrot(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                       double yaw, double cruise_speed) {
  PositionReference ref;
  ref.valid = true;
  ref.stamp_ns = now_ns_;
  ref.yaw_rad = yaw;
  const Eigen::Vector3d seg = to - from;
  const double len = seg.norm();
  if (len < 1e-6) {
    ref.p_W = to;
    return ref;
  }
  const Eigen::Vector3d dir = seg / len;
  const double s_vehicle = std::clamp((vehicle_.p_WB - from).dot(dir), 0.0, len);
  if (!(from == carrot_from_ && to == carrot_to_)) {
    // A new segment: start the reference where the vehicle is along it.
    carrot_from_ = from;
    carrot_to_ = to;
    carrot_s_ = s_vehicle;
    // Up to the sweep's cruise speed at once (a step the controller is known to take), faster
    // only as the vehicle gets there: from the vehicle's own speed along the segment, at
    // cruise_accel_mps2. A transit leg does not start with a 0 -> transit-speed step.
    carrot_v_ = std::max(std::min(cruise_speed, options_.cruise_speed_mps),
                         std::min(cruise_speed, vehicle_.v_WB_W.dot(dir)));
  }
  carrot_v_ = std::min(cruise_speed, carrot_v_ + options_.cruise_accel_mps2 * dt_s_);
  const double speed =
      std::min(carrot_v_, std::sqrt(2.0 * options_.cruise_accel_mps2 * (len - carrot_s_)));
  carrot_s_ = std::min({len, carrot_s_ + speed * dt_s_, s_vehicle + options_.lookahead_m});
  ref.p_W = from + carrot_s_ * dir;
  ref.v_W = carrot_s_ < len ? Eigen::Vector3d(speed * dir) : Eigen::Vector3d::Zero();
  return ref;
}

PositionReference MissionLogic::Hold(const Eigen::Vector3d& p, double yaw) const {
  PositionReference ref;
  ref.valid = true;
  ref.stamp_ns = now_ns_;
  ref.p_W = p;
  ref.yaw_rad = yaw;
  return ref;
}

// ---------------------------------------------------------------------------------------------
// Transitions

void MissionLogic::Enter(Mode to, const std::string& reason) {
  LogTransition(to, reason);
  if (to == mode_) return;  // a logged event without a mode change (e.g. a refused command)
  const Mode from = mode_;
  // Leaving a pause for another state (land, return): what the vehicle was doing before it.
  const Mode was = from == Mode::kPaused ? paused_from_ : from;
  if (to == Mode::kReturn || to == Mode::kLand || !InFlight(to)) return_pending_ = false;
  if (from == Mode::kExplore) explore_time_s_ += Elapsed();
  mode_ = to;
  mode_since_ns_ = now_ns_;
  const Eigen::Vector3d p = vehicle_.p_WB;
  switch (to) {
    case Mode::kTakeOff:
      if (flight_since_ns_ < 0) flight_since_ns_ = now_ns_;
      if (!InFlight(from)) home_W_ = p;  // return-and-land comes back here
      hold_W_ = p;
      z_ramp_ = p.z();
      yaw_hold_ = vehicle_.yaw_rad;
      break;
    case Mode::kExplore: {
      claim_ = Claim();
      target_id_ = -1;
      // A new wait (if any) starts where the vehicle is then.
      waiting_for_claims_ = waiting_for_helper_ = false;
      if (gripper_cmd_.magnet == MagnetCommand::kOn) Pulse(MagnetCommand::kOff);
      // Back to where the sweep broke off (around obstacles if needed).
      route_.clear();
      route_index_ = 0;
      segment_start_ = p;
      Eigen::Vector3d target;
      double yaw;
      if (ExploreTarget(&target, &yaw)) {
        route_ = Transit(p, target);
        if (!route_.empty()) route_.pop_back();  // the target itself is followed as usual
      }
      break;
    }
    case Mode::kServo:
      yaw_hold_ = vehicle_.yaw_rad;
      centred_since_ns_ = -1;
      blocked_since_ns_ = -1;
      break;
    case Mode::kGrasp:
      Pulse(MagnetCommand::kOn);
      z_ref_G_ = GripperNow().z();
      bottom_since_ns_ = -1;
      break;
    case Mode::kVerifyGrasp:
      hold_W_ = p;
      z_ramp_ = p.z();
      contact_lost_since_ns_ = -1;
      hold_since_ns_ = -1;
      claim_.carrying = true;
      break;
    case Mode::kDeliver: {
      // The object rides with us now; forget it as a ground object.
      memory_.Remove(target_id_);
      contact_lost_since_ns_ = -1;
      // The box centre first; another point of the box only if a peer sits on it (StepDeliver).
      drop_candidates_ = DropCandidates(options_.drop_box_W.head<2>(), options_.drop);
      drop_index_ = 0;
      drop_occupied_since_ns_ = -1;
      const Eigen::Vector3d climb(p.x(), p.y(), std::max(p.z(), options_.transit_altitude_m));
      route_ = {climb};
      const auto rest = DropRoute(climb, options_.transit_altitude_m);
      route_.insert(route_.end(), rest.begin(), rest.end());
      if (rest.empty()) route_.clear();  // no path: StepDeliver fails
      route_index_ = 0;
      segment_start_ = p;
      break;
    }
    case Mode::kRelease:
      hold_W_ = p;
      Pulse(MagnetCommand::kOff);
      release_attempts_ = 1;
      break;
    case Mode::kRecover:
      claim_ = Claim();
      if (gripper_cmd_.magnet == MagnetCommand::kOn) Pulse(MagnetCommand::kOff);
      hold_W_ = p;
      z_ramp_ = p.z();
      break;
    case Mode::kLand:
      claim_ = Claim();
      // Holding an object: land with it rather than dropping it from the air; it is released
      // on the ground.
      if (gripper_cmd_.magnet == MagnetCommand::kOn && !Delivering(was)) {
        Pulse(MagnetCommand::kOff);
      }
      // Not onto a mapped obstacle or a lost member's vehicle: the nearest clear spot, reached at
      // this height before the descent starts (StepLand).
      hold_W_ = LandingSpot(p);
      z_ramp_ = p.z();
      break;
    case Mode::kReturn: {
      claim_ = Claim();
      target_id_ = -1;
      if (gripper_cmd_.magnet == MagnetCommand::kOn) Pulse(MagnetCommand::kOff);
      yaw_hold_ = vehicle_.yaw_rad;
      // Up to transit altitude where it is, then home around obstacles; StepReturn lands there.
      const Eigen::Vector3d climb(p.x(), p.y(), std::max(p.z(), options_.transit_altitude_m));
      const Eigen::Vector3d above_home(home_W_.x(), home_W_.y(), options_.transit_altitude_m);
      route_ = {climb};
      const auto leg = Transit(climb, above_home);
      route_.insert(route_.end(), leg.begin(), leg.end());
      if (leg.empty()) route_.clear();  // no path: StepReturn lands where it is
      route_index_ = 0;
      segment_start_ = p;
      break;
    }
    case Mode::kPaused:  // entered through Pause() only
      break;
    case Mode::kIdle:
    case Mode::kLanded:
      claim_ = Claim();
      if (gripper_cmd_.magnet == MagnetCommand::kOn) Pulse(MagnetCommand::kOff);
      break;
  }
  (void)was;
}

void MissionLogic::Step(const MissionInputs& in) {
  // Global failure exit: no fresh state estimate while flying.
  if (InFlight(mode_) && mode_ != Mode::kLand && !vehicle_fresh_) {
    Enter(Mode::kLand, "odometry stale");
    return;
  }
  // Battery: land unless delivering; land even when delivering below the critical voltage.
  // Also while paused (judged by the paused state).
  const Mode active = mode_ == Mode::kPaused ? paused_from_ : mode_;
  if (InFlight(mode_) && mode_ != Mode::kLand) {
    if (battery_critical_) {
      Enter(Mode::kLand, "battery critical (" + Fmt(battery_v_) + " V)");
      return;
    }
    if (battery_low_ && !Delivering(active)) {
      Enter(Mode::kLand, "battery low (" + Fmt(battery_v_) + " V)");
      return;
    }
  }
  // A return-and-land that waited for the delivery in hand: the delivery is over (released,
  // dropped or given up).
  if (return_pending_ && InFlight(mode_) && !Delivering(mode_) && mode_ != Mode::kPaused &&
      mode_ != Mode::kLand && mode_ != Mode::kReturn) {
    Enter(Mode::kReturn, "return command: delivery over");
    return;
  }
  switch (mode_) {
    case Mode::kIdle:
    case Mode::kLanded: break;
    case Mode::kTakeOff: StepTakeOff(); break;
    case Mode::kExplore: StepExplore(in); break;
    case Mode::kServo: StepServo(in); break;
    case Mode::kGrasp: StepGrasp(in); break;
    case Mode::kVerifyGrasp: StepVerify(); break;
    case Mode::kDeliver: StepDeliver(); break;
    case Mode::kRelease: StepRelease(); break;
    case Mode::kRecover: StepRecover(in); break;
    case Mode::kLand: StepLand(); break;
    case Mode::kPaused: break;  // hover until resume, land or return (no timeout)
    case Mode::kReturn: StepReturn(); break;
  }
}

void MissionLogic::StepTakeOff() {
  z_ramp_ = std::min(options_.takeoff_altitude_m, z_ramp_ + options_.climb_speed_mps * dt_s_);
  if (std::abs(vehicle_.p_WB.z() - options_.takeoff_altitude_m) <= options_.waypoint_tolerance_m) {
    Enter(Mode::kExplore, "take-off altitude reached");
  } else if (Elapsed() > Timeout(mode_)) {
    Enter(Mode::kLand, "take-off timeout");
  }
}

void MissionLogic::StepExplore(const MissionInputs& in) {
  if (explore_time_s_ + Elapsed() > Timeout(mode_)) {
    Enter(Mode::kLand, "explore timeout");
    return;
  }
  const int candidate = SelectCandidate(in);
  if (candidate >= 0) {
    const KnownObject* o = memory_.Find(candidate);
    target_id_ = candidate;
    revisit_id_ = -1;
    // Resume the sweep exactly here afterwards (unless heading back to a resume point already).
    if (!progress_.has_resume_point && route_index_ >= route_.size()) {
      progress_.BreakOff(vehicle_.p_WB);
    }
    claim_.active = true;
    claim_.p_WO = o->last.p_WO;
    claim_.color = o->last.color;
    claim_.priority = ClaimPriority(vehicle_.p_WB, o->last.p_WO);
    claim_.carrying = false;
    Enter(Mode::kServo, "detected " + Describe(o->last));
    return;
  }
  // Starting a piece of a lost member's region (or one we offered to fly): a transit to it
  // around the obstacles first.
  const bool at_leisure =
      OwnSweepDone() && !progress_.has_resume_point && route_index_ >= route_.size();
  if (const int k = OpenPiece(); k >= 0 && !piece_started_[k] && at_leisure) {
    piece_started_[k] = true;
    route_ = Transit(vehicle_.p_WB, TakeoverWaypoint()->p_W);
    route_index_ = 0;
    segment_start_ = vehicle_.p_WB;
  } else if (k < 0 && HelpOpen() && !help_started_ && at_leisure) {
    help_started_ = true;
    route_ = Transit(vehicle_.p_WB, HelpTarget());
    route_index_ = 0;
    segment_start_ = vehicle_.p_WB;
  }
  Eigen::Vector3d target;
  double yaw;
  // Advance past every reached waypoint (several may be reached in one tick).
  for (int guard = 0; guard < 1000 && ExploreTarget(&target, &yaw) && Reached(target); ++guard) {
    AdvanceExplore();
  }
  if (ExploreTarget(&target, &yaw)) return;

  // Sweep done. Revisit remembered objects that are out of view; land when none is left.
  if (revisit_id_ >= 0) {
    const KnownObject* o = memory_.Find(revisit_id_);
    if (o == nullptr) {
      revisit_id_ = -1;
    } else {
      Eigen::Vector3d above = o->last.p_WO;
      above.z() = options_.takeoff_altitude_m;
      if (Reached(above) && o->yielded_until_ns > now_ns_) {
        revisit_id_ = -1;  // seen there, and a peer's claim on it counts: wait for it (below)
      } else if (Reached(above)) {
        memory_.Remove(revisit_id_);  // not seen where it was: gone (picked by someone, moved)
        revisit_id_ = -1;
        if (retry_round_ > 0) ++retry_unseen_;
      } else {
        return;
      }
    }
  }
  double best = std::numeric_limits<double>::infinity();
  for (const auto& o : memory_.objects()) {
    if (o.blacklisted || o.yielded_until_ns > now_ns_) continue;
    const double d = (o.last.p_WO.head<2>() - vehicle_.p_WB.head<2>()).norm();
    if (d < best) {
      best = d;
      revisit_id_ = o.id;
    }
  }
  if (revisit_id_ >= 0) {
    waiting_for_claims_ = false;
    segment_start_ = vehicle_.p_WB;
    return;
  }
  // A piece we helped with is done: hover until its member counts it as flown (UpdateHelp then
  // clears the offer), so that it is not offered again.
  if (help_.region >= 0 && !HelpOpen()) {
    if (!waiting_for_helper_) {
      waiting_for_helper_ = true;
      wait_W_ = WaitPoint(in);
      wait_from_W_ = vehicle_.p_WB;
    }
    waiting_for_claims_ = true;  // hover at wait_W_
    return;
  }
  // Nothing left here: offer to sweep the tail of a live member's sweep, if that saves time.
  if (help_.region < 0 && helper_index_ < 0) {
    const double factor =
        options_.cruise_speed_mps / std::max(options_.cruise_speed_mps, TransitSpeed());
    const TakeoverPiece offer = ChooseHelp(team_plans_, members_, lost_, own_index_,
                                           vehicle_.p_WB.head<2>(), factor, options_.takeover);
    if (offer.region >= 0) {
      help_ = offer;
      help_next_ = offer.begin;
      help_started_ = false;
      help_reached_start_ = false;
      waiting_for_claims_ = false;
      segment_start_ = vehicle_.p_WB;
      Enter(mode_, "helping " + MemberName(offer.region) + ": its waypoints " +
                       std::to_string(offer.begin) + "-" + std::to_string(offer.end - 1) +
                       (offer.begin_fraction > 0.0
                            ? " (from " + Fmt(100.0 * offer.begin_fraction, 0) +
                                  " % of the leg into " + std::to_string(offer.begin) + ")"
                            : ""));
      return;
    }
  }
  // Objects yielded to a peer's claim are still on the ground as far as we know: hover here
  // until each claim ends (the peer picked it: our revisit then finds it gone) or stops counting
  // (ClaimJudge), instead of landing with them left to a peer that may fail.
  int yielded = 0;
  for (const auto& o : memory_.objects()) yielded += !o.blacklisted && o.yielded_until_ns > now_ns_ ? 1 : 0;
  if (yielded > 0) {
    if (!waiting_for_claims_) {
      waiting_for_claims_ = true;
      wait_W_ = WaitPoint(in);
      wait_from_W_ = vehicle_.p_WB;
      Enter(mode_, "sweep done: waiting for " + std::to_string(yielded) + " object(s) other agents claimed");
    }
    return;
  }
  waiting_for_claims_ = false;
  if (retry_round_ < options_.blacklist_retry_rounds && memory_.CountBlacklisted() > 0) {
    ++retry_round_;
    const int n = memory_.Pardon(now_ns_);
    Enter(mode_, "retrying " + std::to_string(n) + " blacklisted object(s), round " +
                     std::to_string(retry_round_) + " of " +
                     std::to_string(options_.blacklist_retry_rounds));
    return;
  }
  // A pardoned object that was not where it was remembered has moved (a moving disc): fly the
  // sweep once more to find it, instead of landing with it still in the arena.
  if (retry_unseen_ > 0 && !retry_swept_ && !sweep_.waypoints.empty()) {
    retry_swept_ = true;
    tail_done_from_ = own_end_ = sweep_.waypoints.size();
    tail_done_fraction_ = own_end_fraction_ = 0.0;
    own_end_reached_ = false;
    progress_ = planning::SweepProgress();
    segment_start_ = vehicle_.p_WB;
    Enter(mode_, "sweeping again: " + std::to_string(retry_unseen_) +
                     " retried object(s) not where they were");
    return;
  }
  // A helper still sweeps the tail of our region: hover until it is done (or lost: then the
  // tail is ours again, UpdateHelp).
  if (helper_index_ >= 0) {
    if (!waiting_for_helper_) {
      waiting_for_helper_ = true;
      wait_W_ = WaitPoint(in);
      wait_from_W_ = vehicle_.p_WB;
      Enter(mode_, "sweep done up to waypoint " + std::to_string(own_end_) + ": waiting for " +
                       MemberName(helper_index_) + " to sweep the rest");
    }
    waiting_for_claims_ = true;  // hover at wait_W_
    return;
  }
  waiting_for_helper_ = false;
  waiting_for_claims_ = false;
  if (sweep_pass_ < options_.sweep_passes && !sweep_.waypoints.empty()) {
    ++sweep_pass_;
    tail_done_from_ = own_end_ = sweep_.waypoints.size();
    tail_done_fraction_ = own_end_fraction_ = 0.0;
    own_end_reached_ = false;
    progress_ = planning::SweepProgress();
    segment_start_ = vehicle_.p_WB;
    Enter(mode_, "sweep pass " + std::to_string(sweep_pass_) + " of " +
                     std::to_string(options_.sweep_passes));
    return;
  }
  Enter(Mode::kLand, "region done, no known objects");
}

bool MissionLogic::YieldIfOutclaimed(const MissionInputs& in, Mode to, const char* context) {
  const PeerState* peer =
      WinningPeer(in.peers, now_ns_, claim_, options_.agent_id, options_.claims);
  if (peer == nullptr) return false;
  memory_.Find(target_id_)->yielded_until_ns = now_ns_ + ToNs(options_.claims.yield_hold_s);
  ++status_.yields;
  Enter(to, "yield to " + peer->agent_id + "'s claim" + context);
  return true;
}

void MissionLogic::StepServo(const MissionInputs& in) {
  TrackedObject track;
  const double servo_timeout_s = std::max(options_.track_timeout_s, options_.servo_track_timeout_s);
  if (!memory_.Fresh(target_id_, now_ns_, servo_timeout_s, &track)) {
    FailTarget();
    Enter(Mode::kExplore, "object lost while servoing");
    return;
  }
  claim_.p_WO = track.p_WO;
  if (YieldIfOutclaimed(in, Mode::kExplore, "")) return;
  if (Elapsed() > Timeout(mode_)) {
    FailTarget();
    Enter(Mode::kExplore, "servo timeout");
    return;
  }
  const Eigen::Vector3d now_O = PredictObject(track, now_ns_, options_.servo.latency_s,
                                              options_.servo.max_prediction_turn_s);
  // Centred on a prediction is not enough: the descent starts only on a fresh detection (the
  // grasp's own freshness test), else a 5 km/h disc that slipped out of view is "lost" at once.
  const bool seen = memory_.Fresh(target_id_, now_ns_, options_.track_timeout_s);
  // Next to an obstacle: follow at the servo height (the controller keeps the clearance), do
  // not descend; give up if it stays there.
  const bool blocked = DescentBlocked(now_O);
  if (!blocked) {
    blocked_since_ns_ = -1;
  } else if (blocked_since_ns_ < 0) {
    blocked_since_ns_ = now_ns_;
  } else if (now_ns_ - blocked_since_ns_ > ToNs(options_.blocked_follow_s)) {
    FailTarget();
    Enter(Mode::kExplore, "object stayed next to an obstacle for " +
                              Fmt(options_.blocked_follow_s, 1) + " s");
    return;
  }
  if (!blocked && InBall(options_.servo, GripperNow(), now_O)) {
    if (centred_since_ns_ < 0) centred_since_ns_ = now_ns_;
    if (seen && now_ns_ - centred_since_ns_ >= ToNs(options_.servo.centered_dwell_s)) {
      Enter(Mode::kGrasp, "centred above the object");
    }
  } else {
    centred_since_ns_ = -1;
  }
}

void MissionLogic::StepGrasp(const MissionInputs& in) {
  if (Contact()) {
    Enter(Mode::kVerifyGrasp,
          "contact (" + std::to_string(gripper_.hall_contacts) + " Hall sensors)");
    return;
  }
  TrackedObject track;
  // Close above the object the gripper can hide it from the camera: keep going on the last
  // estimate for a while instead of aborting.
  const KnownObject* target = memory_.Find(target_id_);
  const bool blind = target != nullptr &&
                     GripperNow().z() - target->last.p_WO.z() < options_.blind_height_m;
  const double timeout_s =
      blind ? std::max(options_.track_timeout_s, options_.blind_track_timeout_s)
            : options_.track_timeout_s;
  if (!memory_.Fresh(target_id_, now_ns_, timeout_s, &track)) {
    FailTarget();
    Enter(Mode::kRecover, "object lost during descent");
    return;
  }
  claim_.p_WO = track.p_WO;
  if (YieldIfOutclaimed(in, Mode::kRecover, " during descent")) return;
  if (DescentBlocked(track.p_WO)) {
    Enter(Mode::kRecover, "object moved next to an obstacle during the descent");
    return;
  }
  if (Elapsed() > Timeout(mode_)) {
    FailTarget();
    Enter(Mode::kRecover, "grasp timeout");
    return;
  }
  const double bottom = track.p_WO.z() - options_.servo.push_depth_m;
  if (z_ref_G_ <= bottom + 1e-6 && GripperNow().z() <= track.p_WO.z() + 0.1) {
    if (bottom_since_ns_ < 0) bottom_since_ns_ = now_ns_;
    if (now_ns_ - bottom_since_ns_ > ToNs(options_.contact_wait_s)) {
      FailTarget();
      Enter(Mode::kRecover, "no contact at the bottom of the descent");
    }
  } else {
    bottom_since_ns_ = -1;
  }
}

void MissionLogic::StepVerify() {
  z_ramp_ = std::min(hold_W_.z() + options_.verify_height_m,
                     z_ramp_ + options_.climb_speed_mps * dt_s_);
  if (ContactLostTooLong()) {
    FailTarget();
    Enter(Mode::kRecover, "grasp lost while verifying");
    return;
  }
  if (Elapsed() > Timeout(mode_)) {
    FailTarget();
    Enter(Mode::kRecover, "verify timeout");
    return;
  }
  const bool at_height =
      vehicle_.p_WB.z() >= hold_W_.z() + options_.verify_height_m - options_.waypoint_tolerance_m;
  if (at_height && Contact()) {
    if (hold_since_ns_ < 0) hold_since_ns_ = now_ns_;
    if (now_ns_ - hold_since_ns_ >= ToNs(options_.verify_hold_s)) {
      Enter(Mode::kDeliver, "grasp verified");
    }
  } else {
    hold_since_ns_ = -1;
  }
}

std::vector<Eigen::Vector3d> MissionLogic::DropRoute(const Eigen::Vector3d& from, double altitude) {
  const Eigen::Vector2d& xy = drop_candidates_[drop_index_];
  const Eigen::Vector3d above(xy.x(), xy.y(), altitude);
  Eigen::Vector3d release_G(xy.x(), xy.y(), options_.drop_box_W.z() + options_.drop_height_m);
  const Eigen::Vector3d release_B = BodyForGripper(options_.servo, release_G, yaw_hold_);
  std::vector<Eigen::Vector3d> route = Transit(from, above);
  const auto down = Transit(above, release_B);
  if (route.empty() || down.empty()) return {};
  route.insert(route.end(), down.begin(), down.end());
  return route;
}

void MissionLogic::UpdateDropPoint() {
  if (drop_candidates_.size() < 2) return;
  const Eigen::Vector2d& centre = options_.drop_box_W.head<2>();
  if ((vehicle_.p_WB.head<2>() - centre).norm() > options_.drop_approach_radius_m) return;
  const double top_z = options_.drop_box_W.z();
  if (!DropPointOccupied(drop_candidates_[drop_index_], top_z, judged_.peers, now_ns_, options_.claims,
                         options_.drop)) {
    drop_occupied_since_ns_ = -1;
    return;
  }
  if (drop_occupied_since_ns_ < 0) drop_occupied_since_ns_ = now_ns_;
  if (now_ns_ - drop_occupied_since_ns_ < ToNs(options_.drop.wait_s)) return;
  const size_t next = ChooseDropPoint(drop_candidates_, top_z, judged_.peers, now_ns_, options_.claims,
                                      options_.drop, own_index_ > 0 ? static_cast<size_t>(own_index_) : 0);
  drop_occupied_since_ns_ = -1;
  if (next == drop_index_) return;
  const size_t was = drop_index_;
  drop_index_ = next;
  // Over to the new point at our height (at least the release height), then down.
  const double altitude = std::max(vehicle_.p_WB.z(), options_.drop_box_W.z() + options_.drop_height_m);
  const auto route = DropRoute(vehicle_.p_WB, altitude);
  if (route.empty()) {
    drop_index_ = was;  // no path there: stay with the point we had
    return;
  }
  route_ = route;
  route_index_ = 0;
  segment_start_ = vehicle_.p_WB;
  const Eigen::Vector2d& xy = drop_candidates_[drop_index_];
  Enter(mode_, "release point occupied by a peer for " + Fmt(options_.drop.wait_s, 0) + " s: releasing at (" +
                   Fmt(xy.x(), 1) + ", " + Fmt(xy.y(), 1) + ") instead");
}

void MissionLogic::StepDeliver() {
  if (route_.empty()) {
    Enter(Mode::kLand, "no free path to the drop box");
    return;
  }
  UpdateDropPoint();
  if (ContactLostTooLong()) {
    ++status_.grasp_failures;
    Enter(Mode::kExplore, "object dropped in transit");
    return;
  }
  if (Elapsed() > Timeout(mode_)) {
    Enter(Mode::kLand, "deliver timeout");
    return;
  }
  while (route_index_ < route_.size() && Reached(route_[route_index_])) {
    segment_start_ = route_[route_index_];
    ++route_index_;
  }
  if (route_index_ >= route_.size() &&
      (vehicle_.p_WB - route_.back()).norm() <= options_.drop_tolerance_m && CalmRelease()) {
    Enter(Mode::kRelease, "above the drop box");
  }
}

bool MissionLogic::CalmRelease() const {
  constexpr double kGravityMps2 = 9.81;
  const Eigen::Vector2d v = vehicle_.v_WB_W.head<2>();
  if (!(v.norm() <= options_.release_max_speed_mps)) return false;
  const double h = std::max(0.0, vehicle_.p_WB.z() - options_.drop_box_W.z());
  const double fall_s = std::sqrt(2.0 * h / kGravityMps2);
  const Eigen::Vector2d landing = vehicle_.p_WB.head<2>() + v * fall_s;
  const Eigen::Vector2d off = (landing - options_.drop_box_W.head<2>()).cwiseAbs();
  const Eigen::Vector2d half = 0.5 * options_.drop.box_size_m;
  return off.x() <= half.x() - options_.release_inset_m &&
         off.y() <= half.y() - options_.release_inset_m;
}

void MissionLogic::StepRelease() {
  if (now_ns_ - last_pulse_ns_ >= ToNs(options_.release_wait_s)) {
    if (!Contact()) {
      ++status_.objects_delivered;
      claim_ = Claim();
      if (battery_low_) {
        Enter(Mode::kLand, "released; battery low (" + Fmt(battery_v_) + " V)");
      } else if (return_pending_) {
        Enter(Mode::kReturn, "released; returning home (return command)");
      } else {
        Enter(Mode::kExplore, "released into the drop box");
      }
      return;
    }
    if (release_attempts_ <= options_.release_retries) {
      ++release_attempts_;
      Pulse(MagnetCommand::kOff);
    } else {
      Enter(Mode::kLand, "release failed: object still attached");
      return;
    }
  }
  if (Elapsed() > Timeout(mode_)) Enter(Mode::kLand, "release timeout");
}

void MissionLogic::StepRecover(const MissionInputs& in) {
  z_ramp_ = std::min(options_.takeoff_altitude_m, z_ramp_ + options_.climb_speed_mps * dt_s_);
  if (Elapsed() > Timeout(mode_)) {
    Enter(Mode::kExplore, "recover timeout");
    return;
  }
  // Retry as soon as the target is in view again above recover_retry_altitude_m (a fast disc
  // is long gone by the sweep altitude); give up only at the sweep altitude.
  const double retry_z = std::min(options_.takeoff_altitude_m, options_.recover_retry_altitude_m);
  if (vehicle_.p_WB.z() < retry_z - options_.waypoint_tolerance_m) return;
  const bool at_top =
      std::abs(vehicle_.p_WB.z() - options_.takeoff_altitude_m) <= options_.waypoint_tolerance_m;
  const KnownObject* o = memory_.Find(target_id_);
  TrackedObject track;
  if (o != nullptr && !o->blacklisted && o->yielded_until_ns <= now_ns_ &&
      memory_.Fresh(target_id_, now_ns_, options_.track_timeout_s, &track) &&
      !PeerBeatsObject(in, track)) {
    claim_.active = true;
    claim_.p_WO = track.p_WO;
    claim_.color = track.color;
    claim_.priority = ClaimPriority(vehicle_.p_WB, track.p_WO);
    claim_.carrying = false;
    Enter(Mode::kServo, "retry (attempt " + std::to_string(o->failures + 1) + ")");
    return;
  }
  if (!at_top && (o == nullptr || !o->blacklisted)) return;  // climb on: a wider view
  Enter(Mode::kExplore, o != nullptr && o->blacklisted ? "object blacklisted after " +
                                                             std::to_string(o->failures) +
                                                             " failures"
                                                       : "giving up the object");
}

Eigen::Vector3d MissionLogic::LandingSpot(const Eigen::Vector3d& p) const {
  const double need = std::max(options_.pick_clearance_m, 0.0);
  auto clear = [&](const Eigen::Vector2d& xy) {
    return need <= 0.0 ||
           DescentClearance(Eigen::Vector3d(xy.x(), xy.y(), options_.ground_z_m)) >= need;
  };
  if (clear(p.head<2>())) return p;
  // Rings of candidates around p, nearest first (0.5 m steps out to 20 m, 32 directions).
  for (double r = 0.5; r <= 20.0; r += 0.5) {
    for (int k = 0; k < 32; ++k) {
      const double a = 2.0 * M_PI * k / 32.0;
      const Eigen::Vector2d xy = p.head<2>() + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      if (clear(xy)) return Eigen::Vector3d(xy.x(), xy.y(), p.z());
    }
  }
  return p;  // nothing clear within 20 m: land here (the map is wrong or the arena full)
}

void MissionLogic::StepReturn() {
  if (route_.empty()) {
    Enter(Mode::kLand, "no free path home: landing here");
    return;
  }
  if (Elapsed() > Timeout(mode_)) {
    Enter(Mode::kLand, "return timeout");
    return;
  }
  while (route_index_ < route_.size() && Reached(route_[route_index_])) {
    segment_start_ = route_[route_index_];
    ++route_index_;
  }
  if (route_index_ >= route_.size()) Enter(Mode::kLand, "home reached");
}

void MissionLogic::StepLand() {
  // Over the landing spot first (it may have moved away from an obstacle), then down.
  const bool over = (vehicle_.p_WB.head<2>() - hold_W_.head<2>()).norm() <= options_.waypoint_tolerance_m;
  if (over) z_ramp_ = std::max(options_.ground_z_m, z_ramp_ - LandSpeed() * dt_s_);
  const bool down = vehicle_.p_WB.z() - options_.ground_z_m <= options_.landed_height_m &&
                    vehicle_.v_WB_W.norm() < 0.3;
  if (down) {
    Enter(Mode::kLanded, "touchdown");
  } else if (Elapsed() > Timeout(mode_)) {
    Enter(Mode::kLanded, "land timeout");
  }
}

// ---------------------------------------------------------------------------------------------
// Outputs

MissionOutput MissionLogic::Output(const MissionInputs& in) {
  MissionOutput out;
  out.mode = mode_;
  out.transitioned = last_output_.transitioned;
  switch (mode_) {
    case Mode::kIdle:
    case Mode::kLanded:
      break;  // no reference: on the ground
    case Mode::kTakeOff:
    case Mode::kRecover: {
      const bool climbing = z_ramp_ < options_.takeoff_altitude_m;
      out.reference = Hold(Eigen::Vector3d(hold_W_.x(), hold_W_.y(), z_ramp_), vehicle_.yaw_rad);
      if (mode_ == Mode::kTakeOff) out.reference.yaw_rad = yaw_hold_;
      if (climbing) out.reference.v_W.z() = options_.climb_speed_mps;
      break;
    }
    case Mode::kExplore: {
      Eigen::Vector3d target;
      double yaw;
      if (ExploreTarget(&target, &yaw)) {
        // Searching along the sweep (own or a lost member's piece) at the cruise speed; routes
        // and the way back to where the sweep broke off at the transit speed.
        const bool transit = route_index_ < route_.size() || progress_.has_resume_point;
        out.reference = Carrot(segment_start_, target, yaw,
                               transit ? TransitSpeed() : options_.cruise_speed_mps);
        yaw_hold_ = yaw;
      } else if (const KnownObject* o = revisit_id_ >= 0 ? memory_.Find(revisit_id_) : nullptr) {
        Eigen::Vector3d above = o->last.p_WO;
        above.z() = options_.takeoff_altitude_m;
        out.reference = Carrot(segment_start_, above, yaw_hold_, TransitSpeed());
      } else if (waiting_for_claims_) {
        out.reference = Carrot(wait_from_W_, wait_W_, yaw_hold_, options_.cruise_speed_mps);
      } else {
        out.reference = Hold(vehicle_.p_WB, yaw_hold_);
      }
      break;
    }
    case Mode::kServo: {
      TrackedObject track;
      memory_.Fresh(target_id_, now_ns_, 1e9, &track);
      const double max_z_G = options_.takeoff_altitude_m + options_.servo.p_BG.z();
      out.reference =
          ServoApproachReference(options_.servo, vehicle_, track, now_ns_, max_z_G, yaw_hold_);
      break;
    }
    case Mode::kGrasp: {
      TrackedObject track;
      memory_.Fresh(target_id_, now_ns_, 1e9, &track);
      bool paused = false;
      out.reference = ServoDescentReference(options_.servo, vehicle_, track, now_ns_, dt_s_,
                                            yaw_hold_, &z_ref_G_, &paused);
      // Re-magnetise during the descent to amplify the holding force (paper).
      if (now_ns_ - last_pulse_ns_ >= ToNs(options_.servo.remagnetize_period_s)) {
        Pulse(MagnetCommand::kOn);
      }
      break;
    }
    case Mode::kVerifyGrasp: {
      const double top = hold_W_.z() + options_.verify_height_m;
      out.reference = Hold(Eigen::Vector3d(hold_W_.x(), hold_W_.y(), z_ramp_), yaw_hold_);
      if (z_ramp_ < top) out.reference.v_W.z() = options_.climb_speed_mps;
      claim_.p_WO = vehicle_.p_WB;
      break;
    }
    case Mode::kDeliver: {
      if (route_index_ < route_.size()) {
        out.reference = Carrot(segment_start_, route_[route_index_], yaw_hold_, TransitSpeed());
      } else if (!route_.empty()) {
        out.reference = Hold(route_.back(), yaw_hold_);
      } else {
        out.reference = Hold(vehicle_.p_WB, yaw_hold_);
      }
      claim_.p_WO = vehicle_.p_WB;
      break;
    }
    case Mode::kRelease:
      out.reference = Hold(hold_W_, yaw_hold_);
      break;
    case Mode::kReturn:
      if (route_index_ < route_.size()) {
        out.reference = Carrot(segment_start_, route_[route_index_], yaw_hold_, TransitSpeed());
      } else {
        out.reference = Hold(vehicle_.p_WB, yaw_hold_);
      }
      break;
    case Mode::kPaused:
      out.reference = Hold(pause_hold_W_, pause_yaw_);
      break;
    case Mode::kLand: {
      out.reference = Hold(Eigen::Vector3d(hold_W_.x(), hold_W_.y(), z_ramp_), yaw_hold_);
      if (z_ramp_ > options_.ground_z_m) out.reference.v_W.z() = -LandSpeed();
      break;
    }
  }
  (void)in;
  out.gripper = gripper_cmd_;
  out.claim = claim_;
  status_.mode = mode_;
  status_.mode_since_ns = mode_since_ns_;
  // A tail a helper swept counts as flown (else the team would take it over once we land).
  status_.sweep_next_index =
      progress_.next_index >= tail_done_from_ ? sweep_.waypoints.size() : progress_.next_index;
  status_.sweep_end = own_end_;
  status_.sweep_end_fraction = own_end_fraction_;
  status_.help_begin_fraction = help_.begin_fraction;
  status_.help_region = help_.region;
  status_.help_begin = help_.begin;
  status_.help_next = help_next_;
  status_.sweep_progress =
      sweep_.waypoints.empty()
          ? 1.0
          : std::min(1.0, static_cast<double>(progress_.next_index) /
                              static_cast<double>(sweep_.waypoints.size()));
  status_.objects_known = memory_.CountActive();
  status_.objects_blacklisted = memory_.CountBlacklisted();
  status_.return_pending = return_pending_;
  out.status = status_;
  return out;
}

MissionOutput MissionLogic::Tick(const MissionInputs& in_raw) {
  if (have_tick_ && in_raw.stamp_ns < now_ns_) {
    ++status_.rejected_inputs;
    last_output_.status = status_;
    last_output_.transitioned = false;
    last_output_.gripper.action = GripperAction::kNone;  // never repeat a pulse
    return last_output_;
  }
  dt_s_ = have_tick_ ? static_cast<double>(in_raw.stamp_ns - now_ns_) / kNsPerS : 0.0;
  if (!have_tick_) mode_since_ns_ = in_raw.stamp_ns;
  // After a gap in our own ticks (a frozen process) every peer looks silent until its next
  // sample: judge nobody lost before we have been running for the lost timeout again.
  if (!have_tick_ || dt_s_ > 1.0) awake_since_ns_ = in_raw.stamp_ns;
  have_tick_ = true;
  now_ns_ = in_raw.stamp_ns;
  last_output_.transitioned = false;
  gripper_cmd_.action = GripperAction::kNone;
  // Everything below sees the peers' claims as the judge lets them count.
  judged_ = in_raw;
  judged_.peers = claim_judge_.Judge(in_raw.peers, in_raw.stamp_ns, options_.claims);
  status_.claims_discredited = claim_judge_.discredited();
  status_.last_discredited = claim_judge_.last_reason();
  const MissionInputs& in = judged_;
  ReadInputs(in);
  UpdateTakeover(in);
  UpdateHelp();
  HandleCommand(in.command, nullptr);
  for (const OperatorCommand& c : in.operator_commands) HandleCommand(c.command, &c);
  Step(in);
  last_output_ = Output(in);
  return last_output_;
}

}  // namespace magpie::mission
