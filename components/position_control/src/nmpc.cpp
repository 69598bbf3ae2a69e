#include "magpie/position_control/nmpc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>

namespace magpie::control {
namespace {

bool AllNonNegative(const Eigen::VectorXd& v) {
  return v.allFinite() && (v.array() >= 0.0).all();
}

}  // namespace

std::string NmpcOptions::Validate() const {
  std::ostringstream err;
  if (horizon_nodes < 15 || horizon_nodes > 40) err << "horizon_nodes must be in [15, 40]; ";
  if (!(std::isfinite(node_dt_s) && node_dt_s > 0.02 && node_dt_s <= 0.5)) {
    err << "node_dt_s must be in (0.02, 0.5] s; ";
  } else if (horizon_nodes * node_dt_s < 1.5 - 1e-9) {
    err << "horizon_nodes * node_dt_s must be >= 1.5 s; ";
  }
  if (!AllNonNegative(q_position)) err << "q_position must be >= 0 (1/m^2); ";
  if (!AllNonNegative(q_velocity)) err << "q_velocity must be >= 0 ((s/m)^2); ";
  if (!AllNonNegative(q_attitude)) err << "q_attitude must be >= 0 (1/rad^2); ";
  if (!(r_input.allFinite() && (r_input.array() > 0.0).all())) {
    err << "r_input must be > 0 (1/rad^2, 1/rad^2, 1/(m/s^2)^2); ";
  }
  if (!AllNonNegative(r_input_rate)) err << "r_input_rate must be >= 0; ";
  if (!(std::isfinite(terminal_weight_factor) && terminal_weight_factor >= 1.0 &&
        terminal_weight_factor <= 100.0)) {
    err << "terminal_weight_factor must be in [1, 100]; ";
  }
  if (!(std::isfinite(max_tilt_rad) && max_tilt_rad > 0.0 && max_tilt_rad <= 1.2)) {
    err << "max_tilt_rad must be in (0, 1.2] rad; ";
  }
  if (!(std::isfinite(min_thrust_n) && std::isfinite(max_thrust_n) && min_thrust_n >= 0.0 &&
        min_thrust_n < max_thrust_n)) {
    err << "min_thrust_n/max_thrust_n must satisfy 0 <= min < max (N); ";
  }
  if (sqp_iterations < 1 || sqp_iterations > 10) err << "sqp_iterations must be in [1, 10]; ";
  if (max_qp_iterations < 1 || max_qp_iterations > 200) {
    err << "max_qp_iterations must be in [1, 200]; ";
  }
  if (!(std::isfinite(obstacle_penalty) && obstacle_penalty > 0.0 && obstacle_penalty <= 1e6)) {
    err << "obstacle_penalty must be in (0, 1e6] 1/m^2; ";
  }
  if (!(std::isfinite(max_multiplier) && max_multiplier > 0.0 && max_multiplier <= 1e7)) {
    err << "max_multiplier must be in (0, 1e7]; ";
  }
  if (!(std::isfinite(pass_right_angle_rad) && pass_right_angle_rad >= 0.0 &&
        pass_right_angle_rad <= 0.8)) {
    err << "pass_right_angle_rad must be in [0, 0.8] rad; ";
  }
  if (!(std::isfinite(obstacle_vertical_scale) && obstacle_vertical_scale >= 0.0 &&
        obstacle_vertical_scale <= 1.0)) {
    err << "obstacle_vertical_scale must be in [0, 1]; ";
  }
  if (!(std::isfinite(static_activation_margin_m) && static_activation_margin_m >= 0.0 &&
        static_activation_margin_m <= 100.0)) {
    err << "static_activation_margin_m must be in [0, 100] m; ";
  }
  if (!(std::isfinite(pass_right_speed_mps) && pass_right_speed_mps > 0.0 &&
        pass_right_speed_mps <= 20.0)) {
    err << "pass_right_speed_mps must be in (0, 20] m/s; ";
  }
  return err.str();
}

Nmpc::Nmpc(const NmpcOptions& options, const ModelParams& params)
    : options_(options), params_(params) {
  n_ = std::clamp(options_.horizon_nodes, 1, 1000);
  nv_ = kNu * n_;
  x_.assign(n_ + 1, StateVector::Zero());
  u_.assign(n_, InputVector::Zero());
  u_eq_.assign(n_, InputVector::Zero());
  att_eq_.assign(n_ + 1, Eigen::Vector2d::Zero());
  A_.assign(n_, StateMatrix::Zero());
  B_.assign(n_, InputMatrix::Zero());
  G_.assign(static_cast<size_t>(n_) * n_, InputMatrix::Zero());
  Q_.assign(n_ + 1, StateMatrix::Zero());
  q_.assign(n_ + 1, StateVector::Zero());
  P_.assign(n_ + 1, StateMatrix::Zero());
  s_.assign(n_ + 1, StateVector::Zero());
  H_.setZero(nv_, nv_);
  Hff_.setZero(nv_, nv_);
  g_.setZero(nv_);
  lo_.setZero(nv_);
  hi_.setZero(nv_);
  d_.setZero(nv_);
  grad_.setZero(nv_);
  step_.setZero(nv_);
  trial_.setZero(nv_);
  rhs_.setZero(nv_);
  free_.reserve(nv_);
  input_lo_.resize(nv_);
  input_hi_.resize(nv_);
  const double t_lo = options_.min_thrust_n / params_.mass_kg;
  const double t_hi = options_.max_thrust_n / params_.mass_kg;
  for (int k = 0; k < n_; ++k) {
    input_lo_.segment<3>(kNu * k) << -options_.max_tilt_rad, -options_.max_tilt_rad, t_lo;
    input_hi_.segment<3>(kNu * k) << options_.max_tilt_rad, options_.max_tilt_rad, t_hi;
  }
}

void Nmpc::Reset() {
  warm_ = false;
  multipliers_.clear();
}

void Nmpc::ClampInputs() {
  for (int k = 0; k < n_; ++k) {
    u_[k] = u_[k].cwiseMax(input_lo_.segment<3>(kNu * k)).cwiseMin(input_hi_.segment<3>(kNu * k));
  }
}

void Nmpc::Rollout(const StateVector& x0, double yaw, const Eigen::Vector3d& f, bool jacobians) {
  x_[0] = x0;
  for (int k = 0; k < n_; ++k) {
    x_[k + 1] = DiscreteStep(params_, x_[k], u_[k], yaw, f, options_.node_dt_s,
                             jacobians ? &A_[k] : nullptr, jacobians ? &B_[k] : nullptr);
  }
}

Nmpc::Multipliers& Nmpc::MultipliersFor(uint64_t key) {
  for (auto& m : multipliers_) {
    if (m.key == key) return m;
  }
  multipliers_.push_back({key, std::vector<double>(n_, 0.0), false});
  return multipliers_.back();
}

Eigen::Vector3d Nmpc::NormalAt(const NmpcObstacle& ob, int k) const {
  const double t = k * options_.node_dt_s + ob.age_s;
  const Eigen::Vector3d o = ob.p_W + t * ob.v_W;
  Eigen::Vector3d d = x_[k].segment<3>(0) - o;
  d.z() *= options_.obstacle_vertical_scale;
  const double dist = d.norm();
  Eigen::Vector3d nn = dist > 1e-6 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitX();
  // Pass-right: rotate the normal about +z in proportion to the closing speed. Any unit normal
  // gives n'(p - o) <= |p - o|, so n'(p - o) >= distance still implies |p - o| >= distance.
  const Eigen::Vector3d v_rel = x_[k].segment<3>(3) - ob.v_W;
  const double closing = -nn.dot(v_rel);
  if (options_.pass_right_angle_rad > 0.0 && closing > 0.0) {
    const double a =
        options_.pass_right_angle_rad * std::min(1.0, closing / options_.pass_right_speed_mps);
    const double c = std::cos(a), s = std::sin(a);
    nn = Eigen::Vector3d(c * nn.x() - s * nn.y(), s * nn.x() + c * nn.y(), nn.z());
  }
  return nn;
}

void Nmpc::BuildConstraints(const std::vector<NmpcObstacle>& obstacles,
                            const NmpcStatic& statics) {
  const int N = n_;
  num_constraints_ = 0;
  auto next = [&](uint64_t key, bool is_static, double distance_m) -> Constraint& {
    if (num_constraints_ == constraints_.size()) constraints_.emplace_back();
    Constraint& c = constraints_[num_constraints_++];
    c.key = key;
    c.is_static = is_static;
    c.distance_m = distance_m;
    c.grad.resize(N + 1);
    c.h.resize(N + 1);
    return c;
  };
  // A static constraint kept by more than static_activation_margin_m at every node stays out of
  // the QP (one RTI step does not move the plan that far; it is back in the next tick if the
  // plan comes closer), so open-space flight solves the same QP as without static constraints.
  auto keep_if_near = [&]() {
    const Constraint& c = constraints_[num_constraints_ - 1];
    const double h_max = *std::max_element(c.h.begin() + 1, c.h.end());
    if (-h_max > options_.static_activation_margin_m) {
      std::vector<double>& lambda = MultipliersFor(c.key).lambda;
      std::fill(lambda.begin(), lambda.end(), 0.0);
      --num_constraints_;
    }
  };
  // Agents: one separating plane per obstacle from the geometry now (node 0), used at every
  // node: with per-node normals a head-on obstacle predicted to pass through us flips the normal
  // at the later nodes, which then pull us through it. h = distance - n'S(p - o), grad = -S n.
  const double sz = options_.obstacle_vertical_scale;
  for (const NmpcObstacle& ob : obstacles) {
    Constraint& c = next(kAgentKey | ob.id, false, ob.distance_m);
    const Eigen::Vector3d nn = NormalAt(ob, 0);
    for (int k = 1; k <= N; ++k) {
      const double t = k * options_.node_dt_s + ob.age_s;
      Eigen::Vector3d d = x_[k].segment<3>(0) - (ob.p_W + t * ob.v_W);
      d.z() *= sz;
      c.h[k] = ob.distance_m - nn.dot(d);
      c.grad[k] = -Eigen::Vector3d(nn.x(), nn.y(), sz * nn.z());
    }
  }
  // Boxes: per node, the plane through the nearest box point q_k with the normal towards the
  // node's position; inside the box, the nearest face's outward normal (h then includes the
  // depth). h = clearance - n'(p - q), grad = -n.
  for (const NmpcStaticBox& b : statics.boxes) {
    Constraint& c = next(kBoxKey | b.id, true, statics.clearance_m);
    for (int k = 1; k <= N; ++k) {
      const Eigen::Vector3d p = x_[k].segment<3>(0);
      const Eigen::Vector3d q = b.box.ClosestPoint(p);
      const Eigen::Vector3d d = p - q;
      const double dist = d.norm();
      Eigen::Vector3d n;
      double along = 0.0;  // n'(p - q)
      if (dist > 1e-9) {
        n = d / dist;
        along = dist;
      } else {
        int axis = 0;
        double depth = std::numeric_limits<double>::infinity();
        double sign = 1.0;
        for (int i = 0; i < 3; ++i) {
          for (const double s : {-1.0, 1.0}) {  // the face at lo (outward -e_i) or hi (+e_i)
            const double to_face = s < 0.0 ? p[i] - b.box.lo_W[i] : b.box.hi_W[i] - p[i];
            if (to_face < depth) {
              depth = to_face;
              axis = i;
              sign = s;
            }
          }
        }
        n = sign * Eigen::Vector3d::Unit(axis);
        along = -depth;
      }
      c.h[k] = statics.clearance_m - along;
      c.grad[k] = -n;
    }
    keep_if_near();
  }
  // The floor: h = floor - z.
  if (std::isfinite(statics.floor_z_m)) {
    Constraint& c = next(kFloorKey, true, 0.0);
    for (int k = 1; k <= N; ++k) {
      c.h[k] = statics.floor_z_m - x_[k][2];
      c.grad[k] = -Eigen::Vector3d::UnitZ();
    }
    keep_if_near();
  }
}

bool Nmpc::SolveBoxQp(int* iterations) {
  // Projected Newton (Bertsekas 1982) for min 0.5 d'Hd + g'd s.t. lo <= d <= hi, H > 0.
  const int n = nv_;
  d_ = lo_.cwiseMax(0.0).cwiseMin(hi_);
  auto objective = [&](const Eigen::VectorXd& x) {
    rhs_.noalias() = H_ * x;
    return 0.5 * x.dot(rhs_) + g_.dot(x);
  };
  constexpr double kBoundTol = 1e-12;
  int it = 0;
  for (; it < options_.max_qp_iterations; ++it) {
    grad_.noalias() = H_ * d_;
    grad_ += g_;
    // Bertsekas' epsilon-active set: variables within eps of a bound that the gradient pushes
    // outward are fixed, eps = min(1e-3, |d - P(d - grad)|), which identifies the active set
    // in few iterations instead of creeping towards the bounds.
    double w = 0.0;
    for (int i = 0; i < n; ++i) {
      w = std::max(w, std::abs(d_[i] - std::clamp(d_[i] - grad_[i], lo_[i], hi_[i])));
    }
    const double eps = std::min(1e-3, w);
    free_.clear();
    for (int i = 0; i < n; ++i) {
      const bool at_lo = d_[i] <= lo_[i] + std::max(eps, kBoundTol) && grad_[i] > 0.0;
      const bool at_hi = d_[i] >= hi_[i] - std::max(eps, kBoundTol) && grad_[i] < 0.0;
      if (!at_lo && !at_hi) free_.push_back(i);
    }
    const int nf = static_cast<int>(free_.size());
    if (nf == 0) break;
    double max_free_grad = 0.0;
    for (int a = 0; a < nf; ++a) max_free_grad = std::max(max_free_grad, std::abs(grad_[free_[a]]));
    if (max_free_grad < 1e-10) break;  // KKT: free gradient zero, bound ones point outward

    for (int a = 0; a < nf; ++a) {
      for (int b = 0; b <= a; ++b) Hff_(a, b) = H_(free_[a], free_[b]);
      step_[a] = -grad_[free_[a]];
    }
    Eigen::Ref<Eigen::MatrixXd> hff = Hff_.topLeftCorner(nf, nf);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(hff);
    if (llt.info() != Eigen::Success) return false;
    llt.solveInPlace(step_.head(nf));

    // Armijo search along the projection arc.
    const double f0 = objective(d_);
    double t = 1.0;
    bool accepted = false;
    bool clamped = false;
    for (int ls = 0; ls < 30; ++ls) {
      trial_ = d_;
      clamped = false;
      // Fixed variables go onto their bound (Bertsekas' projection arc for the eps-active set).
      for (int i = 0, a = 0; i < n; ++i) {
        if (a < nf && free_[a] == i) {
          ++a;
        } else {
          trial_[i] = grad_[i] > 0.0 ? lo_[i] : hi_[i];
        }
      }
      for (int a = 0; a < nf; ++a) {
        const int i = free_[a];
        const double v = d_[i] + t * step_[a];
        trial_[i] = std::clamp(v, lo_[i], hi_[i]);
        clamped = clamped || trial_[i] != v;
      }
      const double f1 = objective(trial_);
      if (f1 <= f0 + 1e-4 * grad_.dot(trial_ - d_)) {
        accepted = true;
        break;
      }
      t *= 0.5;
    }
    if (!accepted) break;  // no further decrease possible at machine precision
    const double move = (trial_ - d_).lpNorm<Eigen::Infinity>();
    d_.swap(trial_);
    if (move < 1e-12) break;
    if (t == 1.0 && !clamped) {
      // Exact minimiser on the free set; done if the fixed variables still push outward.
      grad_.noalias() = H_ * d_;
      grad_ += g_;
      bool kkt = true;
      for (int i = 0; i < n && kkt; ++i) {
        if (d_[i] <= lo_[i] + kBoundTol) {
          kkt = grad_[i] >= -1e-9;
        } else if (d_[i] >= hi_[i] - kBoundTol) {
          kkt = grad_[i] <= 1e-9;
        }
      }
      if (kkt) {
        ++it;
        break;
      }
    }
  }
  *iterations = it;
  return d_.allFinite();
}

bool Nmpc::SolveHardQp(bool with_agents, int* iterations) {
  const int N = n_;
  int rows = 0;
  for (size_t j = 0; j < num_constraints_; ++j) {
    if (with_agents || constraints_[j].is_static) rows += N;
  }
  const int m = 2 * nv_ + rows;
  C_.setZero(m, nv_);
  cd_.resize(m);
  for (int i = 0; i < nv_; ++i) {
    C_(2 * i, i) = 1.0;  // d_i >= lo_i
    cd_[2 * i] = lo_[i];
    C_(2 * i + 1, i) = -1.0;  // -d_i >= -hi_i
    cd_[2 * i + 1] = -hi_[i];
  }
  // h_k + grad' dp_k <= 0 with dp_k = sum_i G_{k,i}[0:3] du_i  ->  -grad' G du >= h_k.
  int row = 2 * nv_;
  for (size_t j = 0; j < num_constraints_; ++j) {
    const Constraint& c = constraints_[j];
    if (!with_agents && !c.is_static) continue;
    for (int k = 1; k <= N; ++k, ++row) {
      for (int i = 0; i < k; ++i) {
        C_.block<1, 3>(row, kNu * i).noalias() =
            -c.grad[k].transpose() * G_[static_cast<size_t>(k - 1) * N + i].topRows<3>();
      }
      cd_[row] = c.h[k];
    }
  }
  const DenseQp::Status st =
      dense_qp_.Solve(H_, g_, C_, cd_, 4 * options_.max_qp_iterations, &d_, iterations);
  return st == DenseQp::Status::kOptimal && d_.allFinite();
}

bool Nmpc::Solve(const StateVector& x0, double yaw, const Eigen::Vector3d& f_mps2,
                 const Eigen::Matrix3Xd& p_ref, const Eigen::Matrix3Xd& v_ref,
                 const std::vector<NmpcObstacle>& obstacles, const NmpcStatic& statics,
                 const InputVector& u_prev, double elapsed_s, NmpcResult* result) {
  *result = NmpcResult();
  const int N = n_;
  const double dt = options_.node_dt_s;
  if (inject_failures_ > 0) {
    --inject_failures_;
    Reset();
    return false;
  }
  if (!x0.allFinite() || !f_mps2.allFinite() || !std::isfinite(yaw) || p_ref.cols() != N + 1 ||
      v_ref.cols() != N + 1 || !p_ref.allFinite() || !v_ref.allFinite() || !u_prev.allFinite() ||
      !std::isfinite(statics.clearance_m) || std::isnan(statics.floor_z_m) ||
      statics.floor_z_m == std::numeric_limits<double>::infinity()) {
    Reset();
    return false;
  }

  // Equilibrium inputs/attitudes along the reference (a_des from the reference velocity).
  for (int k = 0; k <= N; ++k) {
    const int k1 = std::min(k + 1, N);
    const Eigen::Vector3d a_des = k < N ? Eigen::Vector3d((v_ref.col(k1) - v_ref.col(k)) / dt)
                                        : Eigen::Vector3d::Zero();
    double r = 0.0, p = 0.0;
    const InputVector ue = EquilibriumInput(params_, a_des, v_ref.col(k), yaw, f_mps2, &r, &p);
    if (k < N) u_eq_[k] = ue;
    att_eq_[k] << r, p;
  }

  // Warm start: shift the previous inputs and multipliers by the elapsed time.
  for (auto& m : multipliers_) m.seen = false;
  if (!warm_) {
    for (int k = 0; k < N; ++k) u_[k] = u_eq_[k];
    multipliers_.clear();
  } else {
    const double shift = std::clamp(elapsed_s / dt, 0.0, static_cast<double>(N));
    auto shifted = [&](auto& seq, int k) {
      const double pos = k + shift;
      const int i0 = std::min(static_cast<int>(pos), N - 1);
      const int i1 = std::min(i0 + 1, N - 1);
      const double w = std::clamp(pos - i0, 0.0, 1.0);
      return (1.0 - w) * seq[i0] + w * seq[i1];
    };
    for (int k = 0; k < N; ++k) {
      const InputVector v = shifted(u_, k);
      u_[k] = v;  // in order: index k reads k.. only
    }
    for (auto& m : multipliers_) {
      for (int k = 0; k < N; ++k) m.lambda[k] = shifted(m.lambda, k);
    }
  }
  ClampInputs();
  for (const auto& ob : obstacles) MultipliersFor(kAgentKey | ob.id).seen = true;
  for (const auto& b : statics.boxes) MultipliersFor(kBoxKey | b.id).seen = true;
  if (std::isfinite(statics.floor_z_m)) MultipliersFor(kFloorKey).seen = true;
  multipliers_.erase(std::remove_if(multipliers_.begin(), multipliers_.end(),
                                    [](const Multipliers& m) { return !m.seen; }),
                     multipliers_.end());

  const double rho = options_.obstacle_penalty;
  const Eigen::Vector3d wp = options_.q_position, wv = options_.q_velocity;
  const Eigen::Vector2d wa = options_.q_attitude;
  const Eigen::Vector3d R = options_.r_input, Rd = options_.r_input_rate;
  int qp_total = 0;
  bool agents_yield = false;  // the last QP had the statics hard and the agents yielding

  for (int sqp = 0; sqp < options_.sqp_iterations; ++sqp) {
    Rollout(x0, yaw, f_mps2, true);
    BuildConstraints(obstacles, statics);

    // Builds the condensed QP (H_, g_, lo_, hi_); the agents' (penalise_agents) and the static
    // (penalise_static) constraints as augmented-Lagrangian terms in the cost.
    // yield_agents: the agents' penalty without their multipliers (see below).
    auto build = [&](bool penalise_agents, bool penalise_static, bool yield_agents = false) {
      // Per-node Gauss-Newton quadratic of the state residuals.
      for (int k = 1; k <= N; ++k) {
        const double w = k == N ? options_.terminal_weight_factor : 1.0;
        StateMatrix& Qk = Q_[k];
        StateVector& qk = q_[k];
        Qk.setZero();
        qk.setZero();
        for (int i = 0; i < 3; ++i) {
          Qk(i, i) = w * wp[i];
          qk[i] = w * wp[i] * (x_[k][i] - p_ref(i, k));
          Qk(3 + i, 3 + i) = w * wv[i];
          qk[3 + i] = w * wv[i] * (x_[k][3 + i] - v_ref(i, k));
        }
        for (int i = 0; i < 2; ++i) {
          Qk(6 + i, 6 + i) = w * wa[i];
          qk[6 + i] = w * wa[i] * (x_[k][6 + i] - att_eq_[k][i]);
        }
        for (size_t j = 0; j < num_constraints_; ++j) {
          const Constraint& c = constraints_[j];
          if (!(c.is_static ? penalise_static : penalise_agents)) continue;
          const Multipliers& m = MultipliersFor(c.key);
          const double lambda = yield_agents && !c.is_static ? 0.0 : m.lambda[k - 1];
          const double psi = c.h[k] + lambda / rho;
          if (psi > 0.0) {
            Qk.topLeftCorner<3, 3>().noalias() += rho * c.grad[k] * c.grad[k].transpose();
            qk.head<3>() += rho * psi * c.grad[k];
          }
        }
      }

      // Backward recursion P_k = Q_k + A_k' P_{k+1} A_k, s_k = q_k + A_k' s_{k+1}.
      P_[N] = Q_[N];
      s_[N] = q_[N];
      for (int k = N - 1; k >= 1; --k) {
        P_[k].noalias() = A_[k].transpose() * P_[k + 1] * A_[k];
        P_[k] += Q_[k];
        s_[k].noalias() = A_[k].transpose() * s_[k + 1];
        s_[k] += q_[k];
      }
      // Forward sensitivities G_{k+1,j} = A_k G_{k,j}, G_{j+1,j} = B_j.
      for (int k = 0; k < N; ++k) {
        G_[static_cast<size_t>(k) * N + k] = B_[k];
        if (k + 1 < N) {
          for (int j = 0; j <= k; ++j) {
            G_[static_cast<size_t>(k + 1) * N + j].noalias() =
                A_[k + 1] * G_[static_cast<size_t>(k) * N + j];
          }
        }
      }
      // Condensed Hessian H_ij = B_i' P_{i+1} G_{i+1,j} (j <= i), gradient g_i = B_i' s_{i+1}.
      for (int i = 0; i < N; ++i) {
        const Eigen::Matrix<double, kNu, kNx> BtP = B_[i].transpose() * P_[i + 1];
        for (int j = 0; j <= i; ++j) {
          const Eigen::Matrix3d blk = BtP * G_[static_cast<size_t>(i) * N + j];
          H_.block<3, 3>(kNu * i, kNu * j) = blk;
          if (j != i) H_.block<3, 3>(kNu * j, kNu * i) = blk.transpose();
        }
        g_.segment<3>(kNu * i).noalias() = B_[i].transpose() * s_[i + 1];
      }
      // Input cost and input-rate cost (block tridiagonal).
      for (int i = 0; i < N; ++i) {
        const InputVector& prev = i == 0 ? u_prev : u_[i - 1];
        for (int c = 0; c < kNu; ++c) {
          const int r = kNu * i + c;
          H_(r, r) += R[c] + Rd[c];
          g_[r] += R[c] * (u_[i][c] - u_eq_[i][c]) + Rd[c] * (u_[i][c] - prev[c]);
          if (i + 1 < N) {
            H_(r, r) += Rd[c];
            g_[r] -= Rd[c] * (u_[i + 1][c] - u_[i][c]);
            H_(r, r + kNu) -= Rd[c];
            H_(r + kNu, r) -= Rd[c];
          }
        }
      }
      for (int k = 0; k < N; ++k) {
        lo_.segment<3>(kNu * k) = input_lo_.segment<3>(kNu * k) - u_[k];
        hi_.segment<3>(kNu * k) = input_hi_.segment<3>(kNu * k) - u_[k];
      }
    };
    bool solved = false;
    int qp_it = 0;
    int in_qp = 0;
    for (size_t j = 0; j < num_constraints_; ++j) in_qp += constraints_[j].is_static ? 1 : 0;
    result->static_constraints = in_qp;
    const bool have_static = in_qp > 0;
    agents_yield = false;
    if (options_.hard_obstacle_constraints && num_constraints_ > 0) {
      // Hard: linearised constraints (and the bounds) in a general QP. If infeasible (e.g. an
      // agent already too close to escape by the next node), the static ones stay hard and the
      // agents become soft: an agent never pushes us into the ground or a mapped obstacle.
      build(false, false);
      if (H_.allFinite() && g_.allFinite()) solved = SolveHardQp(true, &qp_it);
      result->hard_constraints = solved;
      result->static_hard = solved && have_static;
      if (!solved && have_static && !obstacles.empty()) {
        // The agents give way: a plain penalty on their violation, without the multipliers,
        // which would wind up against a constraint that cannot hold and push the vehicle into
        // the hard static one at full authority (bang-bang commands seen at a drop box).
        agents_yield = true;
        build(true, false, true);
        if (H_.allFinite() && g_.allFinite()) solved = SolveHardQp(false, &qp_it);
        if (!solved) {
          // The agents' penalty and the static constraints cannot be reconciled in this QP (a
          // stiff multiplier against a hard floor can make it cycle): keep the static ones and
          // leave the agents out of this step rather than trade one collision for another.
          build(false, false);
          if (H_.allFinite() && g_.allFinite()) solved = SolveHardQp(false, &qp_it);
        }
        result->static_hard = solved;
      }
    }
    if (!solved) {
      // Everything soft (augmented Lagrangian) with the box QP.
      build(true, true);
      if (!H_.allFinite() || !g_.allFinite() || !SolveBoxQp(&qp_it)) {
        Reset();
        return false;
      }
    }
    qp_total += qp_it;
    for (int k = 0; k < N; ++k) u_[k] += d_.segment<3>(kNu * k);
    ClampInputs();  // round-off only
  }

  // Final rollout: predicted trajectory, cost, multiplier update (method of multipliers).
  Rollout(x0, yaw, f_mps2, false);
  BuildConstraints(obstacles, statics);
  double cost = 0.0;
  double min_dist = std::numeric_limits<double>::infinity();
  double min_static = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= N; ++k) {
    const double w = k == N ? options_.terminal_weight_factor : 1.0;
    for (int i = 0; i < 3; ++i) {
      cost += 0.5 * w * wp[i] * std::pow(x_[k][i] - p_ref(i, k), 2);
      cost += 0.5 * w * wv[i] * std::pow(x_[k][3 + i] - v_ref(i, k), 2);
    }
    for (int i = 0; i < 2; ++i) cost += 0.5 * w * wa[i] * std::pow(x_[k][6 + i] - att_eq_[k][i], 2);
    for (size_t j = 0; j < num_constraints_; ++j) {
      const Constraint& c = constraints_[j];
      Multipliers& m = MultipliersFor(c.key);
      const double h = c.h[k];
      const double psi = std::max(0.0, h + m.lambda[k - 1] / rho);
      cost += 0.5 * rho * psi * psi;
      m.lambda[k - 1] = agents_yield && !c.is_static
                            ? 0.0  // no windup while the agent gives way
                            : std::clamp(m.lambda[k - 1] + rho * h, 0.0, options_.max_multiplier);
      if (c.is_static) {
        min_static = std::min(min_static, -h);
      } else {
        min_dist = std::min(min_dist, c.distance_m - h);
      }
    }
  }
  for (int i = 0; i < N; ++i) {
    const InputVector& prev = i == 0 ? u_prev : u_[i - 1];
    cost += 0.5 * (R.cwiseProduct((u_[i] - u_eq_[i]).cwiseAbs2())).sum();
    cost += 0.5 * (Rd.cwiseProduct((u_[i] - prev).cwiseAbs2())).sum();
  }
  bool finite = std::isfinite(cost);
  for (int k = 0; k <= N && finite; ++k) finite = x_[k].allFinite();
  if (!finite) {
    Reset();
    return false;
  }
  warm_ = true;
  result->ok = true;
  result->u0 = u_[0];
  result->qp_iterations = qp_total;
  result->cost = cost;
  result->min_distance_m = min_dist;
  result->min_static_margin_m = min_static;
  return true;
}

}  // namespace magpie::control
