#include "magpie/position_control/position_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace magpie::control {
namespace {

constexpr double kNsToS = 1e-9;

double WrapAngle(double a) { return std::remainder(a, 2.0 * M_PI); }

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Does agent (pa, ida) outrank agent (pb, idb)?
bool Outranks(int32_t pa, uint32_t ida, int32_t pb, uint32_t idb) {
  return pa > pb || (pa == pb && ida < idb);
}

}  // namespace

const char* ToString(ControlMode mode) {
  switch (mode) {
    case ControlMode::kIdle: return "idle";
    case ControlMode::kNominal: return "nominal";
    case ControlMode::kHoldLastCommand: return "hold_last_command";
    case ControlMode::kHoverFallback: return "hover_fallback";
    case ControlMode::kOdometryLostHover: return "odometry_lost_hover";
    case ControlMode::kOdometryLostDescend: return "odometry_lost_descend";
    case ControlMode::kOdometryLostHandover: return "odometry_lost_handover";
  }
  return "unknown";
}

std::string PositionControllerOptions::Validate() const {
  std::ostringstream err;
  const std::string m = model.Validate();
  if (!m.empty()) err << "model: " << m;
  const std::string n = nmpc.Validate();
  if (!n.empty()) err << "nmpc: " << n;
  const std::string o = observer.Validate();
  if (!o.empty()) err << "observer: " << o;
  const std::string a = agents.Validate();
  if (!a.empty()) err << "agents: " << a;
  if (model.IsValid() && nmpc.IsValid() &&
      nmpc.max_thrust_n < model.mass_kg * model.gravity_mps2 * 1.1) {
    err << "nmpc.max_thrust_n must be >= 1.1 * mass_kg * gravity (hover margin); ";
  }
  if (!(std::isfinite(min_distance_m) && min_distance_m > 0 && min_distance_m <= 20)) {
    err << "min_distance_m must be in (0, 20] m; ";
  }
  if (!InRange(safety_margin_m, 0, 5)) err << "safety_margin_m must be in [0, 5] m; ";
  if (!InRange(yield_margin_m, 0, 5)) err << "yield_margin_m must be in [0, 5] m; ";
  if (!(std::isfinite(avoidance_range_m) && avoidance_range_m > 0 && avoidance_range_m <= 1000)) {
    err << "avoidance_range_m must be in (0, 1000] m; ";
  }
  if (max_obstacles < 0 || max_obstacles > 16) err << "max_obstacles must be in [0, 16]; ";
  if (!(std::isfinite(yaw_gain_ps) && yaw_gain_ps > 0 && yaw_gain_ps <= 20)) {
    err << "yaw_gain_ps must be in (0, 20] 1/s; ";
  }
  if (!(std::isfinite(max_yaw_rate_radps) && max_yaw_rate_radps > 0 && max_yaw_rate_radps <= 10)) {
    err << "max_yaw_rate_radps must be in (0, 10] rad/s; ";
  }
  if (!InRange(max_speed_direct_s, 0, 5)) err << "max_speed_direct_s must be in [0, 5] s; ";
  if (!InRange(max_vertical_speed_mps, 0, 30)) {
    err << "max_vertical_speed_mps must be in [0, 30] m/s; ";
  }
  if (!InRange(reference_extrapolation_s, 0, 60)) {
    err << "reference_extrapolation_s must be in [0, 60] s; ";
  }
  if (!InRange(max_speed_mps, 0, 30)) err << "max_speed_mps must be in [0, 30] m/s; ";
  if (!InRange(hold_last_command_s, 0, 5)) err << "hold_last_command_s must be in [0, 5] s; ";
  if (!(std::isfinite(odometry_timeout_s) && odometry_timeout_s > 0 && odometry_timeout_s <= 5)) {
    err << "odometry_timeout_s must be in (0, 5] s; ";
  }
  if (!InRange(odometry_hover_s, 0, 60)) err << "odometry_hover_s must be in [0, 60] s; ";
  if (!(std::isfinite(descend_speed_mps) && descend_speed_mps > 0 && descend_speed_mps <= 5)) {
    err << "descend_speed_mps must be in (0, 5] m/s; ";
  }
  if (!(std::isfinite(descend_accel_mps2) && descend_accel_mps2 > 0 && descend_accel_mps2 <= 5)) {
    err << "descend_accel_mps2 must be in (0, 5] m/s^2; ";
  }
  if (!InRange(static_clearance_m, 0, 20)) err << "static_clearance_m must be in [0, 20] m; ";
  if (!(std::isfinite(static_range_m) && static_range_m > 0 && static_range_m <= 1000)) {
    err << "static_range_m must be in (0, 1000] m; ";
  }
  if (max_static_boxes < 0 || max_static_boxes > 64) err << "max_static_boxes must be in [0, 64]; ";
  if (!InRange(ground_z_m, -1e4, 1e4)) err << "ground_z_m must be in [-1e4, 1e4] m; ";
  if (!InRange(min_height_m, 0, 100)) err << "min_height_m must be in [0, 100] m; ";
  if (!InRange(floor_slack_m, 0, 10)) err << "floor_slack_m must be in [0, 10] m; ";
  return err.str();
}

namespace {
const PositionControllerOptions& Checked(const PositionControllerOptions& o) {
  const std::string err = o.Validate();
  if (!err.empty()) throw std::invalid_argument("PositionControllerOptions: " + err);
  return o;
}
}  // namespace

PositionController::PositionController(const PositionControllerOptions& options)
    : options_(Checked(options)),
      nmpc_(options_.nmpc, options_.model),
      observer_(options_.observer, options_.model),
      agent_filter_(options_.agents) {
  p_ref_.setZero(3, nmpc_.horizon_nodes() + 1);
  v_ref_.setZero(3, nmpc_.horizon_nodes() + 1);
  obstacles_.reserve(16);
}

bool PositionController::SetOdometry(const Odometry& odom) {
  const bool finite = odom.p_WB.allFinite() && odom.v_WB_W.allFinite() &&
                      odom.q_WB.coeffs().allFinite() && odom.q_WB.norm() > 0.5;
  if (!finite || (odometry_ && odom.stamp_ns <= odometry_->stamp_ns)) {
    ++status_.odometry_rejected;
    return false;
  }
  odometry_ = odom;
  odometry_->q_WB.normalize();
  odometry_fused_ = false;
  return true;
}

bool PositionController::SetReference(const PositionReference& ref) {
  bool ok = ref.p_W.allFinite() && ref.v_W.allFinite() && std::isfinite(ref.yaw_rad) &&
            std::isfinite(ref.max_speed_mps) && ref.max_speed_mps >= 0.0;
  for (size_t i = 0; ok && i < ref.trajectory.size(); ++i) {
    const auto& pt = ref.trajectory[i];
    ok = pt.p_W.allFinite() && pt.v_W.allFinite() &&
         (i == 0 || pt.stamp_ns > ref.trajectory[i - 1].stamp_ns);
  }
  if (!ok) {
    ++status_.references_rejected;
    return false;
  }
  reference_ = ref;
  return true;
}

void PositionController::SetAgentStates(const std::vector<AgentObstacle>& agents) {
  for (const auto& a : agents) {
    if (a.id != options_.own_id) pending_agents_.push_back(a);
  }
}

size_t PositionController::SetStaticObstacles(const std::vector<common::Aabb>& boxes) {
  static_boxes_.clear();
  for (const auto& b : boxes) {
    if (b.Valid()) {
      static_boxes_.push_back(b);
    } else {
      ++status_.static_boxes_rejected;
    }
  }
  return static_boxes_.size();
}

void PositionController::BuildStatics(const Eigen::Vector3d& p0_W) {
  statics_.boxes.clear();
  statics_.clearance_m = options_.static_clearance_m;
  statics_.floor_z_m = -std::numeric_limits<double>::infinity();
  if (!options_.enable_static_constraints) return;
  // Floor (the ratchet in the header): down only with the plan, up with the vehicle.
  const double allowed = std::min(options_.ground_z_m + options_.min_height_m,
                                  p_ref_.row(2).minCoeff() - options_.floor_slack_m);
  floor_z_m_ = std::min(allowed, std::max(floor_z_m_, p0_W.z() - options_.floor_slack_m));
  statics_.floor_z_m = floor_z_m_;
  for (size_t i = 0; i < static_boxes_.size(); ++i) {
    if (static_boxes_[i].Distance(p0_W) <= options_.static_range_m) {
      statics_.boxes.push_back({static_cast<uint32_t>(i), static_boxes_[i]});
    }
  }
  std::sort(statics_.boxes.begin(), statics_.boxes.end(),
            [&](const NmpcStaticBox& a, const NmpcStaticBox& b) {
              const double da = a.box.Distance(p0_W), db = b.box.Distance(p0_W);
              return da < db || (da == db && a.id < b.id);
            });
  if (static_cast<int>(statics_.boxes.size()) > options_.max_static_boxes) {
    statics_.boxes.resize(options_.max_static_boxes);
  }
}

double PositionController::HoverThrustN() const {
  const auto& m = options_.model;
  double f_z = 0.0;
  if (options_.enable_disturbance_observer && observer_.initialized()) {
    f_z = observer_.force_mps2().z();
  }
  return m.mass_kg * (m.gravity_mps2 - f_z);
}

AttitudeThrustCommand PositionController::Clamp(AttitudeThrustCommand c) const {
  const double tilt = options_.nmpc.max_tilt_rad;
  if (!std::isfinite(c.roll_rad)) c.roll_rad = 0.0;
  if (!std::isfinite(c.pitch_rad)) c.pitch_rad = 0.0;
  if (!std::isfinite(c.yaw_rate_radps)) c.yaw_rate_radps = 0.0;
  if (!std::isfinite(c.thrust_n)) c.thrust_n = options_.model.mass_kg * options_.model.gravity_mps2;
  c.roll_rad = std::clamp(c.roll_rad, -tilt, tilt);
  c.pitch_rad = std::clamp(c.pitch_rad, -tilt, tilt);
  c.yaw_rate_radps =
      std::clamp(c.yaw_rate_radps, -options_.max_yaw_rate_radps, options_.max_yaw_rate_radps);
  c.thrust_n = std::clamp(c.thrust_n, options_.nmpc.min_thrust_n, options_.nmpc.max_thrust_n);
  return c;
}

double PositionController::OpenLoopDescentTimeS(double height_m) const {
  return options_.odometry_hover_s + options_.descend_speed_mps / options_.descend_accel_mps2 +
         std::max(0.0, height_m) / options_.descend_speed_mps;
}

AttitudeThrustCommand PositionController::Hover(int64_t stamp_ns) const {
  AttitudeThrustCommand c;
  c.stamp_ns = stamp_ns;
  c.thrust_n = HoverThrustN();
  return Clamp(c);
}

void PositionController::BuildReferences(int64_t stamp_ns, const Eigen::Vector3d& p0_W) {
  const PositionReference& ref = *reference_;
  const double v_max = ref.max_speed_mps > 0.0 ? ref.max_speed_mps : options_.max_speed_mps;
  const int N = nmpc_.horizon_nodes();
  const double dt = options_.nmpc.node_dt_s;
  for (int k = 0; k <= N; ++k) {
    const int64_t t_ns = stamp_ns + static_cast<int64_t>(std::llround(k * dt * 1e9));
    Eigen::Vector3d p, v;
    if (!ref.trajectory.empty()) {
      const auto& tr = ref.trajectory;
      if (t_ns <= tr.front().stamp_ns) {
        p = tr.front().p_W;
        v = tr.size() == 1 ? Eigen::Vector3d::Zero() : tr.front().v_W;
      } else if (t_ns >= tr.back().stamp_ns) {
        p = tr.back().p_W;  // hold the end point
        v.setZero();
      } else {
        const auto it = std::upper_bound(
            tr.begin(), tr.end(), t_ns,
            [](int64_t t, const TrajectoryPoint& pt) { return t < pt.stamp_ns; });
        const TrajectoryPoint& b = *it;
        const TrajectoryPoint& a = *(it - 1);
        const double w = static_cast<double>(t_ns - a.stamp_ns) /
                         static_cast<double>(b.stamp_ns - a.stamp_ns);
        p = (1.0 - w) * a.p_W + w * b.p_W;
        v = (1.0 - w) * a.v_W + w * b.v_W;
      }
    } else {
      const double tau = kNsToS * static_cast<double>(t_ns - ref.stamp_ns);
      const double t = std::clamp(tau, 0.0, options_.reference_extrapolation_s);
      p = ref.p_W + t * ref.v_W;
      v = tau < options_.reference_extrapolation_s ? ref.v_W : Eigen::Vector3d::Zero();
      if (v_max > 0.0) {
        // Carrot: a point leaving the current position towards p at v_max, in the frame that
        // moves with the goal's velocity (a moving goal keeps its feed-forward; the limit is
        // on the approach relative to it). A static goal: the plain carrot. Goals closer than
        // v_max * max_speed_direct_s are the NMPC's reference as they are: a carrot starting at
        // the vehicle would cut its approach velocity to zero within a node or two, and that
        // drop is an acceleration reference away from the goal (a steady 0.1-0.2 m lag behind
        // a moving goal, test ClosedLoop.MaxSpeedDoesNotLagAMovingGoal).
        const double t_now = std::clamp(kNsToS * static_cast<double>(stamp_ns - ref.stamp_ns), 0.0,
                                        options_.reference_extrapolation_s);
        const Eigen::Vector3d origin = p0_W + (t - t_now) * v;
        const Eigen::Vector3d to_goal = p - origin;
        // Distances are measured with z stretched by v_max / max_vertical_speed, so that the
        // carrot, moving at v_max in that metric, climbs or sinks at most at the vertical limit.
        const double kz = options_.max_vertical_speed_mps > 0.0
                              ? std::max(1.0, v_max / options_.max_vertical_speed_mps)
                              : 1.0;
        const double reach = v_max * k * dt;
        const double dist =
            Eigen::Vector3d(to_goal.x(), to_goal.y(), kz * to_goal.z()).norm();
        if (dist > reach && dist > v_max * options_.max_speed_direct_s) {
          // The approach velocity tapers over the last v_max * 1 s so that it vanishes where
          // the carrot meets the goal (no velocity kick close to the goal).
          p = origin + to_goal * (reach / dist);
          v += to_goal * (std::min(v_max, dist - reach) / dist);
        }
      }
    }
    p_ref_.col(k) = p;
    v_ref_.col(k) = v;
  }
}

ControlOutput PositionController::Compute(int64_t stamp_ns) {
  ControlOutput out;
  ControllerStatus& st = status_;
  st.solver_ok = false;
  st.qp_iterations = 0;
  st.active_obstacles = 0;
  st.obstacles_hard = false;
  st.cost = 0.0;
  st.min_predicted_distance_m = std::numeric_limits<double>::infinity();
  st.separation_violation_predicted = false;
  st.active_static_boxes = 0;
  st.static_hard = false;
  st.static_constraints = 0;
  st.min_static_margin_m = std::numeric_limits<double>::infinity();
  st.static_violation_predicted = false;
  const auto& model = options_.model;

  // Agents: validate everything that arrived since the last tick against this tick's time.
  for (const auto& a : pending_agents_) agent_filter_.Offer(a, stamp_ns);
  pending_agents_.clear();
  agent_filter_.Valid(stamp_ns, &valid_agents_);
  st.agents_dropped_stale = agent_filter_.counters().stale;
  st.agents_dropped_invalid = agent_filter_.counters().invalid;
  st.agents_dropped_jump = agent_filter_.counters().jump;

  AttitudeThrustCommand cmd;
  cmd.stamp_ns = stamp_ns;
  if (!odometry_ || !reference_) {
    st.mode = ControlMode::kIdle;
    observer_.Reset();  // restarts when flight starts
    floor_z_m_ = -std::numeric_limits<double>::infinity();
    cmd.thrust_n = 0.0;  // not flying yet: nothing to hold
    last_command_ = cmd;
    out.command = cmd;
    out.status = st;
    return out;
  }

  const Odometry& odom = *odometry_;
  const Eigen::Vector3d rpy = EulerZyx(odom.q_WB);
  StateVector x_meas;
  x_meas << odom.p_WB, odom.v_WB_W, rpy[0], rpy[1];
  // Leaving idle: the previous "command" (zero thrust) is no useful input-rate reference.
  if (status_.mode == ControlMode::kIdle) last_command_ = Hover(stamp_ns);
  const InputVector u_last(last_command_.roll_rad, last_command_.pitch_rad,
                           last_command_.thrust_n / model.mass_kg);
  if (!odometry_fused_) {
    if (options_.enable_disturbance_observer) {
      // A thrust command near its maximum is not what the vehicle did (rotors at their limit
      // give the attitude loop priority over the collective): hold the force estimate instead
      // of learning the mismatch.
      const bool saturated = last_command_.thrust_n >= 0.95 * options_.nmpc.max_thrust_n;
      if (saturated) ++status_.observer_frozen_updates;
      observer_.Update(odom.stamp_ns, x_meas, rpy[2], u_last, !saturated);
    }
    odometry_fused_ = true;
  }
  const Eigen::Vector3d f = options_.enable_disturbance_observer && observer_.initialized()
                                ? observer_.force_mps2()
                                : Eigen::Vector3d::Zero();
  st.f_ext_W_n = model.mass_kg * f;

  // Odometry loss escalation.
  const double odom_age_s = kNsToS * static_cast<double>(stamp_ns - odom.stamp_ns);
  if (odom_age_s > options_.odometry_timeout_s) {
    const double lost_s = odom_age_s - options_.odometry_timeout_s;
    st.odometry_lost_s = lost_s;
    st.last_odometry_z_m = odom.p_WB.z();
    cmd = Hover(stamp_ns);
    cmd.thrust_n = std::min(cmd.thrust_n, model.mass_kg * model.gravity_mps2);
    if (lost_s < options_.odometry_hover_s) {
      st.mode = ControlMode::kOdometryLostHover;
    } else if (options_.hand_over_on_odometry_loss) {
      // The FCU has an estimator of its own: stop commanding, its offboard-loss failsafe holds
      // and lands the vehicle on it (better than any open-loop descent from here).
      st.mode = ControlMode::kOdometryLostHandover;
      out.publish = false;
    } else {
      st.mode = ControlMode::kOdometryLostDescend;
      const double t_desc = lost_s - options_.odometry_hover_s;
      if (t_desc < options_.descend_speed_mps / options_.descend_accel_mps2) {
        cmd.thrust_n -= model.mass_kg * options_.descend_accel_mps2;
      } else {
        cmd.thrust_n -= model.mass_kg * model.drag_coefficients_ps.z() * options_.descend_speed_mps;
      }
      cmd = Clamp(cmd);
    }
    nmpc_.Reset();
    solved_before_ = false;
    have_good_ = false;
    last_command_ = cmd;
    out.command = cmd;
    out.status = st;
    return out;
  }

  // Latency compensation: the odometry is at most odometry_timeout_s old.
  StateVector x0 = x_meas;
  if (odom_age_s > 0.0) x0.head<3>() += odom_age_s * x0.segment<3>(3);

  // Obstacles: the closest valid agents within range.
  obstacles_.clear();
  if (options_.enable_avoidance) {
    for (const auto& a : valid_agents_) {
      const double age_s = kNsToS * static_cast<double>(stamp_ns - a.stamp_ns);
      const Eigen::Vector3d p_now = a.p_W + age_s * a.v_W;
      if ((p_now - x0.head<3>()).norm() > options_.avoidance_range_m) continue;
      NmpcObstacle ob;
      ob.id = a.id;
      ob.p_W = a.p_W;
      ob.v_W = a.v_W;
      ob.age_s = age_s;
      ob.distance_m = options_.min_distance_m + options_.safety_margin_m;
      if (Outranks(a.priority, a.id, options_.own_priority, options_.own_id)) {
        ob.distance_m += options_.yield_margin_m;
      }
      obstacles_.push_back(ob);
    }
    std::sort(obstacles_.begin(), obstacles_.end(),
              [&](const NmpcObstacle& a, const NmpcObstacle& b) {
                return (a.p_W + a.age_s * a.v_W - x0.head<3>()).squaredNorm() <
                       (b.p_W + b.age_s * b.v_W - x0.head<3>()).squaredNorm();
              });
    if (static_cast<int>(obstacles_.size()) > options_.max_obstacles) {
      obstacles_.resize(options_.max_obstacles);
    }
  }
  st.active_obstacles = static_cast<int>(obstacles_.size());

  BuildReferences(stamp_ns, x0.head<3>());
  BuildStatics(x0.head<3>());
  st.active_static_boxes = static_cast<int>(statics_.boxes.size());
  const double elapsed_s =
      solved_before_ ? kNsToS * static_cast<double>(stamp_ns - last_solve_stamp_ns_) : 0.0;
  NmpcResult res;
  const bool ok = nmpc_.Solve(x0, rpy[2], f, p_ref_, v_ref_, obstacles_, statics_, u_last,
                              elapsed_s, &res);
  last_solve_stamp_ns_ = stamp_ns;
  solved_before_ = ok;
  const double yaw_rate = options_.yaw_gain_ps * WrapAngle(reference_->yaw_rad - rpy[2]);
  if (ok && res.u0.allFinite()) {
    cmd.roll_rad = res.u0[0];
    cmd.pitch_rad = res.u0[1];
    cmd.thrust_n = res.u0[2] * model.mass_kg;
    cmd.yaw_rate_radps = yaw_rate;
    cmd = Clamp(cmd);
    st.mode = ControlMode::kNominal;
    st.solver_ok = true;
    st.qp_iterations = res.qp_iterations;
    st.obstacles_hard = res.hard_constraints;
    st.cost = res.cost;
    st.min_predicted_distance_m = res.min_distance_m;
    st.separation_violation_predicted = res.min_distance_m < options_.min_distance_m;
    st.static_hard = res.static_hard;
    st.static_constraints = res.static_constraints;
    st.min_static_margin_m = res.min_static_margin_m;
    st.static_violation_predicted = res.min_static_margin_m < -1e-3;
    last_good_ = cmd;
    last_good_stamp_ns_ = stamp_ns;
    have_good_ = true;
  } else {
    ++st.solver_failures;
    const double since_good_s = kNsToS * static_cast<double>(stamp_ns - last_good_stamp_ns_);
    if (have_good_ && since_good_s <= options_.hold_last_command_s) {
      cmd = last_good_;
      cmd.stamp_ns = stamp_ns;
      st.mode = ControlMode::kHoldLastCommand;
    } else {
      cmd = Hover(stamp_ns);
      st.mode = ControlMode::kHoverFallback;
    }
  }
  last_command_ = cmd;
  out.command = cmd;
  out.status = st;
  return out;
}

}  // namespace magpie::control
