// The NMPC prediction model (ETH mav_control_rw's, with yaw held constant over the horizon):
//
//   p' = v
//   v' = T z_B(roll, pitch, yaw) - g e_z - D v + f            (T: thrust/mass, f: F_ext/mass)
//   roll'  = (K_roll  roll_ref  - roll)  / tau_roll              (first-order attitude loop)
//   pitch' = (K_pitch pitch_ref - pitch) / tau_pitch
//
// with z_B = R_z(yaw) R_y(pitch) R_x(roll) e_z (ZYX Euler, ENU/FLU). Discretised per step dt:
// the attitude lag exactly (zero-order hold), position/velocity with the acceleration evaluated
// at the mid-step attitude (second order in dt for p). State x = [p(3) v(3) roll pitch],
// input u = [roll_ref pitch_ref T].
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magpie::control {

constexpr int kNx = 8;
constexpr int kNu = 3;
using StateVector = Eigen::Matrix<double, kNx, 1>;
using InputVector = Eigen::Matrix<double, kNu, 1>;
using StateMatrix = Eigen::Matrix<double, kNx, kNx>;
using InputMatrix = Eigen::Matrix<double, kNx, kNu>;

struct ModelParams {
  double mass_kg = 1.5;             // nominal mass used to turn thrust into T, (0, 100]
  double gravity_mps2 = 9.81;       // (0, 20]
  double roll_time_constant_s = 0.26;   // tau_roll (0.01, 2]
  double pitch_time_constant_s = 0.26;  // tau_pitch (0.01, 2]
  double roll_gain = 0.77;          // K_roll, steady-state roll / roll_ref, [0.3, 2]
  double pitch_gain = 0.77;         // K_pitch, [0.3, 2]
  Eigen::Vector3d drag_coefficients_ps{0.01, 0.01, 0.0};  // D diagonal, 1/s, each [0, 5]

  // Empty when valid, otherwise names the field and its range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// Unit vector of body +z in W for ZYX Euler angles.
Eigen::Vector3d BodyZ(double roll, double pitch, double yaw);

// One discrete step. f_mps2 is the external specific force in W. If A/B are non-null they get
// the exact Jacobians of this discrete map.
StateVector DiscreteStep(const ModelParams& params, const StateVector& x, const InputVector& u,
                         double yaw, const Eigen::Vector3d& f_mps2, double dt_s,
                         StateMatrix* A = nullptr, InputMatrix* B = nullptr,
                         Eigen::Matrix<double, kNx, 3>* F = nullptr);

// Steady-state input and attitude that make the model accelerate by a_des_W while moving with
// v_W (i.e. compensating gravity, drag and f): returns u = [roll/K, pitch/K, T] and writes the
// attitude the vehicle settles at into roll/pitch.
InputVector EquilibriumInput(const ModelParams& params, const Eigen::Vector3d& a_des_W,
                             const Eigen::Vector3d& v_W, double yaw,
                             const Eigen::Vector3d& f_mps2, double* roll, double* pitch);

// ZYX Euler angles (roll, pitch, yaw) of a rotation.
Eigen::Vector3d EulerZyx(const Eigen::Quaterniond& q);

}  // namespace magpie::control
