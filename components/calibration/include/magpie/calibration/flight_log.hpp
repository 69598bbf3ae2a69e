// What the camera-mount calibration takes from a recorded flight (an MCAP file of magpie_record,
// magpie_mission --record or the recorder component, docs/recording.md): one agent's state
// estimate (rt/<agent>/odometry, the body pose the stack itself used), its detections
// (rt/<agent>/object_detections: colour and pixel centre per disc and image, the pixels the
// detector measured on the camera's images) and its camera's calibration
// (rt/<agent>/camera/camera_info). Images are not needed. Also the surveyed discs (survey YAML).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magpie/calibration/camera_mount.hpp"

namespace magpie::calibration {

// Body poses over time, interpolated (position linearly, attitude by slerp).
class PoseTrack {
 public:
  // Samples must come in non-decreasing stamp order; an older one is dropped and counted.
  void Add(int64_t stamp_ns, const Eigen::Isometry3d& T_WB);
  // The pose at `stamp_ns` between two samples at most `max_gap_ns` apart; false outside the
  // track or across a longer gap.
  bool At(int64_t stamp_ns, int64_t max_gap_ns, Eigen::Isometry3d* T_WB) const;
  size_t size() const { return stamps_.size(); }
  uint64_t out_of_order() const { return out_of_order_; }

 private:
  std::vector<int64_t> stamps_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<Eigen::Quaterniond> attitudes_;
  uint64_t out_of_order_ = 0;
};

struct FlightLog {
  Pinhole camera;                      // K of the camera_info
  std::string distortion_model;        // of the camera_info ("plumb_bob", ...)
  std::vector<double> distortion;      // its coefficients
  int width = 0, height = 0;           // px
  std::vector<Detection> detections;   // pixels undistorted with the camera_info's model
  std::vector<double> camera_altitude_m;  // per detection: ObjectDetections.camera_altitude
  PoseTrack poses;
  uint64_t detection_messages = 0, odometry_messages = 0;
  uint64_t undecodable = 0;            // messages on those topics that did not decode
};

// Reads `agent`'s topics from `path` (DDS names, rt/<agent>/...; the file's channels may carry
// them as ROS 2 names, /<agent>/..., as magpie's recorder writes them); `pose_topic` replaces
// rt/<agent>/odometry when not empty. False with `error` (naming the file and the topic) when the
// file cannot be read, a topic is missing or its camera_info is unusable.
bool ReadFlightLog(const std::string& path, const std::string& agent, const std::string& pose_topic,
                   FlightLog* out, std::string* error);

// Undistorts pixels with a ROS distortion model ("plumb_bob", "rational_polynomial",
// "equidistant"; an empty model or all-zero coefficients: none) back to the pinhole of K.
bool Undistort(const Pinhole& k, const std::string& model, const std::vector<double>& d,
               std::vector<Eigen::Vector2d>* uv, std::string* error);

// The survey YAML:
//   discs:
//     - {color: red, position_m: [x, y, z]}   # centre of the top face in W (ENU) [m]
// Errors name the file, line and key.
bool ReadSurvey(const std::string& path, std::vector<SurveyedDisc>* out, std::string* error);
std::string SurveyYaml(const std::vector<SurveyedDisc>& discs);

// The whole calibration of a flight: each detection at or above `min_altitude_m` gets the pose
// at its exposure (interpolated within `max_pose_gap_s`), is matched to the survey at the
// initial mount (gate `first_gate_px`), the mount is solved, the detections are matched again at
// that solution (gate `second_gate_px`) and the mount solved again from there.
struct CalibrationOptions {
  CameraMount initial;             // the nominal mount (bringup/common.yaml's)
  double min_altitude_m = 1.0;     // camera above the ground (the last metre: the gripper hides)
  double max_pose_gap_s = 0.05;
  double first_gate_px = 80.0;
  double second_gate_px = 15.0;
  MountSolveOptions solve;
};
struct CalibrationResult {
  MountSolveResult solve;          // of the second round
  int detections = 0;              // in the log
  int low = 0;                     // below min_altitude_m
  int without_pose = 0;            // no pose at their exposure
  int unmatched_first = 0, unmatched_second = 0;
  int matched_first = 0;
  double rms_initial_px = 0.0;     // the first round's sightings at the initial mount
  std::vector<int> per_disc;       // sightings of each surveyed disc (second round)
};
bool CalibrateCameraMount(const FlightLog& log, const std::vector<SurveyedDisc>& survey,
                          const CalibrationOptions& options, CalibrationResult* result, std::string* error);

// The container-config fragment for object_detection (and its comment header).
std::string MountYaml(const CameraMount& mount, const std::string& comment);

}  // namespace magpie::calibration
