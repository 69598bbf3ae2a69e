#include "magpie/position_control/model.hpp"

#include "magpie/common/rotation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

namespace magpie::control {

std::string ModelParams::Validate() const {
  std::ostringstream err;
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; };
  if (!in(mass_kg, 0.0, 100.0)) err << "mass_kg must be in (0, 100] kg; ";
  if (!in(gravity_mps2, 0.0, 20.0)) err << "gravity_mps2 must be in (0, 20] m/s^2; ";
  if (!in(roll_time_constant_s, 0.01, 2.0)) err << "roll_time_constant_s must be in (0.01, 2] s; ";
  if (!in(pitch_time_constant_s, 0.01, 2.0)) {
    err << "pitch_time_constant_s must be in (0.01, 2] s; ";
  }
  if (!(std::isfinite(roll_gain) && roll_gain >= 0.3 && roll_gain <= 2.0)) {
    err << "roll_gain must be in [0.3, 2]; ";
  }
  if (!(std::isfinite(pitch_gain) && pitch_gain >= 0.3 && pitch_gain <= 2.0)) {
    err << "pitch_gain must be in [0.3, 2]; ";
  }
  for (int i = 0; i < 3; ++i) {
    const double d = drag_coefficients_ps[i];
    if (!(std::isfinite(d) && d >= 0.0 && d <= 5.0)) {
      err << "drag_coefficients_ps[" << i << "] must be in [0, 5] 1/s; ";
    }
  }
  return err.str();
}

Eigen::Vector3d BodyZ(double roll, double pitch, double yaw) {
  const double cr = std::cos(roll), sr = std::sin(roll);
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  return {cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr};
}

StateVector DiscreteStep(const ModelParams& params, const StateVector& x, const InputVector& u,
                         double yaw, const Eigen::Vector3d& f_mps2, double dt_s, StateMatrix* A,
                         InputMatrix* B, Eigen::Matrix<double, kNx, 3>* F) {
  // Attitude: exact zero-order-hold solution of the first-order lag.
  const double a_r = std::exp(-dt_s / params.roll_time_constant_s);
  const double a_p = std::exp(-dt_s / params.pitch_time_constant_s);
  const double b_r = params.roll_gain * (1.0 - a_r);
  const double b_p = params.pitch_gain * (1.0 - a_p);
  const double roll1 = a_r * x[6] + b_r * u[0];
  const double pitch1 = a_p * x[7] + b_p * u[1];
  const double rm = 0.5 * (x[6] + roll1);
  const double pm = 0.5 * (x[7] + pitch1);

  const double cr = std::cos(rm), sr = std::sin(rm);
  const double cp = std::cos(pm), sp = std::sin(pm);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const Eigen::Vector3d z(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr);
  const Eigen::Vector3d& D = params.drag_coefficients_ps;
  const Eigen::Vector3d v = x.segment<3>(3);
  const double thrust = u[2];
  Eigen::Vector3d a = thrust * z - D.cwiseProduct(v) + f_mps2;
  a.z() -= params.gravity_mps2;

  StateVector x1;
  x1.segment<3>(0) = x.segment<3>(0) + dt_s * v + 0.5 * dt_s * dt_s * a;
  x1.segment<3>(3) = v + dt_s * a;
  x1[6] = roll1;
  x1[7] = pitch1;

  if (A != nullptr || B != nullptr || F != nullptr) {
    // dz/droll_mid, dz/dpitch_mid.
    const Eigen::Vector3d dz_dr(-cy * sp * sr + sy * cr, -sy * sp * sr - cy * cr, -cp * sr);
    const Eigen::Vector3d dz_dp(cy * cp * cr, sy * cp * cr, -sp * cr);
    const double h = 0.5 * dt_s * dt_s;
    if (A != nullptr) {
      A->setZero();
      // da/dv = -D, da/droll = T dz_dr * drm/droll with drm/droll = (1 + a_r)/2.
      const Eigen::Vector3d da_dr = thrust * dz_dr * 0.5 * (1.0 + a_r);
      const Eigen::Vector3d da_dp = thrust * dz_dp * 0.5 * (1.0 + a_p);
      for (int i = 0; i < 3; ++i) {
        (*A)(i, i) = 1.0;
        (*A)(i, 3 + i) = dt_s - h * D[i];
        (*A)(3 + i, 3 + i) = 1.0 - dt_s * D[i];
      }
      A->block<3, 1>(0, 6) = h * da_dr;
      A->block<3, 1>(0, 7) = h * da_dp;
      A->block<3, 1>(3, 6) = dt_s * da_dr;
      A->block<3, 1>(3, 7) = dt_s * da_dp;
      (*A)(6, 6) = a_r;
      (*A)(7, 7) = a_p;
    }
    if (B != nullptr) {
      B->setZero();
      const Eigen::Vector3d da_du0 = thrust * dz_dr * 0.5 * b_r;
      const Eigen::Vector3d da_du1 = thrust * dz_dp * 0.5 * b_p;
      B->block<3, 1>(0, 0) = h * da_du0;
      B->block<3, 1>(0, 1) = h * da_du1;
      B->block<3, 1>(0, 2) = h * z;
      B->block<3, 1>(3, 0) = dt_s * da_du0;
      B->block<3, 1>(3, 1) = dt_s * da_du1;
      B->block<3, 1>(3, 2) = dt_s * z;
      (*B)(6, 0) = b_r;
      (*B)(7, 1) = b_p;
    }
    if (F != nullptr) {
      F->setZero();
      F->block<3, 3>(0, 0) = h * Eigen::Matrix3d::Identity();
      F->block<3, 3>(3, 0) = dt_s * Eigen::Matrix3d::Identity();
    }
  }
  return x1;
}

InputVector EquilibriumInput(const ModelParams& params, const Eigen::Vector3d& a_des_W,
                             const Eigen::Vector3d& v_W, double yaw,
                             const Eigen::Vector3d& f_mps2, double* roll, double* pitch) {
  // T z_B = a_des + g e_z + D v - f.
  Eigen::Vector3d t = a_des_W + params.drag_coefficients_ps.cwiseProduct(v_W) - f_mps2;
  t.z() += params.gravity_mps2;
  const double thrust = t.norm();
  double r = 0.0, p = 0.0;
  if (thrust > 1e-6) {
    // Undo the yaw: z' = R_z(-yaw) t/|t| = [sin p cos r, -sin r, cos p cos r].
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    const Eigen::Vector3d zb(cy * t.x() + sy * t.y(), -sy * t.x() + cy * t.y(), t.z());
    const Eigen::Vector3d zn = zb / thrust;
    r = std::asin(std::clamp(-zn.y(), -1.0, 1.0));
    p = std::atan2(zn.x(), zn.z());
  }
  if (roll != nullptr) *roll = r;
  if (pitch != nullptr) *pitch = p;
  return {r / params.roll_gain, p / params.pitch_gain, thrust};
}

Eigen::Vector3d EulerZyx(const Eigen::Quaterniond& q) { return common::EulerZyxOf(q); }

}  // namespace magpie::control
