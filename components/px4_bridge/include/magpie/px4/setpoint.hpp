// magpie's AttitudeThrustCommand (ENU/FLU: roll, pitch, yaw rate, thrust in newtons) <-> PX4's
// VehicleAttitudeSetpoint (NED/FRD: q_d, yaw_sp_move_rate, normalised thrust_body).
//
// Thrust. PX4's multicopter attitude setpoint carries a normalised collective thrust,
// thrust_body = [0, 0, -t] with t in [0, 1] (negative z: up in FRD). PX4 maps t to the motors
// through its thrust curve (THR_MDL_FAC) so that, once tuned, thrust force is proportional to t;
// its hover thrust MPC_THR_HOVER is the t that holds the vehicle's weight. So the mapping is
// linear through the origin, fixed by one pair: t = hover_thrust * T / hover_thrust_n, where
// hover_thrust_n is the collective thrust that t = hover_thrust produces (the weight m g of
// the vehicle for which MPC_THR_HOVER was identified). Payload changes need no re-tuning (the
// position controller's thrust in newtons already includes it). t is clamped to [0, 1].
//
// Yaw. AttitudeThrustCommand commands a yaw rate; PX4's attitude setpoint needs an absolute yaw
// (q_d) with the rate as feed-forward (yaw_sp_move_rate; PX4 adds it to the yaw-rate setpoint of
// its attitude P loop, MC_YAW_P). The yaw of q_d is the FCU's own current yaw (its
// VehicleOdometry, propagated by the commanded rate over the sample's age, YawReference): PX4's
// yaw error is then ~0 and the vehicle turns at the commanded rate, as the direct interface
// does. A yaw reference integrated on the companion's side was tried first: with PX4's P loop
// on it, it adds an integrator to the stack's own yaw loop, and the first mission through the
// PX4 interface oscillated in yaw until the vehicle hit the ground.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace magpie::px4 {

struct ThrustMapping {
  double hover_thrust = 0.5;       // normalised thrust that hovers (PX4 MPC_THR_HOVER), [0.05, 0.95]
  double hover_thrust_n = 35.304;  // the collective thrust it produces [N], (0, 1000]: m g (3.6 kg)
  std::string Validate() const;    // empty when valid
  double Normalise(double thrust_n) const;       // N -> [0, 1]
  double Newtons(double normalised) const;       // [0, 1] -> N (clamped)
};

// magpie's command, ENU/FLU (AttitudeThrustCommand).
struct AttitudeThrust {
  double roll_rad = 0.0;        // ZYX Euler roll of FLU in ENU
  double pitch_rad = 0.0;       // ZYX Euler pitch (positive: thrust towards +x, forward)
  double yaw_rate_radps = 0.0;  // about world up
  double thrust_n = 0.0;        // collective along body +z [N]
};
// Finite, thrust >= 0, |roll|, |pitch| < pi/2.
bool IsValid(const AttitudeThrust& c);

// PX4's VehicleAttitudeSetpoint fields, NED/FRD.
struct AttitudeSetpoint {
  float roll_body = 0, pitch_body = 0, yaw_body = 0;  // rad, ZYX Euler of q_d
  float yaw_sp_move_rate = 0;                         // rad/s about down
  std::array<float, 4> q_d{1, 0, 0, 0};               // FRD -> NED (w, x, y, z)
  std::array<float, 3> thrust_body{0, 0, 0};          // normalised, FRD
};

// Our command with the yaw reference (ENU) -> PX4 setpoint.
AttitudeSetpoint ToAttitudeSetpoint(const AttitudeThrust& c, double yaw_ref_enu_rad,
                                    const ThrustMapping& mapping);

// PX4 setpoint -> roll/pitch (ENU ZYX Euler of q_d), yaw of q_d (ENU), yaw-rate feed-forward
// (about up) and thrust in newtons through `mapping` (the FCU's own: t * hover_thrust_n /
// hover_thrust). valid false (and nothing else meaningful) for a non-finite or non-unit q_d,
// non-finite thrust, or thrust_body[2] > 0 (downward thrust).
struct DecodedSetpoint {
  bool valid = false;
  double roll_rad = 0.0, pitch_rad = 0.0, yaw_rad = 0.0;  // ENU/FLU
  double yaw_rate_ff_radps = 0.0;                          // about up
  double thrust_n = 0.0;
  double thrust_normalised = 0.0;
};
DecodedSetpoint FromAttitudeSetpoint(const AttitudeSetpoint& s, const ThrustMapping& mapping);

// The yaw of q_d (ENU, wrapped): the FCU's yaw measured age_s ago, propagated at the commanded
// rate (age clamped to [0, max_age_s]: a stale measurement is not extrapolated further).
double YawReference(double measured_yaw_enu_rad, double age_s, double yaw_rate_radps,
                    double max_age_s = 0.1);

}  // namespace magpie::px4
