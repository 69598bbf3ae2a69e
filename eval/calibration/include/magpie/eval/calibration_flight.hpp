// A calibration flight in simulation, end to end (used by magpie_eval_calibration and its test):
// the scenario flown by the full in-process stack while magpie_record's recorder writes the
// first agent's odometry, detections and camera_info (and the simulator's true odometry of it)
// to MCAP; then the calibration from that file, from the nominal mount, once with the state
// estimate (what a team gets) and once with the true poses (the bound), each compared with the
// scenario's true mount.
#pragma once

#include <string>
#include <vector>

#include "magpie/calibration/flight_log.hpp"
#include "magpie/sim/mission_runner.hpp"

namespace magpie::eval {

struct CalibrationOutcome {
  calibration::CalibrationResult result;
  double rotation_error_deg = 0.0;       // angle between the recovered and the true R_BC
  double translation_error_m = 0.0;      // |recovered - true p_BC|
  Eigen::Vector3d translation_error_B_m = Eigen::Vector3d::Zero();
};

struct CalibrationFlight {
  std::string scenario_name, agent;
  calibration::CameraMount truth;                // the scenario's mount of the agent
  std::vector<calibration::SurveyedDisc> survey;  // its static discs
  sim::MissionReport mission;
  uint64_t recorded = 0, dropped = 0;
  std::string flight_file, survey_file;
  CalibrationOutcome estimate;                   // from rt/<agent>/odometry
  CalibrationOutcome ideal;                      // from rt/truth/<agent>/odometry
  // The state estimate against the truth at the detections' exposures.
  int pose_samples = 0;
  Eigen::Vector3d pose_error_mean_m = Eigen::Vector3d::Zero(), pose_error_sd_m = Eigen::Vector3d::Zero();
  double attitude_error_mean_deg = 0.0, tilt_mean_deg = 0.0, tilt_max_deg = 0.0;
};

// Flies `run` (scenario, seed, time limit; work_dir receives flight.mcap and survey.yaml) and
// calibrates from `options.initial`. False with `error` on a scenario, run, recording or
// calibration failure.
bool FlyCalibrationFlight(sim::MissionRunOptions run, const calibration::CalibrationOptions& options,
                          CalibrationFlight* out, std::string* error);

}  // namespace magpie::eval
