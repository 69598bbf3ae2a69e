#include "magpie/mission/servoing.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::mission {
namespace {

Eigen::Vector3d RotateYaw(const Eigen::Vector3d& v, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Eigen::Vector3d(c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z());
}

// Appends the object's predicted path over trajectory_horizon_s (every trajectory_dt_s, CTRV) to
// ref as a body reference with the gripper over the object; gripper_z(tau) gives the gripper
// height and vertical velocity (z, v_z) at tau after now.
template <class GripperZ>
void AppendObjectPath(const ServoOptions& o, const TrackedObject& track, int64_t now_ns,
                      double lead_s, double yaw_rad, GripperZ gripper_z, PositionReference* ref) {
  const int n = static_cast<int>(std::floor(o.trajectory_horizon_s / o.trajectory_dt_s + 1e-9));
  for (int i = 0; i <= n; ++i) {
    ReferencePoint pt;
    pt.t_s = i * o.trajectory_dt_s;
    const Eigen::Vector3d future_O =
        PredictObject(track, now_ns + static_cast<int64_t>(std::llround(pt.t_s * 1e9)), lead_s,
                      o.max_prediction_turn_s, &pt.v_W);
    const Eigen::Vector2d z = gripper_z(pt.t_s);
    pt.v_W.z() = z.y();
    pt.p_W = BodyForGripper(o, Eigen::Vector3d(future_O.x(), future_O.y(), z.x()), yaw_rad);
    ref->trajectory.push_back(pt);
  }
}

}  // namespace

std::string ServoOptions::Validate() const {
  std::ostringstream err;
  auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
  if (!p_BG.allFinite() || p_BG.norm() > 5.0) {
    err << "p_BG = [" << p_BG.transpose() << "], expected finite, |p_BG| <= 5 m";
  } else if (!(cone_half_angle_rad > 0.0 && cone_half_angle_rad <= 1.5)) {
    err << "cone_half_angle_rad = " << cone_half_angle_rad << ", expected (0, 1.5] rad";
  } else if (!in(cone_apex_height_m, 0.0, 20.0)) {
    err << "cone_apex_height_m = " << cone_apex_height_m << ", expected [0, 20] m";
  } else if (!in(ball_height_m, 0.2, 20.0)) {
    err << "ball_height_m = " << ball_height_m << ", expected [0.2, 20] m";
  } else if (!(ball_radius_m > 0.0 && ball_radius_m <= 5.0)) {
    err << "ball_radius_m = " << ball_radius_m << ", expected (0, 5] m";
  } else if (!in(centered_dwell_s, 0.0, 10.0)) {
    err << "centered_dwell_s = " << centered_dwell_s << ", expected [0, 10] s";
  } else if (!(descent_speed_mps > 0.0 && descent_speed_mps <= 3.0)) {
    err << "descent_speed_mps = " << descent_speed_mps << ", expected (0, 3] m/s";
  } else if (!(descent_cone_half_angle_rad > 0.0 && descent_cone_half_angle_rad <= 1.5)) {
    err << "descent_cone_half_angle_rad = " << descent_cone_half_angle_rad
        << ", expected (0, 1.5] rad";
  } else if (!in(push_depth_m, 0.0, 1.0)) {
    err << "push_depth_m = " << push_depth_m << ", expected [0, 1] m";
  } else if (!(contact_radius_m > 0.0 && contact_radius_m <= 1.0)) {
    err << "contact_radius_m = " << contact_radius_m << ", expected (0, 1] m";
  } else if (!(remagnetize_period_s > 0.0 && remagnetize_period_s <= 10.0)) {
    err << "remagnetize_period_s = " << remagnetize_period_s << ", expected (0, 10] s";
  } else if (!in(latency_s, 0.0, 2.0)) {
    err << "latency_s = " << latency_s << ", expected [0, 2] s";
  } else if (!(approach_speed_mps > 0.0 && approach_speed_mps <= 10.0)) {
    err << "approach_speed_mps = " << approach_speed_mps << ", expected (0, 10] m/s";
  } else if (!in(max_lead_s, 0.0, 10.0)) {
    err << "max_lead_s = " << max_lead_s << ", expected [0, 10] s";
  } else if (!(max_reference_step_m > 0.0 && max_reference_step_m <= 100.0)) {
    err << "max_reference_step_m = " << max_reference_step_m << ", expected (0, 100] m";
  } else if (!(approach_max_speed_mps > 0.0 && approach_max_speed_mps <= 15.0)) {
    err << "approach_max_speed_mps = " << approach_max_speed_mps << ", expected (0, 15] m/s";
  } else if (!(trajectory_radius_m >= 0.0 && trajectory_radius_m <= 100.0)) {
    err << "trajectory_radius_m = " << trajectory_radius_m << ", expected [0, 100] m";
  } else if (!(trajectory_horizon_s > 0.0 && trajectory_horizon_s <= 10.0)) {
    err << "trajectory_horizon_s = " << trajectory_horizon_s << ", expected (0, 10] s";
  } else if (!(trajectory_dt_s > 0.0 && trajectory_dt_s <= 1.0) ||
             trajectory_horizon_s / trajectory_dt_s > 99.0) {
    err << "trajectory_dt_s = " << trajectory_dt_s
        << ", expected (0, 1] s and at most 100 points over trajectory_horizon_s";
  } else if (!(max_prediction_turn_s >= 0.0 && max_prediction_turn_s <= 10.0)) {
    err << "max_prediction_turn_s = " << max_prediction_turn_s << ", expected [0, 10] s";
  }
  return err.str();
}

Eigen::Vector3d GripperPosition(const ServoOptions& o, const Eigen::Vector3d& p_WB,
                                double yaw_rad) {
  return p_WB + RotateYaw(o.p_BG, yaw_rad);
}

Eigen::Vector3d BodyForGripper(const ServoOptions& o, const Eigen::Vector3d& p_WG,
                               double yaw_rad) {
  return p_WG - RotateYaw(o.p_BG, yaw_rad);
}

Eigen::Vector3d PredictObject(const TrackedObject& track, int64_t now_ns, double lead_s,
                              double max_turn_s, Eigen::Vector3d* v_W) {
  const double dt = 1e-9 * static_cast<double>(now_ns - track.stamp_ns) + lead_s;
  const Eigen::Vector2d v0 = track.v_WO_W.head<2>();
  const double w = std::isfinite(track.turn_rate_radps) ? track.turn_rate_radps : 0.0;
  Eigen::Vector3d p = track.p_WO;
  Eigen::Vector2d v = v0;
  const double t_turn = std::clamp(dt, 0.0, std::max(0.0, max_turn_s));
  if (std::abs(w) * t_turn > 1e-6) {
    // Constant turn rate: v(t) = R(w t) v0, p(t) = p0 + (1/w) [[sin, cos - 1], [1 - cos, sin]] v0.
    const double a = w * t_turn, c = std::cos(a), sn = std::sin(a);
    p.x() += (sn * v0.x() - (1.0 - c) * v0.y()) / w;
    p.y() += ((1.0 - c) * v0.x() + sn * v0.y()) / w;
    v = Eigen::Vector2d(c * v0.x() - sn * v0.y(), sn * v0.x() + c * v0.y());
    p.head<2>() += (dt - t_turn) * v;  // straight on after max_turn_s (and for dt < 0)
  } else {
    p.head<2>() += dt * v0;
  }
  if (v_W != nullptr) *v_W = Eigen::Vector3d(v.x(), v.y(), 0.0);
  return p;
}

double ConeMinHeight(const ServoOptions& o, double dxy_m) {
  return o.cone_apex_height_m + dxy_m / std::tan(o.cone_half_angle_rad);
}

bool InCone(const ServoOptions& o, const Eigen::Vector3d& p_WG, const Eigen::Vector3d& p_WO) {
  const double dxy = (p_WG.head<2>() - p_WO.head<2>()).norm();
  return p_WG.z() - p_WO.z() >= ConeMinHeight(o, dxy) - 1e-9;
}

bool InBall(const ServoOptions& o, const Eigen::Vector3d& p_WG, const Eigen::Vector3d& p_WO) {
  const Eigen::Vector3d centre = p_WO + Eigen::Vector3d(0.0, 0.0, o.ball_height_m);
  return (p_WG - centre).norm() <= o.ball_radius_m;
}

PositionReference ServoApproachReference(const ServoOptions& o, const VehicleState& vehicle,
                                         const TrackedObject& track, int64_t now_ns,
                                         double max_z_W, double yaw_rad) {
  const Eigen::Vector3d p_WG = GripperPosition(o, vehicle.p_WB, vehicle.yaw_rad);
  const Eigen::Vector3d now_O = PredictObject(track, now_ns, o.latency_s);
  const double dxy = (p_WG.head<2>() - now_O.head<2>()).norm();
  // Intercept: aim where the object will be when we get there, flying at approach speed s:
  // |d + v t| = s t with d = p_O - p_G (horizontal). With s > |v| the one positive root is
  // t = (b + sqrt(b^2 - 4 a c)) / (-2 a), a = v.v - s^2 < 0, b = 2 d.v, c = d.d. It shrinks to 0
  // as the gripper centres, and is small when the object is coming towards the gripper, so the
  // lead cannot push the MAV ahead of the object.
  const Eigen::Vector2d d = now_O.head<2>() - p_WG.head<2>();
  const Eigen::Vector2d v = track.v_WO_W.head<2>();
  const double s = std::max(o.approach_speed_mps, 1.1 * v.norm());
  const double a = v.squaredNorm() - s * s;
  const double b = 2.0 * d.dot(v);
  const double c = d.squaredNorm();
  const double t_go =
      std::clamp((b + std::sqrt(std::max(0.0, b * b - 4.0 * a * c))) / (-2.0 * a), 0.0,
                 o.max_lead_s);
  Eigen::Vector3d v_aim;
  const Eigen::Vector3d aim_O =
      PredictObject(track, now_ns, o.latency_s + t_go, o.max_prediction_turn_s, &v_aim);
  Eigen::Vector3d target_G = aim_O;
  const double height = std::max(o.ball_height_m, ConeMinHeight(o, dxy));
  target_G.z() = std::min(now_O.z() + height, max_z_W);
  Eigen::Vector2d step = target_G.head<2>() - p_WG.head<2>();
  if (step.norm() > o.max_reference_step_m) {
    target_G.head<2>() = p_WG.head<2>() + step.normalized() * o.max_reference_step_m;
  }
  PositionReference ref;
  ref.valid = true;
  ref.stamp_ns = now_ns;
  ref.p_W = BodyForGripper(o, target_G, yaw_rad);
  ref.v_W = v_aim;
  ref.yaw_rad = yaw_rad;
  ref.max_speed_mps = o.approach_max_speed_mps;
  // Close to the aim (3D: far above it the speed-limited approach must stay in charge) the turn
  // is anticipated with a trajectory at the current height.
  if (o.trajectory_radius_m > 0.0 && (target_G - p_WG).norm() <= o.trajectory_radius_m &&
      step.norm() <= o.max_reference_step_m) {
    AppendObjectPath(o, track, now_ns, o.latency_s + t_go, yaw_rad,
                     [&](double) { return Eigen::Vector2d(target_G.z(), 0.0); }, &ref);
  }
  return ref;
}

PositionReference ServoDescentReference(const ServoOptions& o, const VehicleState& vehicle,
                                        const TrackedObject& track, int64_t now_ns, double dt_s,
                                        double yaw_rad, double* z_ref_G, bool* paused) {
  const Eigen::Vector3d p_WG = GripperPosition(o, vehicle.p_WB, vehicle.yaw_rad);
  Eigen::Vector3d v_aim;
  const Eigen::Vector3d aim_O =
      PredictObject(track, now_ns, o.latency_s, o.max_prediction_turn_s, &v_aim);
  const double dxy = (p_WG.head<2>() - aim_O.head<2>()).norm();
  const double allowed = o.contact_radius_m + std::max(0.0, p_WG.z() - aim_O.z()) *
                                                  std::tan(o.descent_cone_half_angle_rad);
  const bool off_centre = dxy > allowed;
  const double bottom = aim_O.z() - o.push_depth_m;
  bool descending = false;
  if (!off_centre && *z_ref_G > bottom) {
    *z_ref_G = std::max(bottom, *z_ref_G - o.descent_speed_mps * std::max(0.0, dt_s));
    descending = *z_ref_G > bottom;
  }
  if (paused) *paused = off_centre;
  PositionReference ref;
  ref.valid = true;
  ref.stamp_ns = now_ns;
  const Eigen::Vector3d target_G(aim_O.x(), aim_O.y(), *z_ref_G);
  ref.p_W = BodyForGripper(o, target_G, yaw_rad);
  ref.v_W = Eigen::Vector3d(v_aim.x(), v_aim.y(), descending ? -o.descent_speed_mps : 0.0);
  ref.yaw_rad = yaw_rad;
  // The object's predicted path (its turn included) with the descent continuing down to the
  // bottom; a paused descent holds its height.
  if (o.trajectory_radius_m > 0.0) {
    const double z0 = *z_ref_G;
    AppendObjectPath(o, track, now_ns, o.latency_s, yaw_rad,
                     [&](double tau) {
                       if (!descending) return Eigen::Vector2d(z0, 0.0);
                       const double z = std::max(bottom, z0 - o.descent_speed_mps * tau);
                       return Eigen::Vector2d(z, z > bottom ? -o.descent_speed_mps : 0.0);
                     },
                     &ref);
  }
  return ref;
}

}  // namespace magpie::mission
