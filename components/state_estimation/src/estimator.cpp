// Estimator: buffering, delayed-measurement replay, supervision (gating, recovery, health).
#include "magpie/state_estimation/estimator.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "so3.hpp"

namespace magpie::estimation {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kNsToS = 1e-9;

double Seconds(int64_t ns) { return static_cast<double>(ns) * kNsToS; }
int64_t Nanos(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// Symmetric, finite, diagonal in [0, max_variance], positive semi-definite.
template <int N>
bool CovarianceOk(const Eigen::Matrix<double, N, N>& C, double max_variance) {
  if (!C.allFinite()) return false;
  const double scale = std::max(1.0, C.cwiseAbs().maxCoeff());
  if ((C - C.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  for (int i = 0; i < N; ++i) {
    if (C(i, i) < 0.0 || C(i, i) > max_variance) return false;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(C);
  return eig.eigenvalues().minCoeff() >= -1e-9 * scale;
}

// Adds to the diagonal so every variance is at least sigma_min^2 (receivers are optimistic).
template <int N>
void FloorDiagonal(double sigma_min, int first, int count, Eigen::Matrix<double, N, N>* C) {
  const double v_min = sigma_min * sigma_min;
  for (int i = first; i < first + count; ++i) {
    if ((*C)(i, i) < v_min) (*C)(i, i) = v_min;
  }
}

ImuSample Interpolate(const ImuSample& a, const ImuSample& b, int64_t t) {
  ImuSample out;
  out.stamp_ns = t;
  const int64_t span = b.stamp_ns - a.stamp_ns;
  const double alpha = span > 0 ? static_cast<double>(t - a.stamp_ns) / span : 1.0;
  out.f_B = (1.0 - alpha) * a.f_B + alpha * b.f_B;
  out.w_B = (1.0 - alpha) * a.w_B + alpha * b.w_B;
  return out;
}

}  // namespace

Estimator::Estimator(const EstimatorOptions& options) : options_(options) {
  const std::string error = options_.Validate();
  if (!error.empty()) throw std::invalid_argument(error);
  options_.q_BV.normalize();
}

void Estimator::Reject(Input input, RejectReason reason) {
  ++counters_.rejected[static_cast<int>(input)][static_cast<int>(reason)];
}

// ---------------------------------------------------------------------------------------------
// Inputs

std::optional<Estimate> Estimator::AddImu(const ImuSample& s) {
  if (!s.f_B.allFinite() || !s.w_B.allFinite()) {
    Reject(Input::kImu, RejectReason::kNonFinite);
    return std::nullopt;
  }
  if (s.f_B.norm() > options_.imu_max_accel || s.w_B.norm() > options_.imu_max_rate) {
    Reject(Input::kImu, RejectReason::kOutOfRange);
    return std::nullopt;
  }
  if (!nodes_.empty() && s.stamp_ns <= newest_imu_stamp()) {
    Reject(Input::kImu, RejectReason::kTimeBackwards);
    return std::nullopt;
  }
  ++counters_.accepted[static_cast<int>(Input::kImu)];
  if (!nodes_.empty() && Seconds(s.stamp_ns - newest_imu_stamp()) > options_.imu_restart_gap_s) {
    // Not integrated: start again from this sample (counters kept), as at start-up.
    Counters kept = counters_;
    ++kept.imu_gaps;
    ++kept.restarts;
    *this = Estimator(options_);
    counters_ = kept;
  }
  if (!nodes_.empty()) {
    const double dt = Seconds(s.stamp_ns - newest_imu_stamp());
    if (dt > options_.imu_max_gap_s) ++counters_.imu_gaps;
    last_imu_dt_s_ = std::min(dt, options_.imu_max_gap_s);
  }
  Node node;
  node.imu = s;
  nodes_.push_back(node);
  if (initialised_) {
    Rebuild(nodes_.size() - 2);
  } else {
    TryInitialise();
  }
  UpdateSupervision(s.stamp_ns);
  Trim();
  return GetEstimate();
}

bool Estimator::CheckMeasurementTime(Input input, int64_t stamp_ns) {
  if (!nodes_.empty() && stamp_ns > newest_imu_stamp() + Nanos(options_.max_future_s)) {
    Reject(input, RejectReason::kTooFarInFuture);
    return false;
  }
  if (initialised_) {
    if (stamp_ns <= init_stamp_ns_ || FindStartNode(stamp_ns) == nodes_.size()) {
      Reject(input, RejectReason::kTooOld);
      return false;
    }
  } else if (!nodes_.empty() && stamp_ns < nodes_.front().imu.stamp_ns) {
    Reject(input, RejectReason::kTooOld);
    return false;
  }
  return true;
}

bool Estimator::AddVio(const VioSample& s) {
  const bool finite =
      s.p_OB.allFinite() && s.q_OB.coeffs().allFinite() && s.pose_covariance.allFinite() &&
      (!s.has_velocity || (s.v_OB_O.allFinite() && s.velocity_covariance.allFinite()));
  if (!finite) {
    Reject(Input::kVio, RejectReason::kNonFinite);
    return false;
  }
  if (s.p_OB.norm() > options_.max_position_m ||
      (s.has_velocity && s.v_OB_O.norm() > options_.max_velocity_mps)) {
    Reject(Input::kVio, RejectReason::kOutOfRange);
    return false;
  }
  if (std::abs(s.q_OB.norm() - 1.0) > options_.quaternion_norm_tolerance) {
    Reject(Input::kVio, RejectReason::kBadQuaternion);
    return false;
  }
  if (!CovarianceOk<6>(s.pose_covariance, options_.max_variance) ||
      (s.has_velocity && !CovarianceOk<3>(s.velocity_covariance, options_.max_variance))) {
    Reject(Input::kVio, RejectReason::kBadCovariance);
    return false;
  }
  if (!CheckMeasurementTime(Input::kVio, s.stamp_ns)) return false;
  if (!last_vio_arrival_stamp_ns_ || s.stamp_ns > *last_vio_arrival_stamp_ns_) {
    last_vio_arrival_stamp_ns_ = s.stamp_ns;
  }
  Measurement m;
  m.stamp_ns = s.stamp_ns;
  m.kind = Kind::kVio;
  m.vio = s;
  m.vio.q_OB.normalize();
  m.vio_R = s.pose_covariance;
  FloorDiagonal<6>(options_.vio_min_position_sigma_m, 0, 3, &m.vio_R);
  FloorDiagonal<6>(options_.vio_min_rotation_sigma_rad, 3, 3, &m.vio_R);
  InsertMeasurement(std::move(m));
  return true;
}

bool Estimator::AddGnss(const GnssSample& s) {
  if (!s.p_WA.allFinite() || !s.covariance.allFinite()) {
    Reject(Input::kGnss, RejectReason::kNonFinite);
    return false;
  }
  if (s.p_WA.norm() > options_.max_position_m) {
    Reject(Input::kGnss, RejectReason::kOutOfRange);
    return false;
  }
  if (static_cast<int>(s.fix_type) < static_cast<int>(options_.gnss_min_fix_type) ||
      static_cast<int>(s.fix_type) > static_cast<int>(GnssFixType::kRtkFixed)) {
    Reject(Input::kGnss, RejectReason::kNoFix);
    return false;
  }
  if (!CovarianceOk<3>(s.covariance, options_.max_variance)) {
    Reject(Input::kGnss, RejectReason::kBadCovariance);
    return false;
  }
  if (!CheckMeasurementTime(Input::kGnss, s.stamp_ns)) return false;
  Measurement m;
  m.stamp_ns = s.stamp_ns;
  m.kind = Kind::kGnss;
  m.gnss = s;
  m.gnss_R = s.covariance;
  const double floor = s.fix_type == GnssFixType::kRtkFixed   ? options_.gnss_min_sigma_fixed_m
                       : s.fix_type == GnssFixType::kRtkFloat ? options_.gnss_min_sigma_float_m
                                                              : options_.gnss_min_sigma_single_m;
  FloorDiagonal<3>(floor, 0, 3, &m.gnss_R);
  InsertMeasurement(std::move(m));
  return true;
}

bool Estimator::AddMag(const MagSample& s) {
  if (!s.m_B.allFinite()) {
    Reject(Input::kMag, RejectReason::kNonFinite);
    return false;
  }
  const double norm = s.m_B.norm();
  if (!(norm > 1e-12) || norm > 1e6) {
    Reject(Input::kMag, RejectReason::kOutOfRange);
    return false;
  }
  if (!CheckMeasurementTime(Input::kMag, s.stamp_ns)) return false;
  Measurement m;
  m.stamp_ns = s.stamp_ns;
  m.kind = Kind::kMag;
  m.mag = s;
  InsertMeasurement(std::move(m));
  return true;
}

void Estimator::InsertMeasurement(Measurement m) {
  m.seq = next_seq_++;
  const int64_t stamp = m.stamp_ns;
  // Order by (stamp, kind): measurements sharing a stamp are then fused in the same order
  // whatever order they arrived in, so a late run reproduces a prompt one exactly (EKF
  // sequential updates do not commute in the weakly observable directions).
  const auto kind = static_cast<int>(m.kind);
  auto it = std::upper_bound(log_.begin(), log_.end(), std::make_pair(stamp, kind),
                             [](const std::pair<int64_t, int>& key, const Measurement& e) {
                               return key < std::make_pair(e.stamp_ns, static_cast<int>(e.kind));
                             });
  log_.insert(it, std::move(m));
  if (!initialised_) {
    TryInitialise();
    return;
  }
  if (stamp > newest_imu_stamp()) return;  // applied when the IMU reaches it
  const size_t start = FindStartNode(stamp);
  if (start + 1 < nodes_.size()) {
    if (start + 2 < nodes_.size()) ++counters_.repropagations;
    Rebuild(start);
  }
}

// ---------------------------------------------------------------------------------------------
// Buffer

size_t Estimator::FindStartNode(int64_t stamp_ns) const {
  // Last node with stamp < stamp_ns.
  auto it = std::lower_bound(nodes_.begin(), nodes_.end(), stamp_ns,
                             [](const Node& n, int64_t t) { return n.imu.stamp_ns < t; });
  if (it == nodes_.begin()) return nodes_.size();
  --it;
  if (!it->has_state) return nodes_.size();
  return static_cast<size_t>(it - nodes_.begin());
}

void Estimator::PropagateBetween(size_t i, int64_t t0, int64_t t1, NominalState* x,
                                 StateCovariance* P) const {
  const ImuSample& a = nodes_[i].imu;
  const ImuSample& b = nodes_[i + 1].imu;
  const ImuSample s0 = Interpolate(a, b, t0);
  const ImuSample s1 = Interpolate(a, b, t1);
  const Vector3d f = 0.5 * (s0.f_B + s1.f_B);
  const Vector3d w = 0.5 * (s0.w_B + s1.w_B);
  // Long gaps are integrated in sub-steps so the linearisation stays valid.
  const double total = Seconds(t1 - t0);
  const int steps = std::max(1, static_cast<int>(std::ceil(total / options_.imu_max_gap_s)));
  for (int k = 0; k < steps; ++k) ekf::Propagate(options_, f, w, total / steps, x, P);
}

void Estimator::Rebuild(size_t start) {
  auto it = std::upper_bound(log_.begin(), log_.end(), nodes_[start].imu.stamp_ns,
                             [](int64_t t, const Measurement& e) { return t < e.stamp_ns; });
  NominalState x = nodes_[start].x;
  StateCovariance P = nodes_[start].P;
  for (size_t i = start; i + 1 < nodes_.size(); ++i) {
    int64_t t = nodes_[i].imu.stamp_ns;
    const int64_t t_next = nodes_[i + 1].imu.stamp_ns;
    for (; it != log_.end() && it->stamp_ns <= t_next; ++it) {
      if (it->stamp_ns > t) {
        PropagateBetween(i, t, it->stamp_ns, &x, &P);
        t = it->stamp_ns;
      }
      const Vector3d w_B = nodes_[i + 1].imu.w_B - x.gyro_bias_B;
      ApplyMeasurement(&*it, w_B, &x, &P);
    }
    if (t < t_next) PropagateBetween(i, t, t_next, &x, &P);
    nodes_[i + 1].x = x;
    nodes_[i + 1].P = P;
    nodes_[i + 1].has_state = true;
  }
}

void Estimator::Trim() {
  const int64_t horizon = newest_imu_stamp() - Nanos(options_.buffer_duration_s);
  while (nodes_.size() > 2 && nodes_[1].imu.stamp_ns <= horizon) nodes_.pop_front();
  const int64_t oldest = nodes_.empty() ? 0 : nodes_.front().imu.stamp_ns;
  while (!log_.empty() && log_.front().stamp_ns <= oldest) {
    const Measurement& m = log_.front();
    if (!initialised_ && m.decision == Decision::kUndecided) {
      const Input input = m.kind == Kind::kVio    ? Input::kVio
                          : m.kind == Kind::kGnss ? Input::kGnss
                                                  : Input::kMag;
      ++counters_.ignored_before_init[static_cast<int>(input)];
    }
    log_.pop_front();
  }
}

// ---------------------------------------------------------------------------------------------
// Measurement decisions (made once, at first application; replays repeat them)

void Estimator::ApplyMeasurement(Measurement* m, const Vector3d& w_B, NominalState* x,
                                 StateCovariance* P) {
  if (m->decision == Decision::kUndecided) {
    switch (m->kind) {
      case Kind::kGnss:
        DecideGnss(m, *x, *P);
        break;
      case Kind::kVio:
        DecideVio(m, w_B, *x, *P);
        break;
      case Kind::kMag: {
        if (!options_.mag_update_enabled) {
          m->decision = Decision::kSkip;
          break;
        }
        NominalState xc = *x;
        StateCovariance Pc = *P;
        const ekf::UpdateResult r =
            ekf::UpdateMagHeading(options_, m->mag.m_B, options_.mag_gate_chi2, false, &xc, &Pc);
        if (r.singular) {
          Reject(Input::kMag, RejectReason::kOutOfRange);
          m->decision = Decision::kSkip;
        } else if (r.gated) {
          Reject(Input::kMag, RejectReason::kGated);
          m->decision = Decision::kSkip;
        } else {
          ++counters_.accepted[static_cast<int>(Input::kMag)];
          m->decision = Decision::kFuse;
        }
        break;
      }
    }
  }
  switch (m->decision) {
    case Decision::kUndecided:
    case Decision::kSkip:
      return;
    case Decision::kAnchor:
      ekf::AnchorVio(options_, m->vio, m->vio_R, x, P);
      return;
    case Decision::kRecover:
    case Decision::kRecoverDrift: {
      // Persistent GNSS offset: the estimate (and the VIO frame position tied to it) is what is
      // wrong. Forget their position knowledge, keep everything else, then fuse the fix.
      // Drift (the estimate running away from consistent fixes): forget the velocity knowledge
      // too and correct the velocity by the innovation's rate of change.
      const bool drift = m->decision == Decision::kRecoverDrift;
      const Vector3d r = m->gnss.p_WA - (x->p_WB + x->q_WB * options_.p_BA);
      Matrix3d reset = m->gnss_R;
      reset.diagonal() += r.cwiseAbs2();
      for (int idx : {kIdxP, kIdxPo, kIdxV}) {
        if (idx == kIdxV && !drift) continue;
        P->middleRows<3>(idx).setZero();
        P->middleCols<3>(idx).setZero();
      }
      P->block<3, 3>(kIdxP, kIdxP) = reset;
      P->block<3, 3>(kIdxPo, kIdxPo) = reset;
      if (drift) {
        Matrix3d reset_v = Matrix3d::Identity() * std::pow(options_.init_velocity_sigma, 2);
        reset_v.diagonal() += m->drift_velocity_W.cwiseAbs2();
        P->block<3, 3>(kIdxV, kIdxV) = reset_v;
        x->v_WB_W += m->drift_velocity_W;
      }
      ekf::UpdateGnss(options_, m->gnss.p_WA, m->gnss_R, 0.0, true, x, P);
      return;
    }
    case Decision::kFuse:
      switch (m->kind) {
        case Kind::kGnss:
          ekf::UpdateGnss(options_, m->gnss.p_WA, m->gnss_R, 0.0, true, x, P);
          return;
        case Kind::kVio:
          ekf::UpdateVio(options_, m->vio, m->vio_R, w_B, 0.0, true, x, P);
          return;
        case Kind::kMag:
          ekf::UpdateMagHeading(options_, m->mag.m_B, 0.0, true, x, P);
          return;
      }
  }
}

void Estimator::DecideGnss(Measurement* m, const NominalState& x, const StateCovariance& P) {
  NominalState xc = x;
  StateCovariance Pc = P;
  const ekf::UpdateResult r =
      ekf::UpdateGnss(options_, m->gnss.p_WA, m->gnss_R, options_.gnss_gate_chi2, false, &xc, &Pc);
  const auto accept = [&](Decision d) {
    m->decision = d;
    ++counters_.accepted[static_cast<int>(Input::kGnss)];
    if (!last_gnss_fused_ns_ || m->stamp_ns > *last_gnss_fused_ns_) {
      last_gnss_fused_ns_ = m->stamp_ns;
    }
    gnss_rejected_innovations_.clear();
    gnss_reject_since_ns_.reset();
  };
  if (r.singular) {
    Reject(Input::kGnss, RejectReason::kBadCovariance);
    m->decision = Decision::kSkip;
    return;
  }
  if (!r.gated) {
    accept(Decision::kFuse);
    return;
  }
  // Gated. Track the start of the continuous rejection period and the innovations of its last
  // gnss_recovery_time_s.
  const Vector3d innovation = m->gnss.p_WA - (x.p_WB + x.q_WB * options_.p_BA);
  const int64_t window = Nanos(options_.gnss_recovery_time_s);
  if (!gnss_reject_since_ns_ || m->stamp_ns < *gnss_reject_since_ns_) {
    gnss_reject_since_ns_ = m->stamp_ns;
  }
  gnss_rejected_innovations_.emplace_back(m->stamp_ns, innovation);
  while (!gnss_rejected_innovations_.empty() &&
         gnss_rejected_innovations_.front().first < m->stamp_ns - window) {
    gnss_rejected_innovations_.pop_front();
  }
  Vector3d mean = Vector3d::Zero();
  for (const auto& entry : gnss_rejected_innovations_) mean += entry.second;
  const int n = static_cast<int>(gnss_rejected_innovations_.size());
  mean /= std::max(1, n);
  double spread = 0.0;
  for (const auto& entry : gnss_rejected_innovations_) {
    spread = std::max(spread, (entry.second - mean).norm());
  }
  if (m->stamp_ns - *gnss_reject_since_ns_ >= window && n >= 3 &&
      spread <= options_.gnss_recovery_max_spread_m) {
    ++counters_.gnss_recoveries;
    accept(Decision::kRecover);
    return;
  }
  // The estimate itself running away (e.g. a shock the IMU clipped left a velocity error, and
  // without VIO nothing corrects it): the innovations are then not constant but follow a smooth
  // curve. Fit innovation(t) = a + b t + c t^2 per axis over the window; if the fixes agree with
  // that curve within the spread bound, the estimate is wrong in position and velocity: recover
  // both (gnss_drift_recoveries). A scattering multipath does not fit a smooth curve.
  if (m->stamp_ns - *gnss_reject_since_ns_ >= window && n >= 6) {
    Eigen::Matrix<double, Eigen::Dynamic, 3> A(n, 3);
    Eigen::Matrix<double, Eigen::Dynamic, 3> Y(n, 3);
    const double t0 = static_cast<double>(m->stamp_ns);
    for (int i = 0; i < n; ++i) {
      const double t = (static_cast<double>(gnss_rejected_innovations_[i].first) - t0) * 1e-9;
      A.row(i) << 1.0, t, t * t;
      Y.row(i) = gnss_rejected_innovations_[i].second.transpose();
    }
    const Eigen::Matrix3d AtA = A.transpose() * A;
    const Eigen::Matrix3d coeff = AtA.ldlt().solve(A.transpose() * Y);  // rows: a, b, c
    const double fit_spread = (Y - A * coeff).rowwise().norm().maxCoeff();
    if (coeff.allFinite() && fit_spread <= options_.gnss_recovery_max_spread_m) {
      ++counters_.gnss_recoveries;
      ++counters_.gnss_drift_recoveries;
      m->drift_velocity_W = coeff.row(1).transpose();  // d(innovation)/dt at the newest fix
      accept(Decision::kRecoverDrift);
      return;
    }
  }
  Reject(Input::kGnss, RejectReason::kGated);
  m->decision = Decision::kSkip;
}

void Estimator::DecideVio(Measurement* m, const Vector3d& w_B, const NominalState& x,
                          const StateCovariance& P) {
  const auto anchor = [&]() {
    m->decision = Decision::kAnchor;
    ++counters_.vio_reanchors;
  };
  if (vio_status_ == VioStatus::kNotAnchored) {
    anchor();
    ++counters_.accepted[static_cast<int>(Input::kVio)];
    vio_nis_window_.clear();
    if (vio_needs_probation_) {
      vio_status_ = VioStatus::kProbation;
      vio_probation_start_ns_ = m->stamp_ns;
    } else {
      vio_status_ = VioStatus::kOk;
      last_vio_fused_ns_ = m->stamp_ns;
    }
    return;
  }
  NominalState xc = x;
  StateCovariance Pc = P;
  const ekf::UpdateResult r =
      ekf::UpdateVio(options_, m->vio, m->vio_R, w_B, options_.vio_gate_chi2, false, &xc, &Pc);
  const bool bad = r.gated || r.singular;
  if (vio_status_ == VioStatus::kProbation) {
    Reject(Input::kVio, RejectReason::kVioUnhealthy);
    if (bad) {
      anchor();  // still inconsistent: restart the probation from this sample
      vio_probation_start_ns_ = m->stamp_ns;
      return;
    }
    if (m->stamp_ns - vio_probation_start_ns_ >= Nanos(options_.vio_recovery_s)) {
      // Consistent for long enough: fuse again (this sample is counted as unhealthy above
      // for the probation decision, and fused from the next one).
      vio_status_ = VioStatus::kOk;
      vio_needs_probation_ = false;
      last_vio_fused_ns_ = m->stamp_ns;
    }
    m->decision = Decision::kSkip;
    return;
  }
  // Nominal VIO: gate, then check consistency over the window.
  if (bad) {
    Reject(Input::kVio, r.singular ? RejectReason::kBadCovariance : RejectReason::kGated);
    m->decision = Decision::kSkip;
  } else {
    ++counters_.accepted[static_cast<int>(Input::kVio)];
    m->decision = Decision::kFuse;
    if (!last_vio_fused_ns_ || m->stamp_ns > *last_vio_fused_ns_) last_vio_fused_ns_ = m->stamp_ns;
  }
  vio_nis_window_.push_back({m->stamp_ns, r.nis / std::max(1, r.dof), bad});
  const int64_t horizon = m->stamp_ns - Nanos(options_.vio_window_s);
  while (!vio_nis_window_.empty() && vio_nis_window_.front().stamp_ns < horizon) {
    vio_nis_window_.pop_front();
  }
  if (static_cast<int>(vio_nis_window_.size()) < options_.vio_window_min_samples) return;
  double mean = 0.0;
  int gated = 0;
  for (const NisRecord& rec : vio_nis_window_) {
    mean += rec.nis_per_dof;
    gated += rec.gated ? 1 : 0;
  }
  mean /= static_cast<double>(vio_nis_window_.size());
  if (mean > options_.vio_divergence_nis_ratio ||
      2 * gated > static_cast<int>(vio_nis_window_.size())) {
    ++counters_.vio_failures;
    vio_status_ = VioStatus::kNotAnchored;
    vio_needs_probation_ = true;
    vio_nis_window_.clear();
  }
}

void Estimator::UpdateSupervision(int64_t now_ns) {
  if (vio_status_ != VioStatus::kNotAnchored && last_vio_arrival_stamp_ns_ &&
      now_ns - *last_vio_arrival_stamp_ns_ > Nanos(options_.vio_timeout_s)) {
    ++counters_.vio_timeouts;
    vio_status_ = VioStatus::kNotAnchored;
    vio_needs_probation_ = true;
    vio_nis_window_.clear();
  }
}

// ---------------------------------------------------------------------------------------------
// Initialisation

void Estimator::TryInitialise() {
  if (initialised_ || nodes_.size() < 2) return;
  const int64_t newest = newest_imu_stamp();
  for (Measurement& g : log_) {
    if (g.kind != Kind::kGnss || g.decision != Decision::kUndecided) continue;
    if (g.stamp_ns > newest) return;  // wait for the IMU to cover the fix
    const int64_t t = g.stamp_ns;
    const auto fail = [&]() {
      Reject(Input::kGnss, RejectReason::kInitFailed);
      g.decision = Decision::kSkip;
    };
    // Gravity direction from the mean specific force over the window before the fix.
    const int64_t window_start = t - Nanos(options_.init_accel_window_s);
    if (nodes_.front().imu.stamp_ns > window_start) {
      fail();
      continue;
    }
    Vector3d f_mean = Vector3d::Zero();
    Vector3d w_mean = Vector3d::Zero();
    int count = 0;
    for (const Node& n : nodes_) {
      if (n.imu.stamp_ns < window_start || n.imu.stamp_ns > t) continue;
      f_mean += n.imu.f_B;
      w_mean += n.imu.w_B;
      ++count;
    }
    if (count < 2) {
      fail();
      continue;
    }
    f_mean /= count;
    w_mean /= count;
    if (std::abs(f_mean.norm() - options_.gravity_mps2) > options_.init_max_accel_deviation ||
        w_mean.norm() > options_.init_max_rate) {
      fail();
      continue;
    }
    // Magnetometer direction: mean of the unit samples over the accelerometer window, once a
    // sample at or after the fix has arrived (so the result does not depend on arrival order);
    // after init_mag_max_age_s of waiting, whatever lies within that age of the fix.
    Vector3d m_sum = Vector3d::Zero();
    bool have_after = false;
    for (const Measurement& m : log_) {
      if (m.kind != Kind::kMag) continue;
      if (m.stamp_ns >= t) have_after = true;
      if (m.stamp_ns >= window_start && m.stamp_ns <= t) m_sum += m.mag.m_B.normalized();
    }
    const bool waited = newest - t >= Nanos(options_.init_mag_max_age_s);
    if (!have_after && !waited) return;  // the next magnetometer sample may still come
    if (m_sum.isZero()) {
      for (const Measurement& m : log_) {
        if (m.kind == Kind::kMag &&
            std::abs(m.stamp_ns - t) <= Nanos(options_.init_mag_max_age_s)) {
          m_sum += m.mag.m_B.normalized();
        }
      }
    }
    if (m_sum.isZero()) {
      fail();
      continue;
    }
    // Roll/pitch from gravity: static f_B = R_WB' [0 0 g].
    const double roll = std::atan2(f_mean.y(), f_mean.z());
    const double pitch = std::atan2(-f_mean.x(), std::hypot(f_mean.y(), f_mean.z()));
    const Matrix3d R_tilt =
        (Eigen::AngleAxisd(pitch, Vector3d::UnitY()) * Eigen::AngleAxisd(roll, Vector3d::UnitX()))
            .toRotationMatrix();
    const Vector3d m_tilt = R_tilt * m_sum;
    if (std::hypot(m_tilt.x(), m_tilt.y()) < options_.mag_min_horizontal * m_tilt.norm()) {
      fail();
      continue;
    }
    const double north =
        std::atan2(std::cos(options_.mag_declination_rad), std::sin(options_.mag_declination_rad));
    const double yaw = so3::WrapAngle(north - std::atan2(m_tilt.y(), m_tilt.x()));

    NominalState x;
    x.q_WB = Eigen::Quaterniond(so3::RotZ(yaw) * R_tilt).normalized();
    x.p_WB = g.gnss.p_WA - x.q_WB * options_.p_BA;
    StateCovariance P = StateCovariance::Zero();
    P.block<3, 3>(kIdxP, kIdxP) = g.gnss_R;
    P.block<3, 3>(kIdxV, kIdxV) = Matrix3d::Identity() * std::pow(options_.init_velocity_sigma, 2);
    P(kIdxTh + 0, kIdxTh + 0) = std::pow(options_.init_roll_pitch_sigma, 2);
    P(kIdxTh + 1, kIdxTh + 1) = std::pow(options_.init_roll_pitch_sigma, 2);
    P(kIdxTh + 2, kIdxTh + 2) = std::pow(options_.init_yaw_sigma, 2);
    P.block<3, 3>(kIdxBa, kIdxBa) =
        Matrix3d::Identity() * std::pow(options_.init_accel_bias_sigma, 2);
    P.block<3, 3>(kIdxBg, kIdxBg) =
        Matrix3d::Identity() * std::pow(options_.init_gyro_bias_sigma, 2);
    P.block<4, 4>(kIdxPo, kIdxPo).setIdentity();  // unanchored: decoupled until the first VIO

    g.decision = Decision::kSkip;
    ++counters_.accepted[static_cast<int>(Input::kGnss)];
    ++counters_.accepted[static_cast<int>(Input::kMag)];
    initialised_ = true;
    init_stamp_ns_ = t;
    last_gnss_fused_ns_ = t;

    // The state lives at t: give it to the node at t or insert an interpolated one.
    size_t i = 0;
    while (i + 1 < nodes_.size() && nodes_[i + 1].imu.stamp_ns <= t) ++i;
    if (nodes_[i].imu.stamp_ns != t) {
      Node init;
      init.imu = Interpolate(nodes_[i].imu, nodes_[i + 1].imu, t);
      nodes_.insert(nodes_.begin() + static_cast<std::ptrdiff_t>(i + 1), init);
      ++i;
    }
    nodes_.erase(nodes_.begin(), nodes_.begin() + static_cast<std::ptrdiff_t>(i));
    nodes_.front().x = x;
    nodes_.front().P = P;
    nodes_.front().has_state = true;
    while (!log_.empty() && log_.front().stamp_ns <= t) {
      const Measurement& m = log_.front();
      if (m.decision == Decision::kUndecided) {
        const Input input = m.kind == Kind::kVio    ? Input::kVio
                            : m.kind == Kind::kGnss ? Input::kGnss
                                                    : Input::kMag;
        ++counters_.ignored_before_init[static_cast<int>(input)];
      }
      log_.pop_front();
    }
    Rebuild(0);
    return;
  }
}

// ---------------------------------------------------------------------------------------------
// Outputs

Health Estimator::health() const {
  if (!initialised_) return Health::kNotInitialised;
  const int64_t now = newest_imu_stamp();
  const Node& node = nodes_.back();
  const double sigma_h = std::sqrt(std::max(node.P(kIdxP, kIdxP), node.P(kIdxP + 1, kIdxP + 1)));
  if (sigma_h > options_.max_position_sigma_m) return Health::kDegraded;
  const bool gnss_ok =
      last_gnss_fused_ns_ && now - *last_gnss_fused_ns_ <= Nanos(options_.gnss_timeout_s);
  const bool vio_ok = vio_status_ == VioStatus::kOk && last_vio_fused_ns_ &&
                      now - *last_vio_fused_ns_ <= Nanos(options_.vio_timeout_s);
  if (gnss_ok && vio_ok) return Health::kNominal;
  if (gnss_ok) return Health::kVioLost;
  if (vio_ok) return Health::kGnssLost;
  return Health::kDegraded;
}

Estimate Estimator::MakeEstimate(const Node& node, double dt_s) const {
  const NominalState& x = node.x;
  const StateCovariance& P = node.P;
  Estimate e;
  e.stamp_ns = node.imu.stamp_ns;
  e.p_WB = x.p_WB;
  e.v_WB_W = x.v_WB_W;
  e.q_WB = x.q_WB;
  const Matrix3d R = x.q_WB.toRotationMatrix();
  e.v_WB_B = R.transpose() * x.v_WB_W;
  e.w_B = node.imu.w_B - x.gyro_bias_B;
  e.accel_bias_B = x.accel_bias_B;
  e.gyro_bias_B = x.gyro_bias_B;
  e.pose_covariance.block<3, 3>(0, 0) = P.block<3, 3>(kIdxP, kIdxP);
  e.pose_covariance.block<3, 3>(0, 3) = P.block<3, 3>(kIdxP, kIdxTh);
  e.pose_covariance.block<3, 3>(3, 0) = P.block<3, 3>(kIdxTh, kIdxP);
  e.pose_covariance.block<3, 3>(3, 3) = P.block<3, 3>(kIdxTh, kIdxTh);
  // v_B = R' v_W with R = Exp(dth) R_hat: d v_B = R'(dv + [v_W]x dth);  w_B = w_m - b_g.
  Eigen::Matrix<double, 6, kStateDim> J = Eigen::Matrix<double, 6, kStateDim>::Zero();
  J.block<3, 3>(0, kIdxV) = R.transpose();
  J.block<3, 3>(0, kIdxTh) = R.transpose() * so3::Skew(x.v_WB_W);
  J.block<3, 3>(3, kIdxBg) = -Matrix3d::Identity();
  e.twist_covariance = J * P * J.transpose();
  const double gyro_var = options_.gyro_noise_density * options_.gyro_noise_density / dt_s;
  e.twist_covariance.block<3, 3>(3, 3) += Matrix3d::Identity() * gyro_var;
  e.health = health();
  return e;
}

std::optional<Estimate> Estimator::GetEstimate() const {
  if (!initialised_ || nodes_.empty() || !nodes_.back().has_state) return std::nullopt;
  return MakeEstimate(nodes_.back(), std::max(last_imu_dt_s_, 1e-4));
}

std::optional<Estimate> Estimator::EstimateAt(int64_t stamp_ns) const {
  if (!initialised_ || nodes_.empty() || stamp_ns > newest_imu_stamp()) return std::nullopt;
  if (stamp_ns == newest_imu_stamp()) return GetEstimate();
  const size_t i = FindStartNode(stamp_ns + 1);  // last node with stamp <= stamp_ns
  if (i + 1 >= nodes_.size()) return std::nullopt;
  Node node = nodes_[i];
  if (node.imu.stamp_ns < stamp_ns) {
    // Measurements in (node, stamp] are ignored here; they are at most one IMU period away.
    PropagateBetween(i, node.imu.stamp_ns, stamp_ns, &node.x, &node.P);
    node.imu = Interpolate(nodes_[i].imu, nodes_[i + 1].imu, stamp_ns);
  }
  Estimate e = MakeEstimate(node, std::max(last_imu_dt_s_, 1e-4));
  return e;
}

Estimator::VioFrame Estimator::vio_frame() const {
  VioFrame f;
  if (!initialised_ || vio_status_ == VioStatus::kNotAnchored) return f;
  f.anchored = true;
  f.p_WO = nodes_.back().x.p_WO;
  f.yaw_WO_rad = nodes_.back().x.yaw_WO_rad;
  return f;
}

std::optional<NominalState> Estimator::state() const {
  if (!initialised_) return std::nullopt;
  return nodes_.back().x;
}

std::optional<StateCovariance> Estimator::covariance() const {
  if (!initialised_) return std::nullopt;
  return nodes_.back().P;
}

}  // namespace magpie::estimation
