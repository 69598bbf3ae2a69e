// magpie_eval_calibration: the camera-mount calibration end to end (issue 17's target). Flies a
// calibration scenario (default bringup/scenarios/calibration_flight.yaml: the camera mounted off
// its nominal pose) with the full stack in process, records the agent's odometry, detections and
// camera_info to MCAP with magpie_record's recorder (as a team would record a real flight),
// writes the survey of the scenario's static discs, runs the calibration on that file from the
// nominal mount (bringup/common.yaml's), and prints the error of the recovered mount against the
// scenario's true one; also from the simulator's true poses (rt/truth/<agent>/odometry), which
// shows how much of the error is the state estimate's.
//
//   magpie_eval_calibration [--scenario FILE] [--seed N] [--time-limit S] [--work-dir DIR]
//                           [--report FILE.json]
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "magpie/common/cli.hpp"
#include "magpie/eval/calibration_flight.hpp"

namespace {

constexpr double kDeg = 180.0 / M_PI;

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "magpie_eval_calibration: %s\n"
               "usage: magpie_eval_calibration [--scenario FILE] [--seed N] [--time-limit S] [--work-dir DIR]\n"
               "                               [--report FILE.json]\n",
               why.c_str());
  return 2;
}

void Print(const char* label, const magpie::eval::CalibrationOutcome& o) {
  const auto& s = o.result.solve;
  std::printf("%-16s %6d %8.2f %8.2f  %7.3f deg  %6.2f cm  (x %+.2f y %+.2f z %+.2f cm)\n", label, s.sightings,
              s.rms_before_px, s.rms_after_px, o.rotation_error_deg, o.translation_error_m * 100.0,
              o.translation_error_B_m.x() * 100.0, o.translation_error_B_m.y() * 100.0,
              o.translation_error_B_m.z() * 100.0);
}

nlohmann::json Json(const magpie::eval::CalibrationOutcome& o) {
  const auto& s = o.result.solve;
  return {{"sightings", s.sightings},
          {"inliers", s.inliers},
          {"rms_before_px", s.rms_before_px},
          {"rms_after_px", s.rms_after_px},
          {"camera_position_B_m", {s.mount.p_BC_m.x(), s.mount.p_BC_m.y(), s.mount.p_BC_m.z()}},
          {"camera_rpy_offset_rad", {s.mount.rpy_offset_rad.x(), s.mount.rpy_offset_rad.y(), s.mount.rpy_offset_rad.z()}},
          {"rotation_error_deg", o.rotation_error_deg},
          {"translation_error_m", o.translation_error_m},
          {"per_disc", o.result.per_disc}};
}

}  // namespace

int main(int argc, char** argv) {
  magpie::sim::MissionRunOptions o;
  o.scenario_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/calibration_flight.yaml";
  o.progress_period_s = 0.0;
  o.work_dir = "calibration_eval";
  std::string report;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(a + " expects a value");
    const std::string v = argv[++i];
    if (a == "--scenario") {
      o.scenario_file = v;
    } else if (a == "--seed") {
      long long seed = 0;
      if (!magpie::common::ParseIntArg(v, 0, 1LL << 62, &seed)) return Usage("--seed expects an integer >= 0");
      o.seed = static_cast<uint64_t>(seed);
    } else if (a == "--time-limit") {
      double t = 0.0;
      if (!magpie::common::ParseDoubleArg(v, 1.0, 1e6, &t)) return Usage("--time-limit expects seconds in [1, 1e6]");
      o.time_limit_s = t;
    } else if (a == "--work-dir") {
      o.work_dir = v;
    } else if (a == "--report") {
      report = v;
    } else {
      return Usage("unknown option " + a);
    }
  }
  magpie::eval::CalibrationFlight f;
  std::string error;
  if (!magpie::eval::FlyCalibrationFlight(o, magpie::calibration::CalibrationOptions(), &f, &error)) {
    std::fprintf(stderr, "magpie_eval_calibration: %s\n", error.c_str());
    return 1;
  }
  const auto& t = f.truth;
  const magpie::calibration::CameraMount nominal;
  std::printf("%s: %s after %.1f s simulated (%.1f s wall); recorded %llu messages (%llu dropped) to %s\n",
              f.scenario_name.c_str(), f.mission.outcome.c_str(), f.mission.sim_time_s, f.mission.wall_time_s,
              static_cast<unsigned long long>(f.recorded), static_cast<unsigned long long>(f.dropped),
              f.flight_file.c_str());
  std::printf("true mount: p_BC [%.4f, %.4f, %.4f] m, rpy offset [%.3f, %.3f, %.3f] deg (%.3f deg and %.2f cm from "
              "the nominal)\n",
              t.p_BC_m.x(), t.p_BC_m.y(), t.p_BC_m.z(), t.rpy_offset_rad.x() * kDeg, t.rpy_offset_rad.y() * kDeg,
              t.rpy_offset_rad.z() * kDeg,
              magpie::calibration::AngleBetween(magpie::calibration::MountT_BC(t).linear(),
                                                magpie::calibration::MountT_BC(nominal).linear()) * kDeg,
              (t.p_BC_m - nominal.p_BC_m).norm() * 100.0);
  std::printf("state estimate at the %d detections: position error mean [%+.2f, %+.2f, %+.2f] cm, sd [%.2f, %.2f, "
              "%.2f] cm; attitude error mean %.3f deg; tilt mean %.1f deg, max %.1f deg\n",
              f.pose_samples, f.pose_error_mean_m.x() * 100, f.pose_error_mean_m.y() * 100,
              f.pose_error_mean_m.z() * 100, f.pose_error_sd_m.x() * 100, f.pose_error_sd_m.y() * 100,
              f.pose_error_sd_m.z() * 100, f.attitude_error_mean_deg, f.tilt_mean_deg, f.tilt_max_deg);
  std::printf("\n%-16s %6s %8s %8s  %11s  %8s\n", "poses", "sights", "rms0 px", "rms px", "rotation", "position");
  Print("state estimate", f.estimate);
  Print("simulator truth", f.ideal);
  const auto& m = f.estimate.result.solve.mount;
  std::printf("\nrecovered (state estimate): --mount %.6f,%.6f,%.6f,%.6f,%.6f,%.6f (x,y,z m, roll,pitch,yaw rad)\n",
              m.p_BC_m.x(), m.p_BC_m.y(), m.p_BC_m.z(), m.rpy_offset_rad.x(), m.rpy_offset_rad.y(),
              m.rpy_offset_rad.z());
  std::printf("targets (state estimate): rotation <= 0.2 deg %s, position <= 1 cm %s\n",
              f.estimate.rotation_error_deg <= 0.2 ? "met" : "NOT met",
              f.estimate.translation_error_m <= 0.01 ? "met" : "NOT met");
  if (!report.empty()) {
    nlohmann::json j;
    j["scenario"] = f.scenario_name;
    j["outcome"] = f.mission.outcome;
    j["sim_time_s"] = f.mission.sim_time_s;
    j["recorded"] = f.recorded;
    j["dropped"] = f.dropped;
    j["truth"] = {{"camera_position_B_m", {t.p_BC_m.x(), t.p_BC_m.y(), t.p_BC_m.z()}},
                  {"camera_rpy_offset_rad", {t.rpy_offset_rad.x(), t.rpy_offset_rad.y(), t.rpy_offset_rad.z()}}};
    j["pose_error_mean_m"] = {f.pose_error_mean_m.x(), f.pose_error_mean_m.y(), f.pose_error_mean_m.z()};
    j["state_estimate"] = Json(f.estimate);
    j["simulator_truth"] = Json(f.ideal);
    std::ofstream(report) << j.dump(2) << "\n";
  }
  return 0;
}
