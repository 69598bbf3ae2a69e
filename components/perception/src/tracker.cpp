#include "magpie/perception/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "magpie/perception/hungarian.hpp"

namespace magpie::perception {
namespace {

using Matrix5d = Eigen::Matrix<double, 5, 5>;
using Vector5d = Eigen::Matrix<double, 5, 1>;
using Matrix35d = Eigen::Matrix<double, 3, 5>;

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

Matrix35d H() {
  Matrix35d h = Matrix35d::Zero();
  h(0, 0) = h(1, 1) = h(2, 2) = 1.0;
  return h;
}

int PopCount(std::uint64_t x) {
  int n = 0;
  for (; x != 0; x &= x - 1) ++n;
  return n;
}

}  // namespace

std::string TrackerOptions::Validate() const {
  if (!In(accel_std_mps2, 1e-9, 100.0)) {
    return "accel_std_mps2: " + Num(accel_std_mps2) + " expected in (0, 100]";
  }
  if (!In(z_std_m_per_sqrt_s, 0.0, 100.0)) {
    return "z_std_m_per_sqrt_s: " + Num(z_std_m_per_sqrt_s) + " expected in [0, 100]";
  }
  if (!In(measurement_std_m, 1e-9, 100.0)) {
    return "measurement_std_m: " + Num(measurement_std_m) + " expected in (0, 100]";
  }
  if (!In(initial_velocity_std_mps, 1e-9, 100.0)) {
    return "initial_velocity_std_mps: " + Num(initial_velocity_std_mps) + " expected in (0, 100]";
  }
  if (!In(gate_mahalanobis2, 1e-9, 1e6)) {
    return "gate_mahalanobis2: " + Num(gate_mahalanobis2) + " expected in (0, 1e6]";
  }
  if (!In(gate_distance_m, 1e-9, 1e3)) {
    return "gate_distance_m: " + Num(gate_distance_m) + " expected in (0, 1000]";
  }
  if (confirm_window < 1 || confirm_window > 64) {
    return "confirm_window: " + std::to_string(confirm_window) + " expected in [1, 64]";
  }
  if (confirm_hits < 1 || confirm_hits > confirm_window) {
    return "confirm_hits: " + std::to_string(confirm_hits) +
           " expected in [1, confirm_window=" + std::to_string(confirm_window) + "]";
  }
  if (max_misses < 1 || max_misses > 10000) {
    return "max_misses: " + std::to_string(max_misses) + " expected in [1, 10000]";
  }
  if (!In(max_coast_s, 1e-9, 1e4)) {
    return "max_coast_s: " + Num(max_coast_s) + " expected in (0, 10000]";
  }
  return "";
}

Tracker::Tracker(const TrackerOptions& options) : options_(options), error_(options.Validate()) {}

void Tracker::Predict(Track* t, std::int64_t stamp_ns) const {
  const double dt = 1e-9 * static_cast<double>(stamp_ns - t->stamp_ns);
  if (dt <= 0.0) return;
  // Constant velocity in x, y; random walk in z.
  Matrix5d f = Matrix5d::Identity();
  f(0, 3) = f(1, 4) = dt;
  Vector5d x;
  x << t->p_W, t->v_W;
  x = f * x;
  // Discrete white-acceleration noise: [dt^4/4 dt^3/2; dt^3/2 dt^2] * sigma_a^2 per axis.
  const double qa = options_.accel_std_mps2 * options_.accel_std_mps2;
  Matrix5d q = Matrix5d::Zero();
  for (int k = 0; k < 2; ++k) {
    q(k, k) = 0.25 * dt * dt * dt * dt * qa;
    q(k, 3 + k) = q(3 + k, k) = 0.5 * dt * dt * dt * qa;
    q(3 + k, 3 + k) = dt * dt * qa;
  }
  q(2, 2) = options_.z_std_m_per_sqrt_s * options_.z_std_m_per_sqrt_s * dt;
  t->covariance = f * t->covariance * f.transpose() + q;
  t->p_W = x.head<3>();
  t->v_W = x.tail<2>();
  t->stamp_ns = stamp_ns;
}

bool Tracker::Update(std::int64_t stamp_ns, const std::vector<TrackerDetection>& detections,
                     std::vector<std::uint64_t>* assignment) {
  if (!ok() || (has_stamp_ && stamp_ns < last_stamp_ns_)) {
    ++stats_.rejected_updates;
    return false;
  }
  has_stamp_ = true;
  last_stamp_ns_ = stamp_ns;
  ++stats_.updates;
  if (assignment != nullptr) assignment->assign(detections.size(), 0);

  // Valid detections and their measurement covariances.
  const double r_default = options_.measurement_std_m * options_.measurement_std_m;
  std::vector<int> valid;
  std::vector<Eigen::Matrix3d> r(detections.size());
  for (size_t j = 0; j < detections.size(); ++j) {
    const TrackerDetection& d = detections[j];
    r[j] = d.covariance.isZero(0.0) ? Eigen::Matrix3d(r_default * Eigen::Matrix3d::Identity())
                                    : d.covariance;
    const bool pd = r[j].allFinite() && r[j].llt().info() == Eigen::Success;
    if (!d.p_W.allFinite() || d.color.empty() || !pd) {
      ++stats_.rejected_detections;
      continue;
    }
    valid.push_back(static_cast<int>(j));
  }

  for (Track& t : tracks_) Predict(&t, stamp_ns);

  // Cost matrix over tracks x valid detections; different colours never associate.
  const Matrix35d h = H();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double max_cost =
      options_.use_mahalanobis ? options_.gate_mahalanobis2 : options_.gate_distance_m;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<long>(tracks_.size()),
                                                   static_cast<long>(valid.size()), kInf);
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    for (size_t k = 0; k < valid.size(); ++k) {
      const TrackerDetection& d = detections[static_cast<size_t>(valid[k])];
      if (d.color != t.color) continue;
      const Eigen::Vector3d y = d.p_W - t.p_W;
      if (y.norm() > options_.gate_distance_m) continue;
      if (options_.use_mahalanobis) {
        const Eigen::Matrix3d s =
            h * t.covariance * h.transpose() + r[static_cast<size_t>(valid[k])];
        const double d2 = y.dot(s.ldlt().solve(y));
        if (std::isfinite(d2) && d2 <= options_.gate_mahalanobis2) {
          cost(static_cast<long>(i), static_cast<long>(k)) = d2;
        }
      } else {
        cost(static_cast<long>(i), static_cast<long>(k)) = y.norm();
      }
    }
  }
  const std::vector<int> match = SolveGatedAssignment(cost, max_cost);

  std::vector<char> detection_used(valid.size(), 0);
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& t = tracks_[i];
    t.history <<= 1;
    const int k = match[i];
    if (k < 0) {
      ++t.misses;
      continue;
    }
    detection_used[static_cast<size_t>(k)] = 1;
    const size_t j = static_cast<size_t>(valid[static_cast<size_t>(k)]);
    // Kalman update with a position measurement.
    Vector5d x;
    x << t.p_W, t.v_W;
    const Eigen::Matrix3d s = h * t.covariance * h.transpose() + r[j];
    const Eigen::Matrix<double, 5, 3> gain = t.covariance * h.transpose() * s.inverse();
    x += gain * (detections[j].p_W - t.p_W);
    // Joseph form keeps the covariance symmetric positive definite.
    const Matrix5d ikh = Matrix5d::Identity() - gain * h;
    t.covariance = ikh * t.covariance * ikh.transpose() + gain * r[j] * gain.transpose();
    t.p_W = x.head<3>();
    t.v_W = x.tail<2>();
    t.history |= 1u;
    ++t.hits;
    t.misses = 0;
    t.last_hit_ns = stamp_ns;
    if (assignment != nullptr) (*assignment)[j] = t.id;
  }

  // Confirmation (M of N) and deletion.
  const std::uint64_t window_mask = options_.confirm_window >= 64
                                        ? ~std::uint64_t{0}
                                        : ((std::uint64_t{1} << options_.confirm_window) - 1);
  std::vector<Track> kept;
  kept.reserve(tracks_.size() + valid.size());
  for (Track& t : tracks_) {
    const int recent_hits = PopCount(t.history & window_mask);
    if (t.state == TrackState::kTentative && recent_hits >= options_.confirm_hits) {
      t.state = TrackState::kConfirmed;
      ++stats_.tracks_confirmed;
    }
    bool remove = false;
    if (t.state == TrackState::kTentative) {
      // Cannot reach M hits within the first N updates any more.
      remove = t.misses > options_.confirm_window - options_.confirm_hits;
    } else {
      remove = t.misses >= options_.max_misses ||
               1e-9 * static_cast<double>(stamp_ns - t.last_hit_ns) > options_.max_coast_s;
    }
    if (remove) {
      ++stats_.tracks_deleted;
    } else {
      kept.push_back(std::move(t));
    }
  }
  tracks_ = std::move(kept);

  // New tentative tracks from unassigned detections.
  const double v0 = options_.initial_velocity_std_mps * options_.initial_velocity_std_mps;
  for (size_t k = 0; k < valid.size(); ++k) {
    if (detection_used[k]) continue;
    const size_t j = static_cast<size_t>(valid[k]);
    Track t;
    t.id = next_id_++;
    t.color = detections[j].color;
    t.p_W = detections[j].p_W;
    t.v_W.setZero();
    t.covariance.setZero();
    t.covariance.topLeftCorner<3, 3>() = r[j];
    t.covariance(3, 3) = t.covariance(4, 4) = v0;
    t.stamp_ns = t.last_hit_ns = stamp_ns;
    t.hits = 1;
    t.history = 1;
    if (options_.confirm_hits <= 1) {
      t.state = TrackState::kConfirmed;
      ++stats_.tracks_confirmed;
    }
    ++stats_.tracks_created;
    if (assignment != nullptr) (*assignment)[j] = t.id;
    tracks_.push_back(std::move(t));
  }
  return true;
}

std::vector<Track> Tracker::ConfirmedAt(std::int64_t stamp_ns) const {
  std::vector<Track> out;
  for (const Track& t : tracks_) {
    if (t.state != TrackState::kConfirmed) continue;
    Track p = t;
    Predict(&p, stamp_ns);
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace magpie::perception
