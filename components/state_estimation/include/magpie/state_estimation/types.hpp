// Input and output types of the global state estimator (pure library, Eigen only).
//
// Frames (see docs/estimation.md): W = world ENU (metres), B = body FLU (the IMU frame),
// O = the VIO's own gravity-aligned odometry frame, A = GNSS antenna phase centre,
// V = the frame whose pose the VIO reports (pose in B given by Options::p_BV / q_BV).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>

namespace magpie::estimation {

// One IMU sample: specific force and angular rate in B, as measured (biases included).
struct ImuSample {
  int64_t stamp_ns = 0;
  Eigen::Vector3d f_B = Eigen::Vector3d::Zero();  // specific force [m/s^2]; static level: +9.81 z
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();  // angular rate [rad/s]
};

// One VIO odometry sample: pose (and optionally velocity) of V expressed in the VIO frame O.
// The field names follow the project convention p_OB/q_OB; with the default zero lever arm
// (Options::p_BV = 0, q_BV = identity) V is B.
struct VioSample {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_OB = Eigen::Vector3d::Zero();            // position of V in O [m]
  Eigen::Quaterniond q_OB = Eigen::Quaterniond::Identity();  // orientation of V in O (unit)
  bool has_velocity = false;
  Eigen::Vector3d v_OB_O = Eigen::Vector3d::Zero();  // velocity of V in O [m/s]
  // Pose covariance, order [p_x p_y p_z rot_x rot_y rot_z], rotation error as a rotation vector
  // about O's axes (nav_msgs/Odometry convention) [m^2, rad^2].
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  Eigen::Matrix3d velocity_covariance = Eigen::Matrix3d::Identity() * 1e-2;  // [m^2/s^2]
};

enum class GnssFixType : uint8_t { kNoFix = 0, kSingle = 1, kRtkFloat = 2, kRtkFixed = 3 };

// One GNSS position, already converted to world ENU metres by the caller (geodesy lib).
struct GnssSample {
  int64_t stamp_ns = 0;                            // time of validity (not arrival time)
  Eigen::Vector3d p_WA = Eigen::Vector3d::Zero();  // antenna position in W [m]
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 4e-4;  // of p_WA [m^2]
  GnssFixType fix_type = GnssFixType::kRtkFixed;
};

// One magnetometer sample; only its direction is used (any unit).
struct MagSample {
  int64_t stamp_ns = 0;
  Eigen::Vector3d m_B = Eigen::Vector3d::Zero();
};

// Health of the estimate, used by the mission (land on kDegraded) and the controller.
enum class Health : uint8_t {
  kNotInitialised = 0,  // no output yet
  kNominal = 1,         // GNSS and VIO both in use
  kGnssLost = 2,        // VIO + IMU only: drift, covariance grows
  kVioLost = 3,         // GNSS + IMU only: VIO stale or detected divergent
  kDegraded = 4,        // neither (IMU dead reckoning) or covariance above the limit: land
};

const char* ToString(Health health);

// Estimator output at IMU rate.
struct Estimate {
  int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();    // [m]
  Eigen::Vector3d v_WB_W = Eigen::Vector3d::Zero();  // [m/s]
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_WB_B = Eigen::Vector3d::Zero();        // velocity in B [m/s] (Odometry twist)
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();           // bias-corrected rate [rad/s]
  Eigen::Vector3d accel_bias_B = Eigen::Vector3d::Zero();  // [m/s^2]
  Eigen::Vector3d gyro_bias_B = Eigen::Vector3d::Zero();   // [rad/s]
  // nav_msgs/Odometry pose covariance: [p_W (xyz), rotation about W's fixed axes (xyz)].
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // nav_msgs/Odometry twist covariance (child frame B): [v_WB_B, w_B].
  Eigen::Matrix<double, 6, 6> twist_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Health health = Health::kNotInitialised;
};

// Which input a rejection counter belongs to.
enum class Input : uint8_t { kImu = 0, kVio = 1, kGnss = 2, kMag = 3 };
inline constexpr int kNumInputs = 4;

// Why a sample was not used. Every rejected sample increments exactly one counter.
enum class RejectReason : uint8_t {
  kNonFinite = 0,       // NaN or Inf anywhere in the sample
  kOutOfRange = 1,      // absurd magnitude (|f| > imu_max_accel, |w| > imu_max_rate, |p| huge)
  kBadQuaternion = 2,   // | |q| - 1 | > quaternion_norm_tolerance
  kBadCovariance = 3,   // not symmetric positive semi-definite, negative or absurd variance
  kTimeBackwards = 4,   // IMU stamp not after the previous IMU stamp
  kTooOld = 5,          // older than the state buffer (or than initialisation)
  kTooFarInFuture = 6,  // stamp more than max_future_s after the newest IMU stamp
  kGated = 7,           // Mahalanobis test failed
  kNoFix = 8,           // GNSS fix type below Options::gnss_min_fix_type
  kVioUnhealthy = 9,    // VIO sample not fused because VIO is in probation after a failure
  kInitFailed = 10,     // could not initialise from this sample (not static, no mag, ...)
};
inline constexpr int kNumRejectReasons = 11;

const char* ToString(Input input);
const char* ToString(RejectReason reason);

// Counters of everything the estimator did with its inputs.
struct Counters {
  std::array<std::array<uint64_t, kNumRejectReasons>, kNumInputs> rejected{};
  std::array<uint64_t, kNumInputs> accepted{};  // samples fused (or used to propagate / init)
  // Sane samples that arrived before initialisation and were dropped (not a rejection).
  std::array<uint64_t, kNumInputs> ignored_before_init{};
  uint64_t gnss_recoveries = 0;  // persistent-offset recoveries (covariance reset)
  uint64_t gnss_drift_recoveries = 0;  // of those: the estimate was running away (velocity reset)
  uint64_t vio_failures = 0;     // VIO declared divergent
  uint64_t vio_timeouts = 0;     // VIO declared stale
  uint64_t vio_reanchors = 0;    // VIO frame offset (re)initialised
  uint64_t imu_gaps = 0;         // IMU intervals longer than imu_max_gap_s
  uint64_t restarts = 0;         // restarts after an IMU gap longer than imu_restart_gap_s
  uint64_t repropagations = 0;   // times the buffer was re-propagated for a late sample

  uint64_t Rejected(Input input, RejectReason reason) const {
    return rejected[static_cast<int>(input)][static_cast<int>(reason)];
  }
  uint64_t Accepted(Input input) const { return accepted[static_cast<int>(input)]; }
  uint64_t TotalRejected(Input input) const;
  std::string ToString() const;  // one line per non-zero counter
};

}  // namespace magpie::estimation
