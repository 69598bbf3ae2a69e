// magpie_eval_control --report FILE.json [--plot FILE.png] [--config position_control.yaml]
//
// Closed loops of PositionController on the simulator's vehicle model (sim::Multicopter) that
// reproduce the paper's Fig. "collision" and the targets; writes the figures as JSON and
// optionally plots the distance between the two MAVs of the same-goal experiment over time.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "closed_loop.hpp"
#include "magpie/position_control/options_yaml.hpp"
#include "scenarios.hpp"

namespace magpie::control {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

struct Timing {
  double median_us = 0, p99_us = 0, cpu_median_us = 0, cpu_p99_us = 0;
  size_t samples = 0;
};

// The ego MAV (agent index 0, priority 0) shuttles between (-3,0,2) and (3,0,2) for 12 s past
// n hovering MAVs that outrank it, placed so that their constraints become active.
Timing Summarise(const std::vector<double>& wall_us, const std::vector<double>& cpu_us) {
  Timing t;
  t.median_us = Percentile(wall_us, 0.5);
  t.p99_us = Percentile(wall_us, 0.99);
  t.cpu_median_us = Percentile(cpu_us, 0.5);
  t.cpu_p99_us = Percentile(cpu_us, 0.99);
  t.samples = wall_us.size();
  return t;
}

Timing MeasureSolve(const PositionControllerOptions& o, int n_obstacles) {
  const Eigen::Vector3d spots[5] = {
      {0.0, 1.6, 2.0}, {0.0, -1.6, 2.0}, {2.0, 1.5, 2.0}, {-2.0, -1.5, 2.0}, {0.5, 0.0, 3.4}};
  ClosedLoop loop(ClosedLoopOptions{});
  LoopAgent& ego = loop.AddAgent(1, 0, Eigen::Vector3d(-3, 0, 2), o);
  for (int i = 0; i < n_obstacles; ++i) loop.AddAgent(static_cast<uint32_t>(10 + i), 1, spots[i], o);
  loop.set_record_compute_times(0);
  for (int leg = 0; leg < 3; ++leg) {
    ego.reference.p_W.x() = leg % 2 == 0 ? 3.0 : -3.0;
    loop.Run(4.0);
  }
  return Summarise(loop.compute_wall_us(), loop.compute_cpu_us());
}

// The servo-beside-a-box case (scenarios.hpp) with 1 or 5 static boxes in view.
Timing MeasureStaticSolve(const PositionControllerOptions& o, int n_boxes, StaticResult* r) {
  std::vector<double> cpu, wall;
  *r = RunStaticObstacle(o, StaticCase::kServoBeside, n_boxes, true, &cpu, &wall);
  return Summarise(wall, cpu);
}

void Plot(const SameGoalResult& with, const SameGoalResult& without, double min_distance_m,
          const std::string& path) {
  const int w = 900, h = 560, left = 80, right = 30, top = 50, bottom = 70;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double t_max = 0.0, d_max = 0.0;
  for (const auto* r : {&with, &without}) {
    if (!r->separation_m.t_s.empty()) t_max = std::max(t_max, r->separation_m.t_s.back());
    for (double d : r->separation_m.value) d_max = std::max(d_max, d);
  }
  d_max = std::ceil(d_max);
  auto px = [&](double t, double d) {
    return cv::Point(left + static_cast<int>((w - left - right) * t / t_max),
                     h - bottom - static_cast<int>((h - top - bottom) * d / d_max));
  };
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  for (int s = 0; s <= static_cast<int>(t_max); ++s) {
    cv::line(img, px(s, 0), px(s, d_max), grey, 1);
    if (s % 2 == 0) {
      cv::putText(img, std::to_string(s), px(s, 0) + cv::Point(-6, 22), cv::FONT_HERSHEY_SIMPLEX,
                  0.5, black, 1, cv::LINE_AA);
    }
  }
  for (int d = 0; d <= static_cast<int>(d_max); ++d) {
    cv::line(img, px(0, d), px(t_max, d), grey, 1);
    cv::putText(img, std::to_string(d), px(0, d) + cv::Point(-25, 5), cv::FONT_HERSHEY_SIMPLEX,
                0.5, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, px(0, 0), px(t_max, d_max), black, 1);
  cv::line(img, px(0, min_distance_m), px(t_max, min_distance_m), cv::Scalar(0, 0, 220), 2,
           cv::LINE_AA);
  auto curve = [&](const SameGoalResult& r, const cv::Scalar& c) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < r.separation_m.t_s.size(); ++i) {
      pts.push_back(px(r.separation_m.t_s[i], r.separation_m.value[i]));
    }
    cv::polylines(img, pts, false, c, 2, cv::LINE_AA);
  };
  curve(without, cv::Scalar(160, 160, 160));
  curve(with, cv::Scalar(200, 90, 0));
  cv::putText(img, "time [s]", cv::Point(w / 2 - 30, h - 20), cv::FONT_HERSHEY_SIMPLEX, 0.6, black,
              1, cv::LINE_AA);
  cv::Mat label(30, 300, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(label, "distance between MAVs [m]", cv::Point(5, 20), cv::FONT_HERSHEY_SIMPLEX, 0.6,
              black, 1, cv::LINE_AA);
  cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
  label.copyTo(img(cv::Rect(8, (h - 300) / 2, 30, 300)));
  cv::putText(img, "Two MAVs servoing the same point (priority 1 vs 0)", cv::Point(left, 30),
              cv::FONT_HERSHEY_SIMPLEX, 0.65, black, 1, cv::LINE_AA);
  const int lx = w - right - 300, ly = top + 20;
  cv::line(img, {lx, ly}, {lx + 30, ly}, cv::Scalar(200, 90, 0), 2);
  cv::putText(img, "NMPC with avoidance", {lx + 38, ly + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black,
              1, cv::LINE_AA);
  cv::line(img, {lx, ly + 22}, {lx + 30, ly + 22}, cv::Scalar(160, 160, 160), 2);
  cv::putText(img, "avoidance off (negative control)", {lx + 38, ly + 27},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  cv::line(img, {lx, ly + 44}, {lx + 30, ly + 44}, cv::Scalar(0, 0, 220), 2);
  cv::putText(img, "minimum distance 1 m", {lx + 38, ly + 49}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              black, 1, cv::LINE_AA);
  cv::imwrite(path, img);
}

int Main(int argc, char** argv) {
  std::string report, plot, config;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--report") && i + 1 < argc) {
      report = argv[++i];
    } else if (!std::strcmp(argv[i], "--plot") && i + 1 < argc) {
      plot = argv[++i];
    } else if (!std::strcmp(argv[i], "--config") && i + 1 < argc) {
      config = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s --report FILE.json [--plot FILE.png] [--config FILE]\n",
                   argv[0]);
      return 2;
    }
  }
  if (report.empty()) {
    std::fprintf(stderr, "usage: %s --report FILE.json [--plot FILE.png]\n", argv[0]);
    return 2;
  }
  PositionControllerOptions o = DefaultControllerOptions();
  if (!config.empty()) {
    const std::string err = LoadPositionControllerYaml(config, &o);
    if (!err.empty()) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return 1;
    }
  }
  const Timing t0 = MeasureSolve(o, 0), t2 = MeasureSolve(o, 2), t5 = MeasureSolve(o, 5);
  const StepResult step = RunStep(o, 2.0);
  const OffsetResult offset = RunOffset(o, 0.3, Eigen::Vector3d(3, 0, 0));
  PositionControllerOptions no_obs = o;
  no_obs.enable_disturbance_observer = false;
  const OffsetResult offset_no = RunOffset(no_obs, 0.3, Eigen::Vector3d(3, 0, 0));
  const OffsetResult offset_noisy = RunOffset(o, 0.3, Eigen::Vector3d(3, 0, 0), 20.0, 0.02, 0.05);
  const SameGoalResult same = RunSameGoal(o, true);
  const SameGoalResult same_no = RunSameGoal(o, false);
  const CrossingResult cross = RunCrossing(o, true);
  const CrossingResult cross_no = RunCrossing(o, false);
  StaticResult static1, static5;
  const Timing ts1 = MeasureStaticSolve(o, 1, &static1), ts5 = MeasureStaticSolve(o, 5, &static5);
  std::vector<std::pair<StaticCase, std::pair<StaticResult, StaticResult>>> modes;
  for (StaticCase c : {StaticCase::kSweepThrough, StaticCase::kServoBeside,
                       StaticCase::kDescentBeside}) {
    modes.push_back({c, {RunStaticObstacle(o, c, 1, true), RunStaticObstacle(o, c, 1, false)}});
  }
  const SpoofResult spoof = RunSpoofedAgentAbove(o, true);
  const SpoofResult spoof_no = RunSpoofedAgentAbove(o, false);

  std::ostringstream j;
  j << std::fixed << std::setprecision(4) << "{\n";
  auto timing = [&](const char* key, const Timing& t, bool last) {
    j << "    \"" << key << "\": {\"median\": " << t.median_us << ", \"p99\": " << t.p99_us
      << ", \"cpu_median\": " << t.cpu_median_us << ", \"cpu_p99\": " << t.cpu_p99_us
      << ", \"samples\": " << t.samples << "}" << (last ? "\n" : ",\n");
  };
  j << "  \"solve_us\": {\n";
  timing("obstacles_0", t0, false);
  timing("obstacles_2", t2, false);
  timing("obstacles_5", t5, false);
  timing("static_1", ts1, false);
  timing("static_5", ts5, true);
  j << "  },\n";
  j << "  \"static_clearance_m\": " << o.static_clearance_m << ",\n";
  j << "  \"static_5_boxes_in_qp_max\": " << static5.max_static_boxes_in_qp << ",\n";
  for (const auto& [c, r] : modes) {
    j << "  \"static_" << ToString(c) << "_min_clearance_m\": " << r.first.min_clearance_m
      << ",\n";
    j << "  \"static_" << ToString(c) << "_min_clearance_no_constraints_m\": "
      << r.second.min_clearance_m << ",\n";
  }
  j << "  \"spoofed_agent_min_height_m\": " << spoof.min_z_m << ",\n";
  j << "  \"spoofed_agent_min_height_no_floor_m\": " << spoof_no.min_z_m << ",\n";
  j << "  \"step_overshoot_pct\": " << step.overshoot_pct << ",\n";
  j << "  \"step_settle_s\": " << step.settle_s << ",\n";
  j << "  \"offset_error_m\": " << offset.offset_error_m << ",\n";
  j << "  \"offset_error_no_observer_m\": " << offset_no.offset_error_m << ",\n";
  j << "  \"offset_error_noisy_odometry_m\": " << offset_noisy.offset_error_m << ",\n";
  j << "  \"f_ext_estimate_n\": [" << offset.f_ext_n.x() << ", " << offset.f_ext_n.y() << ", "
    << offset.f_ext_n.z() << "],\n";
  j << "  \"same_goal_min_separation_m\": " << same.min_separation_m << ",\n";
  j << "  \"same_goal_min_separation_no_avoidance_m\": " << same_no.min_separation_m << ",\n";
  j << "  \"same_goal_winner_goal_error_m\": " << same.winner_goal_error_m << ",\n";
  j << "  \"same_goal_loser_hold_distance_m\": " << same.loser_final_distance_m << ",\n";
  j << "  \"crossing_min_separation_m\": " << cross.min_separation_m << ",\n";
  j << "  \"crossing_min_separation_no_avoidance_m\": " << cross_no.min_separation_m << ",\n";
  j << "  \"crossing_max_goal_error_m\": " << cross.max_goal_error_m << ",\n";
  j << "  \"step_max_pitch_cmd_rad\": " << step.max_pitch_cmd_rad << ",\n";
  j << "  \"max_tilt_rad\": " << o.nmpc.max_tilt_rad << ",\n";
  j << "  \"horizon_nodes\": " << o.nmpc.horizon_nodes << ",\n";
  j << "  \"horizon_s\": " << o.nmpc.horizon_nodes * o.nmpc.node_dt_s << "\n";
  j << "}\n";
  std::ofstream f(report);
  if (!f) {
    std::fprintf(stderr, "cannot write %s\n", report.c_str());
    return 1;
  }
  f << j.str();
  std::printf("%s", j.str().c_str());
  if (!plot.empty()) Plot(same, same_no, o.min_distance_m, plot);
  return 0;
}

}  // namespace
}  // namespace magpie::control

int main(int argc, char** argv) { return magpie::control::Main(argc, argv); }
