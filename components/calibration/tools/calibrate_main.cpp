// magpie_calibrate: the camera's mounting on the body from a recorded flight over surveyed discs
// (docs/hardware.md "Calibration").
//
//   magpie_calibrate FLIGHT.mcap --survey SURVEY.yaml [--agent mav1] [-o mount.yaml]
//       [--report FILE.json] [--camera-position X,Y,Z] [--camera-rpy R,P,Y]
//       [--min-altitude-m A] [--huber-px H] [--rotation-only] [--pose-topic TOPIC]
//
// Exit status: 0 solved, 1 the data or a file is unusable, 2 usage error.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "magpie/calibration/flight_log.hpp"
#include "magpie/common/cli.hpp"

namespace {

using magpie::calibration::CameraMount;

constexpr double kDeg = 180.0 / M_PI;

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "magpie_calibrate: %s\n"
               "usage: magpie_calibrate FLIGHT.mcap --survey SURVEY.yaml [--agent ID] [-o MOUNT.yaml]\n"
               "                        [--report FILE.json] [--camera-position X,Y,Z] [--camera-rpy R,P,Y]\n"
               "                        [--min-altitude-m A] [--huber-px H] [--rotation-only]\n"
               "                        [--pose-topic TOPIC]\n\n"
               "Estimates the camera's mounting on the body (object_detection's camera_position_B_m [m] and\n"
               "camera_rpy_offset_rad [rad]) from a recorded flight over discs at surveyed positions: the\n"
               "agent's state estimate (rt/ID/odometry), its detections (rt/ID/object_detections) and its\n"
               "camera_info, by robust non-linear least squares over the reprojection errors (Ceres).\n"
               "--camera-position/--camera-rpy: the nominal mount to start from (default bringup/common.yaml's\n"
               "0.1,0,-0.1 and 0,0,0). --min-altitude-m: ignore detections with the camera lower (default 1).\n"
               "--rotation-only: keep the position. -o: the parameters as a container-config fragment.\n"
               "Exit status: 0 solved, 1 unusable data or file, 2 usage error.\n",
               why.c_str());
  return 2;
}

bool ParseVector3(const std::string& text, double lo, double hi, Eigen::Vector3d* out) {
  std::stringstream s(text);
  std::string part;
  std::vector<double> v;
  while (std::getline(s, part, ',')) {
    double x = 0.0;
    if (!magpie::common::ParseDoubleArg(part, lo, hi, &x)) return false;
    v.push_back(x);
  }
  if (v.size() != 3) return false;
  *out = Eigen::Vector3d(v[0], v[1], v[2]);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string flight, survey_path, agent = "mav1", output, report, pose_topic;
  magpie::calibration::CalibrationOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      Usage("help");
      return 0;
    }
    if (a == "--rotation-only") {
      options.solve.estimate_translation = false;
      continue;
    }
    if (a.rfind("-", 0) != 0) {
      if (!flight.empty()) return Usage("one flight log only (got " + flight + " and " + a + ")");
      flight = a;
      continue;
    }
    if (i + 1 >= argc) return Usage(a + " expects a value");
    const std::string v = argv[++i];
    if (a == "--survey") {
      survey_path = v;
    } else if (a == "--agent") {
      agent = v;
    } else if (a == "-o") {
      output = v;
    } else if (a == "--report") {
      report = v;
    } else if (a == "--pose-topic") {
      pose_topic = v;
    } else if (a == "--camera-position") {
      if (!ParseVector3(v, -2.0, 2.0, &options.initial.p_BC_m)) return Usage("--camera-position expects X,Y,Z in [-2, 2] m");
    } else if (a == "--camera-rpy") {
      if (!ParseVector3(v, -M_PI, M_PI, &options.initial.rpy_offset_rad)) {
        return Usage("--camera-rpy expects R,P,Y in [-pi, pi] rad");
      }
    } else if (a == "--min-altitude-m") {
      if (!magpie::common::ParseDoubleArg(v, 0.0, 1000.0, &options.min_altitude_m)) {
        return Usage("--min-altitude-m expects a number in [0, 1000] m");
      }
    } else if (a == "--huber-px") {
      if (!magpie::common::ParseDoubleArg(v, 0.01, 1000.0, &options.solve.huber_px)) {
        return Usage("--huber-px expects a number in [0.01, 1000] px");
      }
    } else {
      return Usage("unknown option " + a);
    }
  }
  if (flight.empty()) return Usage("no flight log given");
  if (survey_path.empty()) return Usage("--survey is required");
  // Outputs are checked before the work, so a typo does not cost the solve.
  for (const std::string* path : {&output, &report}) {
    if (path->empty()) continue;
    const std::filesystem::path p = std::filesystem::absolute(*path);
    const bool writable = std::filesystem::exists(p) ? ::access(p.c_str(), W_OK) == 0
                                                     : ::access(p.parent_path().c_str(), W_OK) == 0;
    if (!writable || std::filesystem::is_directory(p)) {
      std::fprintf(stderr, "magpie_calibrate: %s: cannot be written\n", path->c_str());
      return 1;
    }
  }
  std::string error;
  std::vector<magpie::calibration::SurveyedDisc> survey;
  if (!magpie::calibration::ReadSurvey(survey_path, &survey, &error)) {
    std::fprintf(stderr, "magpie_calibrate: %s\n", error.c_str());
    return 1;
  }
  magpie::calibration::FlightLog log;
  if (!magpie::calibration::ReadFlightLog(flight, agent, pose_topic, &log, &error)) {
    std::fprintf(stderr, "magpie_calibrate: %s\n", error.c_str());
    return 1;
  }
  magpie::calibration::CalibrationResult r;
  if (!magpie::calibration::CalibrateCameraMount(log, survey, options, &r, &error)) {
    std::fprintf(stderr, "magpie_calibrate: %s: %s\n", flight.c_str(), error.c_str());
    return 1;
  }
  const CameraMount& m = r.solve.mount;
  std::printf("%s: %llu odometry samples, %llu detection messages, %d detections (%d below %.2f m, %d without a pose)\n",
              flight.c_str(), static_cast<unsigned long long>(log.odometry_messages),
              static_cast<unsigned long long>(log.detection_messages), r.detections, r.low, options.min_altitude_m,
              r.without_pose);
  std::printf("matched to the survey: %d (first round), %d (second round; %d unmatched)\n", r.matched_first,
              r.solve.sightings, r.unmatched_second);
  std::printf("reprojection RMS: %.2f px at the initial mount, %.2f px after the first round, %.2f px over %d "
              "inliers at the solution\n",
              r.rms_initial_px, r.solve.rms_before_px, r.solve.rms_after_px, r.solve.inliers);
  std::printf("camera_position_B_m:   [%.4f, %.4f, %.4f] m   (1-sigma %.4f %.4f %.4f)\n", m.p_BC_m.x(), m.p_BC_m.y(),
              m.p_BC_m.z(), r.solve.translation_sigma_m.x(), r.solve.translation_sigma_m.y(),
              r.solve.translation_sigma_m.z());
  std::printf("camera_rpy_offset_rad: [%.5f, %.5f, %.5f] rad = [%.3f, %.3f, %.3f] deg   (1-sigma %.3f %.3f %.3f deg)\n",
              m.rpy_offset_rad.x(), m.rpy_offset_rad.y(), m.rpy_offset_rad.z(), m.rpy_offset_rad.x() * kDeg,
              m.rpy_offset_rad.y() * kDeg, m.rpy_offset_rad.z() * kDeg, r.solve.rotation_sigma_rad.x() * kDeg,
              r.solve.rotation_sigma_rad.y() * kDeg, r.solve.rotation_sigma_rad.z() * kDeg);
  std::printf("Ceres: %s\n", r.solve.report.c_str());
  if (!output.empty()) {
    std::ostringstream comment;
    comment << "magpie_calibrate " << flight << " --survey " << survey_path << " --agent " << agent << "\n"
            << r.solve.sightings << " sightings, reprojection RMS " << r.rms_initial_px << " px -> "
            << r.solve.rms_after_px << " px";
    std::ofstream(output) << magpie::calibration::MountYaml(m, comment.str());
    std::printf("wrote %s\n", output.c_str());
  }
  if (!report.empty()) {
    nlohmann::json j;
    j["flight"] = flight;
    j["agent"] = agent;
    j["detections"] = r.detections;
    j["sightings"] = r.solve.sightings;
    j["inliers"] = r.solve.inliers;
    j["rms_initial_px"] = r.rms_initial_px;
    j["rms_after_px"] = r.solve.rms_after_px;
    j["camera_position_B_m"] = {m.p_BC_m.x(), m.p_BC_m.y(), m.p_BC_m.z()};
    j["camera_rpy_offset_rad"] = {m.rpy_offset_rad.x(), m.rpy_offset_rad.y(), m.rpy_offset_rad.z()};
    j["translation_sigma_m"] = {r.solve.translation_sigma_m.x(), r.solve.translation_sigma_m.y(),
                                r.solve.translation_sigma_m.z()};
    j["rotation_sigma_rad"] = {r.solve.rotation_sigma_rad.x(), r.solve.rotation_sigma_rad.y(),
                               r.solve.rotation_sigma_rad.z()};
    j["per_disc"] = r.per_disc;
    std::ofstream(report) << j.dump(2) << "\n";
  }
  return 0;
}
