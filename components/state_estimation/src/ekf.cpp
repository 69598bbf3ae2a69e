// Error-state EKF steps. Attitude error is global (world frame): R = Exp(dtheta) * R_hat, which
// makes the yaw-only VIO frame offset and the magnetometer heading simple to linearise.
// Derivations are in docs/estimation.md (equation numbers E1..E9 referenced below).
#include <Eigen/Cholesky>

#include <cmath>

#include "magpie/state_estimation/estimator.hpp"
#include "so3.hpp"

namespace magpie::estimation::ekf {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using RowBlock = Eigen::Matrix<double, 3, kStateDim>;

// Rows of the discrete transition Phi (E2) applied on the left: returns Phi * M. Phi differs from
// the identity only in the p, v and theta rows, so this is a handful of 3x3 * 3x19 products.
struct Transition {
  double dt;
  Matrix3d phi_p_th;   // -0.5 [R f]x dt^2
  Matrix3d phi_p_ba;   // -0.5 R dt^2
  Matrix3d phi_v_th;   // -[R f]x dt
  Matrix3d phi_v_ba;   // -R dt
  Matrix3d phi_th_bg;  // -R dt

  void ApplyLeft(StateCovariance* M) const {
    const RowBlock m_v = M->middleRows<3>(kIdxV);
    const RowBlock m_th = M->middleRows<3>(kIdxTh);
    const RowBlock m_ba = M->middleRows<3>(kIdxBa);
    const RowBlock m_bg = M->middleRows<3>(kIdxBg);
    M->middleRows<3>(kIdxP).noalias() += dt * m_v + phi_p_th * m_th + phi_p_ba * m_ba;
    M->middleRows<3>(kIdxV).noalias() += phi_v_th * m_th + phi_v_ba * m_ba;
    M->middleRows<3>(kIdxTh).noalias() += phi_th_bg * m_bg;
  }
};

void Symmetrise(StateCovariance* P) {
  const StateCovariance t = P->transpose();
  *P = 0.5 * (*P + t);
}

void Inject(const Eigen::Matrix<double, kStateDim, 1>& dx, NominalState* x) {
  x->p_WB += dx.segment<3>(kIdxP);
  x->v_WB_W += dx.segment<3>(kIdxV);
  x->q_WB = (so3::ExpQ(dx.segment<3>(kIdxTh)) * x->q_WB).normalized();
  x->accel_bias_B += dx.segment<3>(kIdxBa);
  x->gyro_bias_B += dx.segment<3>(kIdxBg);
  x->p_WO += dx.segment<3>(kIdxPo);
  x->yaw_WO_rad = so3::WrapAngle(x->yaw_WO_rad + dx(kIdxYo));
}

// Generic gated Kalman update with residual r = z - h(x_hat) ~ H dx + n, n ~ N(0, Rn).
template <int M>
UpdateResult KalmanUpdate(const Eigen::Matrix<double, M, 1>& r,
                          const Eigen::Matrix<double, M, kStateDim>& H,
                          const Eigen::Matrix<double, M, M>& Rn, double gate_chi2, bool apply,
                          NominalState* x, StateCovariance* P) {
  UpdateResult result;
  result.dof = M;
  const Eigen::Matrix<double, kStateDim, M> PHt = (*P) * H.transpose();
  const Eigen::Matrix<double, M, M> S = H * PHt + Rn;
  const Eigen::LLT<Eigen::Matrix<double, M, M>> llt(S);
  if (llt.info() != Eigen::Success) {
    result.singular = true;
    return result;
  }
  result.nis = r.dot(llt.solve(r));
  if (!std::isfinite(result.nis)) {
    result.singular = true;
    return result;
  }
  if (gate_chi2 > 0.0 && result.nis > gate_chi2) {
    result.gated = true;
    return result;
  }
  if (!apply) return result;
  // K = P H' S^-1;  P <- P - K H P  (E9).
  const Eigen::Matrix<double, kStateDim, M> K = llt.solve(PHt.transpose()).transpose();
  const Eigen::Matrix<double, kStateDim, 1> dx = K * r;
  P->noalias() -= K * PHt.transpose();
  Symmetrise(P);
  Inject(dx, x);
  return result;
}

}  // namespace

void Propagate(const EstimatorOptions& options, const Vector3d& f_B, const Vector3d& w_B,
               double dt_s, NominalState* x, StateCovariance* P) {
  const Matrix3d R = x->q_WB.toRotationMatrix();
  const Vector3d f_W = R * (f_B - x->accel_bias_B);
  const Vector3d a_W = f_W + Vector3d(0.0, 0.0, -options.gravity_mps2);  // (E1)
  const Vector3d w = w_B - x->gyro_bias_B;
  const double dt = dt_s;
  const double dt2 = dt * dt;

  // Covariance first (linearised about the state at the start of the interval).
  Transition phi;
  phi.dt = dt;
  const Matrix3d f_x = so3::Skew(f_W);
  phi.phi_p_th = -0.5 * dt2 * f_x;
  phi.phi_p_ba = -0.5 * dt2 * R;
  phi.phi_v_th = -dt * f_x;
  phi.phi_v_ba = -dt * R;
  phi.phi_th_bg = -dt * R;
  phi.ApplyLeft(P);                     // Phi P
  StateCovariance Pt = P->transpose();  // P Phi' transposed ...
  phi.ApplyLeft(&Pt);                   // Phi (Phi P)' = Phi P Phi'
  *P = Pt;
  // Discrete process noise (E3).
  const double qa = options.accel_noise_density * options.accel_noise_density * dt;
  const double qg = options.gyro_noise_density * options.gyro_noise_density * dt;
  const double qba = options.accel_bias_random_walk * options.accel_bias_random_walk * dt;
  const double qbg = options.gyro_bias_random_walk * options.gyro_bias_random_walk * dt;
  const double qpo = options.vio_position_drift * options.vio_position_drift * dt;
  const double qyo = options.vio_yaw_drift * options.vio_yaw_drift * dt;
  for (int i = 0; i < 3; ++i) {
    (*P)(kIdxP + i, kIdxP + i) += 0.25 * qa * dt2;
    (*P)(kIdxV + i, kIdxV + i) += qa;
    (*P)(kIdxTh + i, kIdxTh + i) += qg;
    (*P)(kIdxBa + i, kIdxBa + i) += qba;
    (*P)(kIdxBg + i, kIdxBg + i) += qbg;
    (*P)(kIdxPo + i, kIdxPo + i) += qpo;
  }
  (*P)(kIdxYo, kIdxYo) += qyo;
  Symmetrise(P);

  // Nominal state (E1).
  x->p_WB += x->v_WB_W * dt + 0.5 * a_W * dt2;
  x->v_WB_W += a_W * dt;
  x->q_WB = (x->q_WB * so3::ExpQ(w * dt)).normalized();
}

UpdateResult UpdateGnss(const EstimatorOptions& options, const Vector3d& p_WA, const Matrix3d& R,
                        double gate_chi2, bool apply, NominalState* x, StateCovariance* P) {
  // z = p_WB + R_WB p_BA (E4).
  const Vector3d lever_W = x->q_WB * options.p_BA;
  const Vector3d r = p_WA - (x->p_WB + lever_W);
  Eigen::Matrix<double, 3, kStateDim> H = Eigen::Matrix<double, 3, kStateDim>::Zero();
  H.block<3, 3>(0, kIdxP).setIdentity();
  H.block<3, 3>(0, kIdxTh) = -so3::Skew(lever_W);
  return KalmanUpdate<3>(r, H, R, gate_chi2, apply, x, P);
}

UpdateResult UpdateVio(const EstimatorOptions& options, const VioSample& z,
                       const Eigen::Matrix<double, 6, 6>& R_pose, const Vector3d& w_B,
                       double gate_chi2, bool apply, NominalState* x, StateCovariance* P) {
  const Matrix3d R_WB = x->q_WB.toRotationMatrix();
  const Matrix3d R_OW = so3::RotZ(x->yaw_WO_rad).transpose();
  const Vector3d e_z = Vector3d::UnitZ();
  const Vector3d lever_W = R_WB * options.p_BV;
  const Vector3d d_W = x->p_WB + lever_W - x->p_WO;
  // Position (E5): p_OV = R_OW (p_WB + R_WB p_BV - p_WO).
  const Vector3d r_p = z.p_OB - R_OW * d_W;
  // Orientation (E6): R_OV = R_OW R_WB R_BV, residual Log(R_meas R_pred') about O's axes.
  const Eigen::Quaterniond q_pred = Eigen::Quaterniond(R_OW) * x->q_WB * options.q_BV.normalized();
  const Vector3d r_th = so3::LogQ(z.q_OB * q_pred.conjugate());

  Eigen::Matrix<double, 6, kStateDim> Hp = Eigen::Matrix<double, 6, kStateDim>::Zero();
  Hp.block<3, 3>(0, kIdxP) = R_OW;
  Hp.block<3, 3>(0, kIdxTh) = -R_OW * so3::Skew(lever_W);
  Hp.block<3, 3>(0, kIdxPo) = -R_OW;
  Hp.block<3, 1>(0, kIdxYo) = R_OW * d_W.cross(e_z);
  Hp.block<3, 3>(3, kIdxTh) = R_OW;
  Hp.block<3, 1>(3, kIdxYo) = -R_OW * e_z;

  if (!(z.has_velocity && options.vio_use_velocity)) {
    Eigen::Matrix<double, 6, 1> r;
    r << r_p, r_th;
    return KalmanUpdate<6>(r, Hp, R_pose, gate_chi2, apply, x, P);
  }
  // Velocity (E7): v_OV = R_OW (v_WB + R_WB (w_B x p_BV)).
  const Vector3d lever_vel_W = R_WB * w_B.cross(options.p_BV);
  const Vector3d v_V_W = x->v_WB_W + lever_vel_W;
  Eigen::Matrix<double, 9, 1> r;
  r << r_p, r_th, z.v_OB_O - R_OW * v_V_W;
  Eigen::Matrix<double, 9, kStateDim> H = Eigen::Matrix<double, 9, kStateDim>::Zero();
  H.topRows<6>() = Hp;
  H.block<3, 3>(6, kIdxV) = R_OW;
  H.block<3, 3>(6, kIdxTh) = -R_OW * so3::Skew(lever_vel_W);
  H.block<3, 1>(6, kIdxYo) = R_OW * v_V_W.cross(e_z);
  Eigen::Matrix<double, 9, 9> Rn = Eigen::Matrix<double, 9, 9>::Zero();
  Rn.topLeftCorner<6, 6>() = R_pose;
  Rn.bottomRightCorner<3, 3>() = z.velocity_covariance;
  return KalmanUpdate<9>(r, H, Rn, gate_chi2, apply, x, P);
}

UpdateResult UpdateMagHeading(const EstimatorOptions& options, const Vector3d& m_B,
                              double gate_chi2, bool apply, NominalState* x, StateCovariance* P) {
  // The measured field rotated to W must point to magnetic north (E8).
  const Vector3d u = x->q_WB * m_B;
  const double horizontal = std::hypot(u.x(), u.y());
  if (horizontal < options.mag_min_horizontal * u.norm()) {
    UpdateResult result;
    result.dof = 1;
    result.singular = true;
    return result;
  }
  const double expected =
      std::atan2(std::cos(options.mag_declination_rad), std::sin(options.mag_declination_rad));
  const double predicted = std::atan2(u.y(), u.x());
  Eigen::Matrix<double, 1, 1> r;
  r(0) = so3::WrapAngle(expected - predicted);
  Eigen::Matrix<double, 1, kStateDim> H = Eigen::Matrix<double, 1, kStateDim>::Zero();
  H.block<1, 3>(0, kIdxTh) = so3::HeadingJacobian(u);
  Eigen::Matrix<double, 1, 1> Rn;
  Rn(0) = options.mag_heading_sigma_rad * options.mag_heading_sigma_rad;
  return KalmanUpdate<1>(r, H, Rn, gate_chi2, apply, x, P);
}

void AnchorVio(const EstimatorOptions& options, const VioSample& z,
               const Eigen::Matrix<double, 6, 6>& R_pose, NominalState* x, StateCovariance* P) {
  // yaw_WO = yaw(R_WB R_BV) - yaw(R_OV);  p_WO = p_WB + R_WB p_BV - Rz(yaw_WO) p_OV  (E10).
  const Matrix3d R_WB = x->q_WB.toRotationMatrix();
  const Matrix3d R_WV = R_WB * options.q_BV.normalized().toRotationMatrix();
  const Matrix3d R_OV = z.q_OB.normalized().toRotationMatrix();
  const Vector3d c_state = R_WV.col(0);
  const Vector3d c_meas = R_OV.col(0);
  const double yaw =
      so3::WrapAngle(std::atan2(c_state.y(), c_state.x()) - std::atan2(c_meas.y(), c_meas.x()));
  const Matrix3d Rz = so3::RotZ(yaw);
  const Vector3d lever_W = R_WB * options.p_BV;
  const Vector3d p_WO = x->p_WB + lever_W - Rz * z.p_OB;

  const Eigen::RowVector3d J_yaw_th = so3::HeadingJacobian(c_state);
  const Eigen::RowVector3d J_yaw_eps = so3::HeadingJacobian(c_meas);
  const Vector3d dRzp_dyaw = Vector3d::UnitZ().cross(Rz * z.p_OB);

  // New offset g = [p_WO; yaw] as a function of the base state (G_x) and the noise (G_z).
  Eigen::Matrix<double, 4, kStateDim> Gx = Eigen::Matrix<double, 4, kStateDim>::Zero();
  Gx.block<3, 3>(0, kIdxP).setIdentity();
  Gx.block<3, 3>(0, kIdxTh) = -so3::Skew(lever_W) - dRzp_dyaw * J_yaw_th;
  Gx.block<1, 3>(3, kIdxTh) = J_yaw_th;
  Eigen::Matrix<double, 4, 6> Gz = Eigen::Matrix<double, 4, 6>::Zero();
  Gz.block<3, 3>(0, 0) = -Rz;
  Gz.block<3, 3>(0, 3) = dRzp_dyaw * J_yaw_eps;
  Gz.block<1, 3>(3, 3) = -J_yaw_eps;

  const Eigen::Matrix<double, 4, kStateDim> GxP = Gx * (*P);  // offset columns of Gx are zero
  const Eigen::Matrix4d Poo = GxP * Gx.transpose() + Gz * R_pose * Gz.transpose();
  P->block<4, kIdxPo>(kIdxPo, 0) = GxP.leftCols<kIdxPo>();
  P->block<kIdxPo, 4>(0, kIdxPo) = GxP.leftCols<kIdxPo>().transpose();
  P->block<4, 4>(kIdxPo, kIdxPo) = 0.5 * (Poo + Poo.transpose());
  x->p_WO = p_WO;
  x->yaw_WO_rad = yaw;
}

}  // namespace magpie::estimation::ekf
