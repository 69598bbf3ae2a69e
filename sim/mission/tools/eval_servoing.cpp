// magpie_eval_servoing: the paper's servoing figure. Single-agent pick-ups with the full stack
// (simulated sensors and camera, estimator, detector, tracker, mission FSM, NMPC; the agent reads
// no ground truth): a static disc, a disc driving at 1 km/h and one at 5 km/h, in 2 m/s wind with
// gusts and a 20 % paint-failure chance per grasp attempt, K seeds each. A run succeeds when the
// agent verifies its grasp (enters `deliver`) within the time limit; the pick time runs from the
// first `servo` to that moment.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "magpie/common/rng.hpp"
#include "magpie/runtime/log.hpp"
#include "magpie/sim/mission_runner.hpp"

namespace {

namespace fs = std::filesystem;
using magpie::sim::MissionReport;

struct Case {
  const char* key;         // report key prefix
  const char* kind;        // static | moving
  double speed_mps;
};
constexpr Case kCases[] = {{"static", "static", 0.0},
                           {"moving_1kmh", "moving", 1.0 / 3.6},
                           {"moving_5kmh", "moving", 5.0 / 3.6}};

struct RunResult {
  bool picked = false;
  double pick_time_s = 0.0;
  int failed_grasps = 0;
};

void Usage(FILE* out) {
  std::fprintf(out,
               "usage: magpie_eval_servoing [--seeds K] [--first-seed S] [--report FILE.json]\n"
               "                            [--plot FILE.png] [--time-limit S] [--only CASE]\n"
               "                            [--keep-failed]\n"
               "Single-agent pick-ups with the full stack: static, 1 km/h and 5 km/h discs in\n"
               "wind, K seeds each (default 20). Prints and writes static_success_rate,\n"
               "moving_1kmh_success_rate, moving_5kmh_success_rate, mean_pick_time_s,\n"
               "failed_grasp_recoveries; the plot shows track error and altitude of one moving\n"
               "pick-up. --only static|moving_1kmh|moving_5kmh runs one case; --keep-failed keeps\n"
               "the scenario files of failed runs (to replay with magpie_mission).\n");
}

// A 30 x 30 m field, the drop box near the start, one disc placed from the seed.
std::string ScenarioYaml(const Case& c, uint64_t seed, double time_limit_s) {
  magpie::common::Rng rng(magpie::common::DeriveSeed(seed, std::string("eval_servoing/") + c.key));
  const double x = rng.Uniform(9.0, 25.0), y = rng.Uniform(9.0, 25.0);
  const double heading = rng.Uniform(-3.14159, 3.14159);
  const char* colors[] = {"red", "green", "blue"};
  const std::string color = c.speed_mps > 0.0 ? "yellow" : colors[rng.UniformIndex(3)];
  std::ostringstream y_out;
  y_out << "name: servo_" << c.key << "\n"
        << "seed: " << seed << "\n"
        << "time_limit_s: " << time_limit_s << "\n"
        << "arena:\n  boundary: [[0, 0], [30, 0], [30, 30], [0, 30]]\n"
        << "drop_zone: {center: [3, 3], size: [2, 2]}\n"
        << "agents:\n  - {id: mav1, start: [6, 3, 0], start_yaw_rad: 1.5708}\n"
        << "objects:\n  - {kind: " << c.kind << ", color: " << color
        << ", diameter_m: 0.2, position: [" << x << ", " << y << "]";
  if (c.speed_mps > 0.0) y_out << ", speed_mps: " << c.speed_mps << ", heading_rad: " << heading;
  y_out << "}\n"
        << "moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, "
           "boundary_margin_m: 3.0}\n"
        << "environment:\n  wind: {mean_mps: [2.0, 0.0, 0.0], gust_std_mps: 0.5, gust_tau_s: 3.0}\n"
        << "gripper: {paint_failure_probability: 0.2}\n";
  return y_out.str();
}

RunResult Evaluate(const MissionReport& r) {
  RunResult out;
  if (r.agents.empty()) return out;
  const auto& modes = r.agents[0].modes;
  double servo_t = -1.0;
  for (const auto& [t, mode] : modes) {
    if (mode == "servo" && servo_t < 0.0) servo_t = t;
    if (mode == "deliver" && servo_t >= 0.0) {
      out.picked = true;
      out.pick_time_s = t - servo_t;
      break;
    }
  }
  out.failed_grasps = r.agents[0].failed_grasps;
  return out;
}

void PlotTrace(const MissionReport& r, const std::string& title, const std::string& path) {
  const int W = 1100, H = 700, left = 90, right = 30, top = 60, mid = 360, bottom = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, title, {left, 30}, font, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  if (r.trace.empty()) {
    cv::imwrite(path, img);
    return;
  }
  // Window: 5 s before the first servo to 5 s after the pick (or the end).
  double t0 = r.trace.front().t_s, t1 = r.trace.back().t_s;
  for (const auto& s : r.trace) {
    if (s.mode == "servo") {
      t0 = std::max(r.trace.front().t_s, s.t_s - 5.0);
      break;
    }
  }
  for (const auto& s : r.trace) {
    if (s.mode == "deliver" && s.t_s > t0) {
      t1 = std::min(r.trace.back().t_s, s.t_s + 5.0);
      break;
    }
  }
  double z_max = 1.0, e_max = 0.2;
  for (const auto& s : r.trace) {
    if (s.t_s < t0 || s.t_s > t1) continue;
    z_max = std::max(z_max, s.altitude_m);
    if (std::isfinite(s.track_error_m)) e_max = std::max(e_max, std::min(s.track_error_m, 2.0));
  }
  struct Panel {
    int y0, y1;
    double vmax;
    const char* label;
  };
  const Panel panels[2] = {{top, mid - 40, e_max * 1.1, "track error [m]"},
                           {mid + 20, H - bottom, z_max * 1.1, "altitude [m]"}};
  auto x_of = [&](double t) { return left + static_cast<int>((t - t0) / (t1 - t0) * (W - left - right)); };
  for (int k = 0; k < 2; ++k) {
    const Panel& p = panels[k];
    cv::rectangle(img, {left, p.y0}, {W - right, p.y1}, {0, 0, 0}, 1);
    for (int g = 0; g <= 4; ++g) {
      const int y = p.y1 - (p.y1 - p.y0) * g / 4;
      cv::line(img, {left, y}, {W - right, y}, {225, 225, 225}, 1);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.2f", p.vmax * g / 4);
      cv::putText(img, buf, {left - 60, y + 5}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    }
    cv::putText(img, p.label, {left + 8, p.y0 + 18}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    cv::Point prev(-1, -1);
    std::string prev_mode;
    for (const auto& s : r.trace) {
      if (s.t_s < t0 || s.t_s > t1) continue;
      const double v = k == 0 ? s.track_error_m : s.altitude_m;
      if (k == 1 && s.mode != prev_mode) {  // mode changes as labelled ticks on the altitude panel
        cv::line(img, {x_of(s.t_s), p.y0}, {x_of(s.t_s), p.y1}, {200, 200, 255}, 1);
        cv::putText(img, s.mode, {x_of(s.t_s) + 3, p.y0 + 36}, font, 0.4, {80, 80, 200}, 1,
                    cv::LINE_AA);
        prev_mode = s.mode;
      }
      if (!std::isfinite(v)) {
        prev = {-1, -1};
        continue;
      }
      const cv::Point pt(x_of(s.t_s),
                         p.y1 - static_cast<int>(std::min(v, p.vmax) / p.vmax * (p.y1 - p.y0)));
      if (prev.x >= 0) cv::line(img, prev, pt, k == 0 ? cv::Scalar(200, 80, 0) : cv::Scalar(0, 120, 0), 2, cv::LINE_AA);
      prev = pt;
    }
  }
  for (int g = 0; g <= 5; ++g) {
    const double t = t0 + (t1 - t0) * g / 5;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0f", t);
    cv::putText(img, buf, {x_of(t) - 10, H - bottom + 20}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(img, "simulated time [s]", {W / 2 - 80, H - 15}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::imwrite(path, img);
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  uint64_t first_seed = 1;
  double time_limit_s = 240.0;
  std::string report_path, plot_path, only;
  bool keep_failed = false;
  std::vector<std::string> failed_files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_servoing: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      Usage(stdout);
      return 0;
    } else if (a == "--seeds") {
      seeds = std::atoi(next().c_str());
    } else if (a == "--first-seed") {
      first_seed = std::strtoull(next().c_str(), nullptr, 10);
    } else if (a == "--time-limit") {
      time_limit_s = std::atof(next().c_str());
    } else if (a == "--report") {
      report_path = next();
    } else if (a == "--plot") {
      plot_path = next();
    } else if (a == "--only") {
      only = next();
    } else if (a == "--keep-failed") {
      keep_failed = true;
    } else {
      std::fprintf(stderr, "magpie_eval_servoing: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (seeds < 1 || seeds > 1000 || !(time_limit_s >= 30.0 && time_limit_s <= 3600.0)) {
    std::fprintf(stderr,
                 "magpie_eval_servoing: --seeds expects [1, 1000], --time-limit [30, 3600] s\n");
    return 2;
  }
  magpie::runtime::SetLogLevel(magpie::runtime::LogLevel::kError);
  const fs::path work = fs::temp_directory_path() / ("magpie_eval_servoing_" + std::to_string(getpid()));
  fs::create_directories(work);

  std::ostringstream json;
  json << "{\n  \"seeds\": " << seeds << ",\n";
  double pick_time_sum = 0.0;
  int picks = 0, recoveries = 0;
  bool plotted = false;
  for (const Case& c : kCases) {
    if (!only.empty() && only != c.key) continue;
    int ok = 0;
    std::printf("%-12s", c.key);
    for (int k = 0; k < seeds; ++k) {
      const uint64_t seed = first_seed + static_cast<uint64_t>(k);
      const fs::path file = work / (std::string(c.key) + "_" + std::to_string(seed) + ".yaml");
      std::ofstream(file) << ScenarioYaml(c, seed, time_limit_s);
      magpie::sim::MissionRunOptions o;
      o.scenario_file = file.string();
      o.work_dir = work.string();
      o.progress_period_s = 0.0;
      o.trace_first_agent = !plotted && c.speed_mps > 0.0;
      o.log_level = "error";
      MissionReport r;
      std::string error;
      if (!magpie::sim::RunMission(o, &r, &error)) {
        std::fprintf(stderr, "\nmagpie_eval_servoing: %s seed %llu: %s\n", c.key,
                     static_cast<unsigned long long>(seed), error.c_str());
        return 1;
      }
      const RunResult res = Evaluate(r);
      std::printf(" %s", res.picked ? "ok" : "--");
      std::fflush(stdout);
      if (res.picked) {
        ++ok;
        ++picks;
        pick_time_sum += res.pick_time_s;
        recoveries += res.failed_grasps;
        if (o.trace_first_agent && !plot_path.empty()) {
          PlotTrace(r, std::string("magpie servoing: ") + c.key + " pick-up, seed " +
                           std::to_string(seed) + " (track error vs truth, altitude)",
                    plot_path);
          plotted = true;
        }
      }
      if (res.picked || !keep_failed) fs::remove(file);
      if (!res.picked && keep_failed) failed_files.push_back(file.string());
    }
    const double rate = static_cast<double>(ok) / seeds;
    std::printf("   %s_success_rate %.3f\n", c.key, rate);
    json << "  \"" << c.key << "_success_rate\": " << rate << ",\n";
  }
  const double mean_pick = picks > 0 ? pick_time_sum / picks : 0.0;
  std::printf("mean_pick_time_s %.1f  failed_grasp_recoveries %d\n", mean_pick, recoveries);
  json << "  \"mean_pick_time_s\": " << mean_pick << ",\n"
       << "  \"failed_grasp_recoveries\": " << recoveries << "\n}\n";
  std::error_code ec;
  if (keep_failed) {
    for (const auto& f : failed_files) std::printf("failed: %s\n", f.c_str());
  } else {
    fs::remove_all(work, ec);
  }
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << json.str();
    if (!out) {
      std::fprintf(stderr, "magpie_eval_servoing: cannot write %s\n", report_path.c_str());
      return 1;
    }
  }
  return 0;
}
