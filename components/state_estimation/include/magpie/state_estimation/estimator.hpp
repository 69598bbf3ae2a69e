// Global error-state EKF fusing IMU, VIO odometry, RTK-GNSS and magnetometer heading.
//
// Usage: construct with valid options, then feed every sample as it arrives (any order for
// VIO/GNSS/magnetometer within Options::buffer_duration_s; IMU in stamp order). AddImu() returns
// the estimate at the IMU stamp once initialised (from the first GNSS fix, a magnetometer sample
// and the gravity direction). Late measurements are applied at their own stamp and the state is
// re-propagated to the newest IMU stamp. Rejected samples are counted, never applied.
// Not thread-safe: the caller (component adapter) serialises all calls.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <deque>
#include <optional>

#include "magpie/state_estimation/options.hpp"
#include "magpie/state_estimation/types.hpp"

namespace magpie::estimation {

// Error-state layout (global, i.e. world-frame, attitude error: R = Exp(dtheta) * R_hat).
inline constexpr int kIdxP = 0;    // p_WB [m]
inline constexpr int kIdxV = 3;    // v_WB_W [m/s]
inline constexpr int kIdxTh = 6;   // attitude error about W's axes [rad]
inline constexpr int kIdxBa = 9;   // accelerometer bias in B [m/s^2]
inline constexpr int kIdxBg = 12;  // gyroscope bias in B [rad/s]
inline constexpr int kIdxPo = 15;  // p_WO: VIO frame origin in W [m]
inline constexpr int kIdxYo = 18;  // yaw_WO: VIO frame yaw about W's z [rad]
inline constexpr int kStateDim = 19;

using StateCovariance = Eigen::Matrix<double, kStateDim, kStateDim>;

struct NominalState {
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d accel_bias_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_WO = Eigen::Vector3d::Zero();
  double yaw_WO_rad = 0.0;
};

// The stateless filter steps, exposed for the benchmark and unit tests.
namespace ekf {

// Propagates (x, P) over [t_from, t_to] with the mean of two IMU readings (ZOH on the mean).
void Propagate(const EstimatorOptions& options, const Eigen::Vector3d& f_B,
               const Eigen::Vector3d& w_B, double dt_s, NominalState* x, StateCovariance* P);

// Result of one Kalman measurement update.
struct UpdateResult {
  int dof = 0;            // measurement dimension
  double nis = 0.0;       // normalised innovation squared r' S^-1 r
  bool gated = false;     // nis > gate: not applied
  bool singular = false;  // S not positive definite: not applied
};

// GNSS antenna position update z = p_WB + R_WB p_BA. `apply=false` only computes the NIS.
// A gate_chi2 <= 0 disables gating.
UpdateResult UpdateGnss(const EstimatorOptions& options, const Eigen::Vector3d& p_WA,
                        const Eigen::Matrix3d& R, double gate_chi2, bool apply, NominalState* x,
                        StateCovariance* P);

// VIO pose (+ velocity) update through the O-to-W offset states.
// w_B is the bias-corrected body rate (for the velocity lever-arm term w x p_BV).
UpdateResult UpdateVio(const EstimatorOptions& options, const VioSample& z,
                       const Eigen::Matrix<double, 6, 6>& R_pose, const Eigen::Vector3d& w_B,
                       double gate_chi2, bool apply, NominalState* x, StateCovariance* P);

// Magnetometer heading update (1 DoF); returns singular=true when the field is too vertical.
UpdateResult UpdateMagHeading(const EstimatorOptions& options, const Eigen::Vector3d& m_B,
                              double gate_chi2, bool apply, NominalState* x, StateCovariance* P);

// (Re)initialises the VIO frame offset so that the sample `z` is matched exactly by the current
// state; its covariance and cross-covariance follow from first-order propagation of P and of
// the sample's covariance (so the offset is correlated with the state as it should be).
void AnchorVio(const EstimatorOptions& options, const VioSample& z,
               const Eigen::Matrix<double, 6, 6>& R_pose, NominalState* x, StateCovariance* P);

}  // namespace ekf

class Estimator {
public:
  // Throws std::invalid_argument with Options::Validate()'s message if the options are invalid.
  explicit Estimator(const EstimatorOptions& options);

  // Feeds one IMU sample. Returns the estimate at sample.stamp_ns when initialised.
  std::optional<Estimate> AddImu(const ImuSample& sample);
  // Feed measurements; return false if the sample was rejected on arrival (counted). A sample
  // that passes the arrival checks can still be gated later (also counted).
  bool AddVio(const VioSample& sample);
  bool AddGnss(const GnssSample& sample);
  bool AddMag(const MagSample& sample);

  bool initialised() const { return initialised_; }
  Health health() const;
  // Latest estimate (at the newest IMU stamp), nullopt before initialisation.
  std::optional<Estimate> GetEstimate() const;
  // Estimate at a past stamp inside the buffer (newest knowledge, i.e. including samples that
  // arrived after that stamp), e.g. the pose at an image's exposure time. nullopt outside.
  std::optional<Estimate> EstimateAt(int64_t stamp_ns) const;
  const Counters& counters() const { return counters_; }
  const EstimatorOptions& options() const { return options_; }

  // Current VIO frame offset (valid when anchored).
  struct VioFrame {
    bool anchored = false;
    Eigen::Vector3d p_WO = Eigen::Vector3d::Zero();
    double yaw_WO_rad = 0.0;
  };
  VioFrame vio_frame() const;
  // Full state and covariance at the newest IMU stamp (for tests and diagnostics).
  std::optional<NominalState> state() const;
  std::optional<StateCovariance> covariance() const;

private:
  enum class Kind : uint8_t { kVio, kGnss, kMag };
  enum class Decision : uint8_t {
    kUndecided,
    kFuse,     // apply the update
    kSkip,     // not applied (gated / probation / used for init); counted when decided
    kAnchor,   // VIO only: re-anchor the VIO frame offset on this sample
    kRecover,  // GNSS only: reset the position covariance, then apply
    kRecoverDrift,  // GNSS only: reset position and velocity (estimate running away), then apply
  };
  struct Measurement {
    int64_t stamp_ns = 0;
    uint64_t seq = 0;
    Kind kind = Kind::kGnss;
    Decision decision = Decision::kUndecided;
    VioSample vio;
    GnssSample gnss;
    MagSample mag;
    Eigen::Matrix<double, 6, 6> vio_R = Eigen::Matrix<double, 6, 6>::Zero();  // floored
    Eigen::Matrix3d gnss_R = Eigen::Matrix3d::Zero();                         // floored
    Eigen::Vector3d drift_velocity_W = Eigen::Vector3d::Zero();  // kRecoverDrift: velocity error
  };
  struct Node {
    ImuSample imu;  // the IMU sample at this node's stamp (interpolated for the init node)
    bool has_state = false;
    NominalState x;
    StateCovariance P = StateCovariance::Zero();
  };
  enum class VioStatus : uint8_t { kNotAnchored, kOk, kProbation };
  struct NisRecord {
    int64_t stamp_ns;
    double nis_per_dof;
    bool gated;
  };

  int64_t newest_imu_stamp() const { return nodes_.empty() ? 0 : nodes_.back().imu.stamp_ns; }
  void Reject(Input input, RejectReason reason);
  bool CheckMeasurementTime(Input input, int64_t stamp_ns);
  void InsertMeasurement(Measurement m);
  // Re-propagates nodes [start, end) onwards from nodes_[start] applying logged measurements.
  void Rebuild(size_t start);
  // Propagates (x, P) from t0 to t1 (t0 < t1) with the IMU nodes i (stamp <= t0) and i + 1.
  void PropagateBetween(size_t i, int64_t t0, int64_t t1, NominalState* x,
                        StateCovariance* P) const;
  void ApplyMeasurement(Measurement* m, const Eigen::Vector3d& w_B, NominalState* x,
                        StateCovariance* P);
  void DecideGnss(Measurement* m, const NominalState& x, const StateCovariance& P);
  void DecideVio(Measurement* m, const Eigen::Vector3d& w_B, const NominalState& x,
                 const StateCovariance& P);
  void UpdateSupervision(int64_t now_ns);
  void TryInitialise();
  void Trim();
  size_t FindStartNode(int64_t stamp_ns) const;  // last node with state and stamp < stamp_ns
  Estimate MakeEstimate(const Node& node, double dt_s) const;

  EstimatorOptions options_;
  Counters counters_;
  bool initialised_ = false;
  int64_t init_stamp_ns_ = 0;
  std::deque<Node> nodes_;
  std::deque<Measurement> log_;  // sorted by (stamp_ns, kind, seq)
  uint64_t next_seq_ = 0;
  double last_imu_dt_s_ = 0.005;

  // GNSS supervision.
  std::optional<int64_t> last_gnss_fused_ns_;
  std::optional<int64_t> gnss_reject_since_ns_;  // start of the continuous rejection period
  std::deque<std::pair<int64_t, Eigen::Vector3d>> gnss_rejected_innovations_;  // its last window

  // VIO supervision.
  VioStatus vio_status_ = VioStatus::kNotAnchored;
  std::optional<int64_t> last_vio_arrival_stamp_ns_;  // newest stamp of any sane VIO sample
  std::optional<int64_t> last_vio_fused_ns_;
  int64_t vio_probation_start_ns_ = 0;
  bool vio_needs_probation_ = false;
  std::deque<NisRecord> vio_nis_window_;
};

}  // namespace magpie::estimation
