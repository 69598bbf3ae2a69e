// Rigid-body hexacopter with the flight controller's inner attitude loop.
//
// Frames: world W is ENU [m], body B is FLU with its origin at the centre of mass. q_WB rotates
// body vectors into the world; w_B is the body angular rate in B [rad/s].
//
// Command (what a flight controller takes, as in ETH's mav_control_rw / PX4 attitude setpoints):
//   roll_rad, pitch_rad: ZYX Euler angles of B in W (q_WB = Rz(yaw) * Ry(pitch) * Rx(roll)).
//     Positive pitch tilts the thrust towards +x (accelerates forward), positive roll tilts it
//     towards -y (accelerates to the right, i.e. -y in FLU).
//   yaw_rate_radps: rate of the yaw angle, about the world z axis.
//   thrust_n: collective thrust along body +z [N].
//
// The flight-controller model ("FCU") is what a real autopilot runs: the roll/pitch command
// passes through a first-order reference model (time constant roll_pitch_tau_s, steady-state
// gain roll_pitch_gain) and the yaw rate through one with yaw_rate_tau_s; a stiff geometric
// attitude controller (Lee et al. 2010, with the reference's rate and acceleration as feed
// forward) tracks that reference on the real rigid-body rotational dynamics. The wrench is
// allocated to six rotors, each saturated in [rotor_min_thrust_n, rotor_max_thrust_n], so large
// demands saturate exactly as motors do. The closed loop from command to attitude is then
// first order with tau = roll_pitch_tau_s until the motors saturate.
//
// Integration is RK4 with the command held over the step; call Step() at >= 200 Hz.
// Ground: flat at z = 0. Touching down stops the vertical motion; horizontal motion slides out
// under friction (ground_friction_coeff) and a tilted vehicle tips level on its gear at
// ground_settle_rate_radps, so the IMU sees finite accelerations and rates. Resting, the gear
// holds the body at z = contact_height_m (no sinking); the vehicle lifts off when thrust exceeds
// weight. Mixer priorities as in PX4: roll/pitch, then thrust, then yaw (yaw_thrust_share).
// Crash: tilt above crash_tilt_rad, touchdown faster than crash_impact_speed_mps or with tilt
// above crash_landing_tilt_rad, or Crash() called by the world (obstacle/vehicle contact).
// A crashed vehicle has its motors off, falls and stays where it lands.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::sim {

constexpr double kGravity = 9.80665;  // [m/s^2]
constexpr int kNumRotors = 6;

struct MulticopterParams {
  double mass_kg = 3.6;  // vehicle without payload, (0, 50]
  // Principal moments of inertia about body x, y, z [kg m^2], each > 0.
  Eigen::Vector3d inertia_kgm2{0.0347, 0.0458, 0.0977};
  // Linear aerodynamic drag on the air-relative velocity in body axes [N/(m/s)], each >= 0.
  double drag_coeff_x = 0.35;
  double drag_coeff_y = 0.35;
  double drag_coeff_z = 0.60;
  // Flight-controller reference model.
  double roll_pitch_tau_s = 0.26;   // first-order time constant of roll/pitch, [0.02, 2]
  double roll_pitch_gain = 1.0;     // steady-state gain of roll/pitch, [0.5, 1.5]
  double yaw_rate_tau_s = 0.10;     // first-order time constant of yaw rate, [0.01, 2]
  double max_tilt_cmd_rad = 0.6;    // roll/pitch command clamp, (0, 1.2]
  double max_yaw_rate_radps = 1.5;  // yaw rate command clamp, > 0
  // The yaw reference the rate commands integrate stays within this of the vehicle's yaw [rad],
  // (0, pi]: a rate controller's integrator anti-windup. While the mixer starves yaw (roll and
  // pitch first), an unbounded reference runs ahead and the yaw loop around it oscillates with
  // growing amplitude (a crash in ten_agents_small.yaml before this limit).
  double yaw_reference_limit_rad = 0.3;
  // Attitude controller: natural frequency [rad/s] and damping of the error dynamics.
  double attitude_natural_freq_radps = 25.0;  // [5, 100]
  double attitude_damping = 0.9;              // [0.3, 2]
  // Collective thrust command clamp [N]: min >= 0, max <= 6 * rotor_max_thrust_n.
  double min_thrust_n = 0.0;
  double max_thrust_n = 66.0;
  // Rotors: six in a hexagon, rotor k at azimuth 30 + 60 k degrees from body x, alternating
  // spin: rotor k adds a yaw torque (-1)^k * rotor_moment_coeff_m * f_k about body z.
  double arm_length_m = 0.30;           // centre to rotor axis, > 0
  double rotor_max_thrust_n = 12.0;     // per rotor, > 0
  double rotor_min_thrust_n = 0.0;      // per rotor, [0, rotor_max_thrust_n)
  double rotor_moment_coeff_m = 0.016;  // yaw reaction torque per newton of thrust [m], > 0
  // Mixer priorities: roll/pitch torque, then collective thrust, then yaw torque; yaw may move
  // the collective by at most this fraction of the commanded thrust, [0, 1].
  double yaw_thrust_share = 0.15;
  // Power model (momentum theory): P = sum f^1.5 / (FM sqrt(2 rho A)) / eta_motor.
  double rotor_diameter_m = 0.28;  // > 0
  double figure_of_merit = 0.6;    // (0, 1]
  double motor_efficiency = 0.8;   // (0, 1]
  double air_density_kgpm3 = 1.2;  // > 0
  // Geometry for contact.
  double contact_height_m = 0.20;    // CoM height above the feet when resting, >= 0
  double collision_radius_m = 0.50;  // sphere enclosing the props, > 0
  // On the ground a tilted vehicle tips level on its gear at this rate (a finite body rate the
  // gyro sees, not an instant snap) [rad/s], (0, 100].
  double ground_settle_rate_radps = 2.0;
  // Touching down with horizontal speed, the gear slides to a stop under Coulomb friction
  // (deceleration coeff * g) instead of stopping dead, [0, 2].
  double ground_friction_coeff = 0.6;
  // Crash limits.
  double crash_tilt_rad = 1.2;                      // tilt of body z from world z, (0, pi]
  double crash_impact_speed_mps = 2.5;              // vertical touchdown speed, > 0
  double crash_landing_tilt_rad = 0.5;              // tilt at touchdown, > 0
  double crash_landing_horizontal_speed_mps = 3.0;  // horizontal touchdown speed, > 0

  // Empty if valid, else "field = value, expected ..." for the first bad field.
  std::string Validate() const;
  // Calls v(name, field) for every field (scenario overrides, docs).
  template <class V>
  void VisitFields(V&& v) {
    v("mass_kg", mass_kg);
    v("inertia_kgm2", inertia_kgm2);
    v("drag_coeff_x", drag_coeff_x);
    v("drag_coeff_y", drag_coeff_y);
    v("drag_coeff_z", drag_coeff_z);
    v("roll_pitch_tau_s", roll_pitch_tau_s);
    v("roll_pitch_gain", roll_pitch_gain);
    v("yaw_rate_tau_s", yaw_rate_tau_s);
    v("max_tilt_cmd_rad", max_tilt_cmd_rad);
    v("max_yaw_rate_radps", max_yaw_rate_radps);
    v("yaw_reference_limit_rad", yaw_reference_limit_rad);
    v("attitude_natural_freq_radps", attitude_natural_freq_radps);
    v("attitude_damping", attitude_damping);
    v("min_thrust_n", min_thrust_n);
    v("max_thrust_n", max_thrust_n);
    v("arm_length_m", arm_length_m);
    v("rotor_max_thrust_n", rotor_max_thrust_n);
    v("rotor_min_thrust_n", rotor_min_thrust_n);
    v("rotor_moment_coeff_m", rotor_moment_coeff_m);
    v("yaw_thrust_share", yaw_thrust_share);
    v("rotor_diameter_m", rotor_diameter_m);
    v("figure_of_merit", figure_of_merit);
    v("motor_efficiency", motor_efficiency);
    v("air_density_kgpm3", air_density_kgpm3);
    v("contact_height_m", contact_height_m);
    v("collision_radius_m", collision_radius_m);
    v("ground_settle_rate_radps", ground_settle_rate_radps);
    v("ground_friction_coeff", ground_friction_coeff);
    v("crash_tilt_rad", crash_tilt_rad);
    v("crash_impact_speed_mps", crash_impact_speed_mps);
    v("crash_landing_tilt_rad", crash_landing_tilt_rad);
    v("crash_landing_horizontal_speed_mps", crash_landing_horizontal_speed_mps);
  }
};

struct MulticopterState {
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();    // CoM position in W [m]
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();  // CoM velocity in W [m/s]
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();  // body rate in B [rad/s]
  bool on_ground = false;
  bool crashed = false;
};

struct AttitudeThrustInput {
  double roll_rad = 0.0;        // ZYX Euler roll of B in W; + tilts thrust towards -y
  double pitch_rad = 0.0;       // ZYX Euler pitch; + tilts thrust towards +x
  double yaw_rate_radps = 0.0;  // about world z, + counter-clockwise seen from above
  double thrust_n = 0.0;        // collective, along body +z [N]
};

// ZYX Euler angles [roll, pitch, yaw] of a rotation, and back.
Eigen::Vector3d RollPitchYawOf(const Eigen::Quaterniond& q_WB);
Eigen::Quaterniond QuaternionFromRollPitchYaw(double roll_rad, double pitch_rad, double yaw_rad);
// Angle between body z and world z [rad].
double TiltOf(const Eigen::Quaterniond& q_WB);

class Multicopter {
public:
  // `params` must be valid (Validate() empty); an invalid set is replaced by the defaults and
  // params_valid() returns false. If `initial` is at or below contact height it rests on ground.
  Multicopter(const MulticopterParams& params, const MulticopterState& initial);

  // Advances by dt_s (0, 0.02] holding the input. Non-finite inputs are rejected (the previous
  // valid input is held) and counted in rejected_inputs(). wind_W_mps: air velocity in W.
  // payload_mass_kg >= 0 is carried at the CoM (inertia unchanged).
  void Step(double dt_s, const AttitudeThrustInput& input, const Eigen::Vector3d& wind_W_mps,
            double payload_mass_kg);

  const MulticopterState& state() const { return state_; }
  const MulticopterParams& params() const { return params_; }
  bool params_valid() const { return params_valid_; }

  // What an ideal accelerometer at the CoM reads: (a - g) in B [m/s^2], at the current state.
  const Eigen::Vector3d& specific_force_B() const { return specific_force_B_; }
  // CoM acceleration in W at the end of the last step [m/s^2].
  const Eigen::Vector3d& acceleration_W() const { return acceleration_W_; }
  // Rotor thrusts after saturation [N] and their electrical power [W] at the last step.
  const std::array<double, kNumRotors>& rotor_thrusts_n() const { return rotor_thrusts_n_; }
  double electrical_power_w() const;
  double total_thrust_n() const;
  // True if the last step saturated any rotor.
  bool saturated() const { return saturated_; }

  // Reference attitude of the FCU model (roll, pitch, yaw) [rad]; for tests and plots.
  Eigen::Vector3d reference_rpy() const { return {ref_roll_, ref_pitch_, ref_yaw_}; }

  // Marks the vehicle crashed (motors off). `reason` is kept for reports.
  void Crash(const std::string& reason);
  const std::string& crash_reason() const { return crash_reason_; }
  // Puts the vehicle at a new state (e.g. a scenario reset); FCU reference follows. A
  // non-finite state is rejected (counted) and replaced by resting at the origin.
  void Reset(const MulticopterState& state);
  // Overrides the velocity (e.g. after a vehicle-vehicle contact).
  void SetVelocity(const Eigen::Vector3d& v_WB_W) { state_.v_WB_W = v_WB_W; }

  int rejected_inputs() const { return rejected_inputs_; }

private:
  struct X;  // integration state (vehicle + FCU reference)
  X Derivative(const X& x, const AttitudeThrustInput& u, const Eigen::Vector3d& wind, double mass,
               std::array<double, kNumRotors>* rotors, Eigen::Vector3d* f_B) const;
  void SettleOnGround();
  // Resting on the gear: rotate towards level at ground_settle_rate_radps (sets w_B).
  void TipLevel(double dt_s);
  // Resting on the gear: horizontal velocity decays under ground_friction_coeff * g.
  void Slide(double dt_s);

  MulticopterParams params_;
  bool params_valid_ = true;
  MulticopterState state_;
  Eigen::Matrix<double, 4, kNumRotors> allocation_;       // rotor thrusts -> [T, Mx, My, Mz]
  Eigen::Matrix<double, kNumRotors, 4> allocation_pinv_;  // wrench -> rotor thrusts
  double ref_roll_ = 0.0, ref_pitch_ = 0.0, ref_yaw_rate_ = 0.0, ref_yaw_ = 0.0;
  AttitudeThrustInput last_input_;
  Eigen::Vector3d specific_force_B_{0.0, 0.0, kGravity};
  Eigen::Vector3d acceleration_W_ = Eigen::Vector3d::Zero();
  std::array<double, kNumRotors> rotor_thrusts_n_{};
  bool saturated_ = false;
  std::string crash_reason_;
  int rejected_inputs_ = 0;
};

}  // namespace magpie::sim
