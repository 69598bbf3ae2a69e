#include "magpie/position_control/dense_qp.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace magpie::control {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

bool DenseQp::AddConstraint(int n) {
  // Zero dvec_[iq_+1 .. n-1] by Givens rotations (applied to the columns of J), then the new
  // column of R is dvec_[0 .. iq_].
  for (int j = n - 1; j >= iq_ + 1; --j) {
    double cc = dvec_[j - 1];
    double ss = dvec_[j];
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    dvec_[j] = 0.0;
    ss /= h;
    cc /= h;
    if (cc < 0.0) {
      cc = -cc;
      ss = -ss;
      dvec_[j - 1] = -h;
    } else {
      dvec_[j - 1] = h;
    }
    const double xny = ss / (1.0 + cc);
    for (int k = 0; k < n; ++k) {
      const double t1 = J_(k, j - 1);
      const double t2 = J_(k, j);
      J_(k, j - 1) = t1 * cc + t2 * ss;
      J_(k, j) = xny * (t1 + J_(k, j - 1)) - t2;
    }
  }
  ++iq_;
  for (int i = 0; i < iq_; ++i) R_(i, iq_ - 1) = dvec_[i];
  if (std::abs(dvec_[iq_ - 1]) <= std::numeric_limits<double>::epsilon() * r_norm_) {
    return false;  // linearly dependent on the active set
  }
  r_norm_ = std::max(r_norm_, std::abs(dvec_[iq_ - 1]));
  return true;
}

void DenseQp::DeleteConstraint(int n, int l) {
  int qq = -1;
  for (int i = 0; i < iq_; ++i) {
    if (active_[i] == l) {
      qq = i;
      break;
    }
  }
  if (qq < 0) return;
  for (int i = qq; i < iq_ - 1; ++i) {
    active_[i] = active_[i + 1];
    u_[i] = u_[i + 1];
    R_.col(i).head(n) = R_.col(i + 1).head(n);
  }
  active_[iq_ - 1] = active_[iq_];
  u_[iq_ - 1] = u_[iq_];
  active_[iq_] = -1;
  u_[iq_] = 0.0;
  R_.col(iq_ - 1).setZero();
  --iq_;
  if (iq_ == 0) return;
  for (int j = qq; j < iq_; ++j) {
    double cc = R_(j, j);
    double ss = R_(j + 1, j);
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    cc /= h;
    ss /= h;
    R_(j + 1, j) = 0.0;
    if (cc < 0.0) {
      R_(j, j) = -h;
      cc = -cc;
      ss = -ss;
    } else {
      R_(j, j) = h;
    }
    const double xny = ss / (1.0 + cc);
    for (int k = j + 1; k < iq_; ++k) {
      const double t1 = R_(j, k);
      const double t2 = R_(j + 1, k);
      R_(j, k) = t1 * cc + t2 * ss;
      R_(j + 1, k) = xny * (t1 + R_(j, k)) - t2;
    }
    for (int k = 0; k < n; ++k) {
      const double t1 = J_(k, j);
      const double t2 = J_(k, j + 1);
      J_(k, j) = t1 * cc + t2 * ss;
      J_(k, j + 1) = xny * (J_(k, j) + t1) - t2;
    }
  }
}

DenseQp::Status DenseQp::Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                               const Eigen::MatrixXd& C, const Eigen::VectorXd& d,
                               int max_iterations, Eigen::VectorXd* x, int* iterations) {
  const int n = static_cast<int>(H.rows());
  const int m = static_cast<int>(C.rows());
  *iterations = 0;
  // H = L L'; J = L^-T; x = -H^-1 g.
  L_ = H;
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(L_);
  if (llt.info() != Eigen::Success) return Status::kNotConvex;
  J_.setIdentity(n, n);
  llt.matrixU().solveInPlace(J_);  // J = U^-1 = L^-T
  *x = -g;
  llt.solveInPlace(*x);
  R_.setZero(n, n);
  dvec_.setZero(n);
  z_.setZero(n);
  r_.setZero(n + 1);
  u_.setZero(n + 1);
  s_.setZero(m);
  active_.assign(n + 1, -1);
  iq_ = 0;
  r_norm_ = 1.0;
  constexpr double kTol = 1e-10;

  for (;;) {
    // Most violated constraint.
    s_.noalias() = C * (*x);
    s_ -= d;
    int p = -1;
    double worst = -kTol * (1.0 + d.cwiseAbs().maxCoeff());
    for (int i = 0; i < m; ++i) {
      if (s_[i] < worst) {
        worst = s_[i];
        p = i;
      }
    }
    if (p < 0) return Status::kOptimal;
    double u_p = 0.0;
    double sp = s_[p];
    for (;;) {
      if (++*iterations > max_iterations) return Status::kMaxIterations;
      // d = J' n_p; primal direction z = J2 d2, dual direction r = R^-1 d1.
      dvec_.noalias() = J_.transpose() * C.row(p).transpose();
      z_.noalias() = J_.rightCols(n - iq_) * dvec_.tail(n - iq_);
      for (int i = iq_ - 1; i >= 0; --i) {
        double sum = dvec_[i];
        for (int j = i + 1; j < iq_; ++j) sum -= R_(i, j) * r_[j];
        r_[i] = sum / R_(i, i);
      }
      // Partial step (dual feasibility) and full step (primal feasibility of p).
      double t1 = kInf;
      int l = -1;
      for (int k = 0; k < iq_; ++k) {
        if (r_[k] > 0.0 && u_[k] / r_[k] < t1) {
          t1 = u_[k] / r_[k];
          l = active_[k];
        }
      }
      const double zn = z_.dot(C.row(p));
      const double t2 = std::abs(zn) > 1e-14 ? -sp / zn : kInf;
      const double t = std::min(t1, t2);
      if (!std::isfinite(t)) return Status::kInfeasible;
      if (!std::isfinite(t2)) {
        // Only a dual step: drop the blocking constraint and retry.
        for (int k = 0; k < iq_; ++k) u_[k] -= t * r_[k];
        u_p += t;
        DeleteConstraint(n, l);
        continue;
      }
      *x += t * z_;
      for (int k = 0; k < iq_; ++k) u_[k] -= t * r_[k];
      u_p += t;
      if (t == t2) {
        if (!AddConstraint(n)) return Status::kInfeasible;
        active_[iq_ - 1] = p;
        u_[iq_ - 1] = u_p;
        break;
      }
      DeleteConstraint(n, l);
      sp = C.row(p).dot(*x) - d[p];
    }
  }
}

}  // namespace magpie::control
