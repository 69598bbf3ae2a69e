#include "magpie/eval/calibration_flight.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "magpie/recording/recorder.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/sim/scenario.hpp"

namespace magpie::eval {
namespace {

constexpr double kDeg = 180.0 / M_PI;

bool Calibrate(const calibration::FlightLog& log, const std::vector<calibration::SurveyedDisc>& survey,
               const calibration::CameraMount& truth, const calibration::CalibrationOptions& options,
               CalibrationOutcome* out, std::string* error) {
  if (!calibration::CalibrateCameraMount(log, survey, options, &out->result, error)) return false;
  const calibration::CameraMount& m = out->result.solve.mount;
  out->rotation_error_deg =
      calibration::AngleBetween(calibration::MountT_BC(m).linear(), calibration::MountT_BC(truth).linear()) * kDeg;
  out->translation_error_B_m = m.p_BC_m - truth.p_BC_m;
  out->translation_error_m = out->translation_error_B_m.norm();
  return true;
}

}  // namespace

bool FlyCalibrationFlight(sim::MissionRunOptions run, const calibration::CalibrationOptions& options,
                          CalibrationFlight* out, std::string* error) {
  const sim::ScenarioLoadResult loaded = sim::LoadScenarioFile(run.scenario_file, run.seed);
  if (!loaded.ok()) {
    *error = loaded.ErrorText();
    return false;
  }
  const sim::Scenario& scenario = *loaded.scenario;
  CalibrationFlight f;
  f.scenario_name = scenario.name;
  f.agent = scenario.agents.front().id;
  f.truth.p_BC_m = scenario.agents.front().camera.p_BC_m;
  f.truth.rpy_offset_rad = scenario.agents.front().camera.rpy_offset_rad;
  for (const auto& obj : scenario.objects) {
    if (obj.kind != sim::ObjectKind::kStatic) continue;
    // The survey: the centre of the top face (a disc lies on the ground, its top at its thickness).
    f.survey.push_back({obj.color, Eigen::Vector3d(obj.position.x(), obj.position.y(), obj.thickness_m)});
  }
  if (f.survey.empty()) {
    *error = run.scenario_file + ": no static discs to survey";
    return false;
  }
  std::error_code ec;
  std::filesystem::create_directories(run.work_dir, ec);
  run.work_dir = std::filesystem::absolute(run.work_dir).string();
  f.survey_file = run.work_dir + "/survey.yaml";
  f.flight_file = run.work_dir + "/flight.mcap";
  std::ofstream(f.survey_file) << calibration::SurveyYaml(f.survey);

  if (run.domain_id < 0) run.domain_id = runtime::ReserveLocalDomain(0, error);
  if (run.domain_id < 0) return false;
  recording::RecorderOptions ro;
  ro.output = f.flight_file;
  ro.domain_id = run.domain_id;
  ro.topics.include = {"rt/" + f.agent + "/(odometry|object_detections|camera/camera_info)",
                       "rt/truth/" + f.agent + "/odometry"};
  auto recorder = recording::Recorder::Create(ro, error);
  if (!recorder || !recorder->Start(error)) {
    *error = "recorder: " + *error;
    return false;
  }
  const bool ran = sim::RunMission(run, &f.mission, error);
  std::string record_error;
  if (!recorder->Stop(&record_error)) {
    *error = "recorder: " + record_error;
    return false;
  }
  if (!ran) return false;
  const recording::RecorderStats stats = recorder->stats();
  f.recorded = stats.recorded;
  f.dropped = stats.dropped;

  // The flight log twice: with the state estimate's poses (what a team gets) and the true ones.
  calibration::FlightLog est, tru;
  if (!calibration::ReadFlightLog(f.flight_file, f.agent, "", &est, error)) return false;
  if (!calibration::ReadFlightLog(f.flight_file, f.agent, "rt/truth/" + f.agent + "/odometry", &tru, error)) {
    *error = "with the true poses: " + *error;
    return false;
  }
  if (!Calibrate(est, f.survey, f.truth, options, &f.estimate, error)) return false;
  if (!Calibrate(tru, f.survey, f.truth, options, &f.ideal, error)) {
    *error = "with the true poses: " + *error;
    return false;
  }
  // How far the state estimate is from the truth at the detections' exposures: its mean is what
  // the calibration cannot tell from the camera's position.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  double tilt_sum = 0.0, att_sum = 0.0;
  const int64_t gap = static_cast<int64_t>(options.max_pose_gap_s * 1e9);
  for (const auto& d : est.detections) {
    Eigen::Isometry3d a, b;
    if (!est.poses.At(d.stamp_ns, gap, &a) || !tru.poses.At(d.stamp_ns, gap, &b)) continue;
    const Eigen::Vector3d e = a.translation() - b.translation();
    sum += e;
    sum2 += e.cwiseProduct(e);
    const double tilt = std::acos(std::clamp(b.linear()(2, 2), -1.0, 1.0)) * kDeg;
    tilt_sum += tilt;
    f.tilt_max_deg = std::max(f.tilt_max_deg, tilt);
    att_sum += calibration::AngleBetween(a.linear(), b.linear()) * kDeg;
    ++f.pose_samples;
  }
  if (f.pose_samples > 0) {
    const double n = f.pose_samples;
    f.pose_error_mean_m = sum / n;
    f.pose_error_sd_m = (sum2 / n - f.pose_error_mean_m.cwiseProduct(f.pose_error_mean_m)).cwiseMax(0.0).cwiseSqrt();
    f.attitude_error_mean_deg = att_sum / n;
    f.tilt_mean_deg = tilt_sum / n;
  }
  *out = std::move(f);
  return true;
}

}  // namespace magpie::eval
