// Replay fidelity (docs/recording.md "Replay fidelity"): a simulated mission is recorded with
// the recorder component in every container (log time = the simulated clock), then one agent's
// recorded estimator inputs are replayed into a container that runs only the state-estimation
// component (configured as magpie_mission configured that agent), its odometry is recorded
// again, and the two odometry streams are compared sample by sample by header stamp.
//
// Used by the ctest (test/recording, short lockstep run) and magpie_eval_replay_fidelity
// (longer runs, lockstep and wall-clock replay).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/recording/replayer.hpp"

namespace magpie::recording {

// The estimator's inputs (what state_estimation subscribes to) and outputs, in an agent's
// namespace.
const std::vector<std::string>& EstimatorInputs();   // imu, gnss/fix, vio/odometry, magnetic_field
const std::vector<std::string>& EstimatorOutputs();  // odometry, estimator/status

struct FidelityOptions {
  std::string scenario_file;     // bringup/scenarios/... (the mission and the agents' parameters)
  double sim_time_s = 20.0;      // the mission's length (simulated)
  std::string work_dir;          // files: <agent>.mcap (recorded), replay_<agent>.mcap
  int camera_width = 160, camera_height = 120;  // small: the estimator does not see the camera
};

struct RecordedMission {
  std::map<std::string, std::string> files;  // agent -> its recording
  std::string outcome;                       // the mission's (all_delivered, time_limit, ...)
  double sim_time_s = 0.0, wall_time_s = 0.0;
};

// Runs the mission in process (lockstep, as fast as possible) with the recorder component added
// to every agent's container: it records the agent's estimator inputs and outputs to
// <work_dir>/<agent>.mcap, log time on the simulated clock, and its activation waits until it is
// subscribed to them, so the file holds them from the first sample.
bool RecordMission(const FidelityOptions& options, RecordedMission* out, std::string* error);

enum class ReplayMode {
  kLockstep,   // the replayer drives the container's executor and SimClock, instant by instant
  kLockstepPerMessage,  // the same, but every message is an instant of its own (log order,
                        // callbacks after each message, not after each instant)
  kWallClock,  // paced by wall time; the container (clock: sim) follows the replayed rt/clock
               // and spins on its own thread: samples are taken as its thread gets to them
  kWallClockInline,  // the same into a container on the wall clock: DDS listener threads run
                     // the callbacks of a sample at once when the executor is idle (inline
                     // dispatch), so the estimator mostly takes each sample as it is published
};

struct EstimatorReplayOptions {
  FidelityOptions fidelity;
  std::string agent = "mav1";
  std::string log;               // the recorded file (RecordMission's)
  std::string output;            // where the replayed odometry is recorded
  ReplayMode mode = ReplayMode::kLockstep;
  double rate = 1.0;             // kWallClock*: x log speed (> 0)
};

// Replays the agent's recorded estimator inputs into a container that runs only
// state_estimation (common.yaml's parameters and the scenario's geodetic origin and antenna
// offset, formatted as magpie_mission formats them) and the recorder component, which records
// the estimator's odometry to options.output.
bool ReplayEstimator(const EstimatorReplayOptions& options, ReplayStats* stats, std::string* error);

struct OdometrySample {
  int64_t stamp_ns = 0;          // header stamp
  uint64_t log_time_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // pose.position [m]
  std::vector<uint8_t> cdr;      // the message's bytes
};

// The nav_msgs/Odometry messages of channel `topic` ("/mav1/odometry") in `file`, file order.
// False with *error naming the file on a file that cannot be read or a message that does not
// decode.
bool ReadOdometry(const std::string& file, const std::string& topic,
                  std::vector<OdometrySample>* out, std::string* error);

struct OdometryComparison {
  size_t original = 0, replayed = 0;
  size_t matched = 0;        // stamps in both
  size_t missing = 0;        // original stamps without a replayed sample
  size_t extra = 0;          // replayed stamps without an original sample
  size_t duplicates = 0;     // stamps seen twice in one stream (the first one is compared)
  size_t bit_identical = 0;  // matched samples with byte-identical messages
  double max_position_diff_m = 0.0;
  int64_t max_at_stamp_ns = 0;
  double rms_position_diff_m = 0.0;
  size_t above_1mm = 0;              // matched samples more than 1 mm apart
  int64_t first_difference_ns = -1;  // stamp of the first matched sample whose bytes differ
  std::string Summary() const;  // one line
};
// Sample by sample, by header stamp.
OdometryComparison CompareOdometry(const std::vector<OdometrySample>& original,
                                   const std::vector<OdometrySample>& replayed);

}  // namespace magpie::recording
