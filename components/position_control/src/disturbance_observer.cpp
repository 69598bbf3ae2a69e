#include "magpie/position_control/disturbance_observer.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>

namespace magpie::control {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; }

}  // namespace

std::string DisturbanceObserverOptions::Validate() const {
  std::ostringstream err;
  if (!InRange(position_std_m, 0, 10)) err << "position_std_m must be in (0, 10] m; ";
  if (!InRange(velocity_std_mps, 0, 10)) err << "velocity_std_mps must be in (0, 10] m/s; ";
  if (!InRange(attitude_std_rad, 0, 1)) err << "attitude_std_rad must be in (0, 1] rad; ";
  if (!InRange(accel_noise_mps2, 0, 50)) err << "accel_noise_mps2 must be in (0, 50]; ";
  if (!InRange(attitude_noise_rad, 0, 10)) err << "attitude_noise_rad must be in (0, 10]; ";
  if (!InRange(force_random_walk_n, 0, 1000)) err << "force_random_walk_n must be in (0, 1000]; ";
  if (!InRange(initial_force_std_n, 0, 1000)) err << "initial_force_std_n must be in (0, 1000]; ";
  if (!InRange(max_force_n, 0, 1000)) err << "max_force_n must be in (0, 1000] N; ";
  if (!(std::isfinite(max_upward_force_n) && max_upward_force_n >= 0 &&
        max_upward_force_n <= 1000)) {
    err << "max_upward_force_n must be in [0, 1000] N; ";
  }
  if (!InRange(max_gap_s, 0, 10)) err << "max_gap_s must be in (0, 10] s; ";
  return err.str();
}

DisturbanceObserver::DisturbanceObserver(const DisturbanceObserverOptions& options,
                                         const ModelParams& params)
    : options_(options), params_(params) {}

void DisturbanceObserver::Reset() { initialized_ = false; }

Eigen::Matrix3d DisturbanceObserver::force_covariance_n2() const {
  return params_.mass_kg * params_.mass_kg * P_.bottomRightCorner<3, 3>();
}

bool DisturbanceObserver::Update(int64_t stamp_ns, const StateVector& measured, double yaw,
                                 const InputVector& u_applied, bool adapt_force) {
  if (!measured.allFinite() || !std::isfinite(yaw) || !u_applied.allFinite()) return false;
  const double m = params_.mass_kg;
  const double dt = initialized_ ? 1e-9 * static_cast<double>(stamp_ns - stamp_ns_) : 0.0;
  if (initialized_ && dt <= 0.0) return false;
  if (!initialized_ || dt > options_.max_gap_s) {
    // (Re)start at the measurement, keeping a previous force estimate as the prior mean.
    const Eigen::Vector3d f_prior = initialized_ ? Eigen::Vector3d(x_.tail<3>()) : Eigen::Vector3d::Zero();
    x_.head<kNx>() = measured;
    x_.tail<3>() = f_prior;
    P_.setZero();
    P_.diagonal().segment<3>(0).setConstant(std::pow(options_.position_std_m, 2));
    P_.diagonal().segment<3>(3).setConstant(std::pow(options_.velocity_std_mps, 2));
    P_.diagonal().segment<2>(6).setConstant(std::pow(options_.attitude_std_rad, 2));
    P_.diagonal().segment<3>(8).setConstant(std::pow(options_.initial_force_std_n / m, 2));
    initialized_ = true;
    stamp_ns_ = stamp_ns;
    return true;
  }

  // Predict: x1 = step(x, u, f), f1 = f. Jacobian [[A F], [0 I]].
  StateMatrix A;
  Eigen::Matrix<double, kNx, 3> F;
  const StateVector xs = x_.head<kNx>();
  const Eigen::Vector3d f = x_.tail<3>();
  const StateVector x1 = DiscreteStep(params_, xs, u_applied, yaw, f, dt, &A, nullptr, &F);
  Mat Phi = Mat::Identity();
  Phi.topLeftCorner<kNx, kNx>() = A;
  Phi.topRightCorner<kNx, 3>() = F;
  Mat Qd = Mat::Zero();
  const double qa = options_.accel_noise_mps2 * options_.accel_noise_mps2;
  for (int i = 0; i < 3; ++i) {
    // Continuous white acceleration noise, integrated over dt.
    Qd(i, i) = qa * dt * dt * dt / 3.0;
    Qd(i, 3 + i) = Qd(3 + i, i) = qa * dt * dt / 2.0;
    Qd(3 + i, 3 + i) = qa * dt;
    Qd(8 + i, 8 + i) = adapt_force ? std::pow(options_.force_random_walk_n / m, 2) * dt : 0.0;
  }
  Qd(6, 6) = Qd(7, 7) = std::pow(options_.attitude_noise_rad, 2) * dt;
  x_.head<kNx>() = x1;
  P_ = Phi * P_ * Phi.transpose() + Qd;

  // Update with z = [p v roll pitch] = H x, H = [I_8 0].
  Eigen::Matrix<double, kNx, 1> r_diag;
  r_diag << Eigen::Vector3d::Constant(std::pow(options_.position_std_m, 2)),
      Eigen::Vector3d::Constant(std::pow(options_.velocity_std_mps, 2)),
      Eigen::Vector2d::Constant(std::pow(options_.attitude_std_rad, 2));
  const StateMatrix S = P_.topLeftCorner<kNx, kNx>() + StateMatrix(r_diag.asDiagonal());
  const Eigen::Matrix<double, 11, kNx> PHt = P_.leftCols<kNx>();
  const Eigen::LLT<StateMatrix> llt(S);
  if (llt.info() != Eigen::Success) {
    Reset();
    return false;
  }
  Eigen::Matrix<double, 11, kNx> K = llt.solve(PHt.transpose()).transpose();
  if (!adapt_force) K.bottomRows<3>().setZero();  // suboptimal gain; Joseph form stays valid
  const StateVector innovation = measured - x_.head<kNx>();
  x_ += K * innovation;
  // Joseph form keeps P symmetric positive definite.
  Mat IKH = Mat::Identity();
  IKH.leftCols<kNx>() -= K;
  P_ = IKH * P_ * IKH.transpose() + K * r_diag.asDiagonal() * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());

  const double f_max = options_.max_force_n / m;
  const double f_norm = x_.tail<3>().norm();
  if (f_norm > f_max) x_.tail<3>() *= f_max / f_norm;
  x_[10] = std::min(x_[10], options_.max_upward_force_n / m);
  if (!x_.allFinite() || !P_.allFinite()) {
    Reset();
    return false;
  }
  stamp_ns_ = stamp_ns;
  return true;
}

}  // namespace magpie::control
