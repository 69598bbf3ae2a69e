// Multi-object tracker: paper, "Object Tracking Pipeline" step 7. One constant-velocity Kalman
// filter per object (state p_W = (x, y, z) and horizontal velocity v_W = (vx, vy), world ENU),
// detections associated with the Hungarian algorithm (hungarian.hpp) under a gate, tentative
// tracks confirmed after M hits in the last N updates, deleted after misses or a timeout.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace magpie::perception {

struct TrackerOptions {
  double accel_std_mps2 = 0.3;            // (0, 100] white horizontal acceleration noise [m/s^2]
  double z_std_m_per_sqrt_s = 0.05;       // [0, 100] vertical position random walk [m/sqrt(s)]
  double measurement_std_m = 0.05;        // (0, 100] detection std used when none is given [m]
  double initial_velocity_std_mps = 1.0;  // (0, 100] prior velocity std of a new track [m/s]
  bool use_mahalanobis = true;            // gate/cost: squared Mahalanobis distance of the
                                          // innovation; false: Euclidean distance [m]
  double gate_mahalanobis2 = 16.0;        // (0, 1e6] max squared Mahalanobis distance (chi2, 3 dof)
  double gate_distance_m = 1.0;           // (0, 1e3] max Euclidean innovation [m] (both modes)
  int confirm_hits = 3;                   // M in [1, N]: hits needed among the last N updates
  int confirm_window = 5;                 // N in [1, 64]
  int max_misses = 20;                    // [1, 10000] consecutive misses before deleting a track
  double max_coast_s = 3.0;               // (0, 1e4] time without a hit before deleting [s]

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct TrackerDetection {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // [m] world ENU
  std::string color;                              // only same-colour pairs associate
  // Position covariance [m^2]; zero matrix -> measurement_std_m^2 * I.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

enum class TrackState : std::uint8_t { kTentative = 0, kConfirmed };

struct Track {
  std::uint64_t id = 0;  // stable, unique, increasing from 1
  std::string color;     // colour of the detection that created it, kept for life
  TrackState state = TrackState::kTentative;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // [m]
  Eigen::Vector2d v_W = Eigen::Vector2d::Zero();  // horizontal velocity [m/s]
  Eigen::Matrix<double, 5, 5> covariance = Eigen::Matrix<double, 5, 5>::Zero();  // (x y z vx vy)
  std::int64_t stamp_ns = 0;     // time the state refers to
  std::int64_t last_hit_ns = 0;  // time of the last associated detection
  int hits = 0;                  // total associated detections
  int misses = 0;                // consecutive updates without a detection
  std::uint64_t history = 0;     // bit k set: hit k updates ago (for M of N)
};

struct TrackerStats {
  std::uint64_t updates = 0;
  std::uint64_t rejected_updates = 0;     // stamp earlier than the previous one
  std::uint64_t rejected_detections = 0;  // non-finite position/covariance, empty colour
  std::uint64_t tracks_created = 0;
  std::uint64_t tracks_confirmed = 0;
  std::uint64_t tracks_deleted = 0;
};

class Tracker {
public:
  explicit Tracker(const TrackerOptions& options = TrackerOptions());
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // Predicts every track to stamp_ns, associates, updates, confirms, deletes, creates.
  // assignment (optional) receives, per detection, the id of the track it updated or created
  // (0 if rejected). Returns false (nothing changed, counted) if stamp_ns goes backwards.
  bool Update(std::int64_t stamp_ns, const std::vector<TrackerDetection>& detections,
              std::vector<std::uint64_t>* assignment = nullptr);

  // All live tracks (tentative and confirmed), state at their last update.
  const std::vector<Track>& tracks() const { return tracks_; }
  // Confirmed tracks predicted to stamp_ns (for publishing between detections).
  std::vector<Track> ConfirmedAt(std::int64_t stamp_ns) const;
  const TrackerStats& stats() const { return stats_; }
  const TrackerOptions& options() const { return options_; }

private:
  void Predict(Track* track, std::int64_t stamp_ns) const;

  TrackerOptions options_;
  std::string error_;
  std::vector<Track> tracks_;
  std::uint64_t next_id_ = 1;
  std::int64_t last_stamp_ns_ = 0;
  bool has_stamp_ = false;
  TrackerStats stats_;
};

}  // namespace magpie::perception
