// Object servoing geometry (paper Sec. "Object Servoing Pipeline", Fig. "servoing").
//
// Targets are expressed for the gripper G (p_BG in the body frame) over the tracked object O:
//  - Cone: the gripper stays inside an upward cone above the object with apex h_min above it and
//    half-angle theta, i.e. with dxy = |p_WG.xy - p_WO.xy|
//        z_G >= z_O + h_min + dxy / tan(theta)                       (keeps O in the FOV)
//    The approach reference is the (predicted) object xy at height
//        z_G_ref = z_O + max(h_ball, h_min + dxy / tan(theta)),  capped at max_z_W,
//    so the MAV descends as it centres.
//  - Ball: centred when |p_WG - (p_WO + h_ball e_z)| <= r_ball.
//  - Descent: magnet on, z_G_ref ramps down at descent_speed towards z_O - push_depth, paused
//    while the gripper is off-centre: dxy > r_contact + (z_G - z_O) tan(theta_descent), a funnel
//    that narrows to r_contact at the object so the magnet cannot come down beside it.
//  - Lead: the object is predicted from its stamp to t_now + latency + t_go. While approaching,
//    t_go is the intercept time for a MAV flying at s = max(v_approach, 1.1 |v_O|) towards the
//    moving object, |d + v_O t| = s t with d = p_O - p_G (horizontal), capped at max_lead; it goes
//    to 0 as the gripper centres. In the descent t_go = 0;
//    the object's velocity is passed as feed-forward.
//  - Turns: the object is predicted at constant speed and turn rate (CTRV, the track's
//    turn_rate_radps), not in a straight line: at 5 km/h a 0.3 rad/s turn is 0.4 m/s^2 of
//    centripetal acceleration that a straight-line reference lags by 0.15-0.4 m. Near the
//    object (within trajectory_radius_m) and in the descent the reference carries that
//    prediction as a trajectory over trajectory_horizon_s, so the controller anticipates the turn.
#pragma once

#include <string>

#include "magpie/mission/types.hpp"

namespace magpie::mission {

struct ServoOptions {
  Eigen::Vector3d p_BG = Eigen::Vector3d(0.0, 0.0, -0.35);  // gripper contact point in body FLU, m
  double cone_half_angle_rad = 0.35;  // theta, (0, 1.5] rad; keep it below half the camera's
                                      // narrower FOV, or the cone does not keep O in view
  double cone_apex_height_m = 0.5;    // h_min, apex above the object, [0, 20] m
  double ball_height_m = 1.5;         // h_ball, ball centre above the object, [0.2, 20] m
  double ball_radius_m = 0.2;         // r_ball, (0, 5] m
  double centered_dwell_s = 0.5;      // time inside the ball before the descent, [0, 10] s
  double descent_speed_mps = 0.4;     // (0, 3] m/s
  double descent_cone_half_angle_rad = 0.3;  // theta_descent, (0, 1.5] rad
  double push_depth_m = 0.1;          // descend this far below the object's top, [0, 1] m
  double contact_radius_m = 0.07;     // horizontal offset allowed at contact height (the magnet
                                      // must land on the disc), (0, 1] m
  double remagnetize_period_s = 1.0;  // re-pulse the EPM this often while descending, (0, 10] s
  double latency_s = 0.0;             // extra lead beyond the track's age (which is always
                                      // compensated): controller/actuation lag, [0, 2] s
  double approach_speed_mps = 2.0;    // v_approach for the intercept time-to-go, (0, 10] m/s
  double max_lead_s = 3.0;            // [0, 10] s
  double max_reference_step_m = 4.0;  // horizontal reference kept within this of the gripper,
                                      // (0, 100] m
  // Approach speed limit sent with the reference (PositionReference.max_speed): without it a
  // switch from the sweep altitude to the ball height is a 6 m step the NMPC dives into at
  // 4 m/s and cannot stop near the ground while also turning, (0, 15] m/s. Above the fastest
  // object to intercept.
  double approach_max_speed_mps = 2.5;
  // CTRV trajectory sent with the reference when the gripper is within trajectory_radius_m
  // (horizontal) of the aim point, and always in the descent; trajectory_horizon_s >= the
  // controller's horizon plus the reference period, points every trajectory_dt_s.
  double trajectory_radius_m = 1.0;     // [0, 100] m; 0 = never (p + v t only)
  double trajectory_horizon_s = 2.3;    // (0, 10] s
  double trajectory_dt_s = 0.1;         // (0, 1] s, at most 100 points
  double max_prediction_turn_s = 2.0;   // the turn is predicted this far, straight after, [0, 10] s

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// Gripper position in the world for a body position and yaw (roll/pitch ignored: near hover).
Eigen::Vector3d GripperPosition(const ServoOptions& o, const Eigen::Vector3d& p_WB, double yaw_rad);
// Body position that puts the gripper at p_WG.
Eigen::Vector3d BodyForGripper(const ServoOptions& o, const Eigen::Vector3d& p_WG, double yaw_rad);

// The object's position predicted `lead_s` after now (from its stamped estimate; z kept), at
// constant speed and turn rate (track.turn_rate_radps) for up to max_turn_s after the stamp,
// then straight on. *v_W (optional) gets the predicted velocity.
Eigen::Vector3d PredictObject(const TrackedObject& track, int64_t now_ns, double lead_s,
                              double max_turn_s = 2.0, Eigen::Vector3d* v_W = nullptr);

// Minimum gripper height above the object inside the cone at horizontal offset dxy, m.
double ConeMinHeight(const ServoOptions& o, double dxy_m);
bool InCone(const ServoOptions& o, const Eigen::Vector3d& p_WG, const Eigen::Vector3d& p_WO);
bool InBall(const ServoOptions& o, const Eigen::Vector3d& p_WG, const Eigen::Vector3d& p_WO);

// Approach/centring reference (body) for the track; max_z_W caps the gripper height (the sweep
// altitude). yaw_rad is held.
PositionReference ServoApproachReference(const ServoOptions& o, const VehicleState& vehicle,
                                         const TrackedObject& track, int64_t now_ns,
                                         double max_z_W, double yaw_rad);

// Descent reference. *z_ref_G (in/out) is the gripper height reference, lowered by
// descent_speed * dt_s per call unless the descent is paused (gripper off-centre, *paused set) and
// never below z_O - push_depth.
PositionReference ServoDescentReference(const ServoOptions& o, const VehicleState& vehicle,
                                        const TrackedObject& track, int64_t now_ns, double dt_s,
                                        double yaw_rad, double* z_ref_G, bool* paused);

}  // namespace magpie::mission
