// magpie_eval_replay_fidelity: how faithfully a recorded simulated mission replays into the
// estimator alone. Records the mission (recorder component in every container, log time on the
// simulated clock), then for each agent replays its recorded estimator inputs into a container
// running only state_estimation, records its odometry and compares it with the recorded one by
// header stamp: in lockstep (the replay drives the container's executor and clock instant by
// instant), in lockstep one message at a time (callbacks after each message instead of after
// each instant: the within-instant delivery order becomes the log order) and, with --wall-rate
// F, paced by wall time at F x log speed, twice: into a container that follows the replayed
// rt/clock (clock: sim) on its own thread, and into one on the wall clock, where DDS listener
// threads run the callbacks at once when the executor is idle (inline dispatch). Figures in
// docs/results.md ("Flight logs").
//   magpie_eval_replay_fidelity [--scenario FILE] [--seconds S] [--agent ID ...]
//                               [--wall-rate F] [--camera WxH] [--out DIR]
//        magpie_eval_replay_fidelity --compare ORIGINAL.mcap REPLAYED.mcap [--agent ID]
// (--camera: the simulated camera, default 160x120; the estimator does not see it, the mission
// does: a larger one finds more objects and flies longer.)
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "magpie/recording/mcap_info.hpp"
#include "magpie/recording/replay_fidelity.hpp"

namespace {

double Number(const std::string& flag, const std::string& v, double lo) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(d >= lo)) {
    std::fprintf(stderr, "magpie_eval_replay_fidelity: %s: expected a number >= %g, got '%s'\n",
                 flag.c_str(), lo, v.c_str());
    std::exit(2);
  }
  return d;
}

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace magpie::recording;
  FidelityOptions f;
  f.scenario_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/two_agents_small.yaml";
  f.sim_time_s = 120.0;
  f.work_dir = (std::filesystem::temp_directory_path() /
                ("magpie_replay_fidelity_" + std::to_string(getpid())))
                   .string();
  std::vector<std::string> agents;
  double wall_rate = 0.0;
  std::vector<std::string> compare;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_replay_fidelity: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scenario") {
      f.scenario_file = next();
    } else if (a == "--seconds") {
      f.sim_time_s = Number(a, next(), 1.0);
    } else if (a == "--agent") {
      agents.push_back(next());
    } else if (a == "--wall-rate") {
      wall_rate = Number(a, next(), 0.0);
    } else if (a == "--camera") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%dx%d", &f.camera_width, &f.camera_height) != 2 ||
          f.camera_width < 16 || f.camera_height < 16) {
        std::fprintf(stderr, "magpie_eval_replay_fidelity: --camera: expected WxH (at least "
                             "16x16), got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--compare") {
      compare = {next(), next()};
    } else if (a == "--out") {
      f.work_dir = next();
    } else {
      std::fprintf(stderr,
                   "usage: magpie_eval_replay_fidelity [--scenario FILE] [--seconds S] "
                   "[--agent ID ...] [--wall-rate F] [--camera WxH] [--out DIR]\n"
                   "       magpie_eval_replay_fidelity --compare ORIGINAL.mcap REPLAYED.mcap "
                   "[--agent ID]\n");
      return 2;
    }
  }
  std::string error;
  if (!compare.empty()) {  // two existing files: ORIGINAL REPLAYED, the first --agent's odometry
    const std::string topic = "/" + (agents.empty() ? std::string("mav1") : agents[0]) + "/odometry";
    std::vector<OdometrySample> original, replayed;
    if (!ReadOdometry(compare[0], topic, &original, &error) ||
        !ReadOdometry(compare[1], topic, &replayed, &error)) {
      std::fprintf(stderr, "magpie_eval_replay_fidelity: %s\n", error.c_str());
      return 1;
    }
    std::printf("%s: %s\n", topic.c_str(), CompareOdometry(original, replayed).Summary().c_str());
    return 0;
  }
  RecordedMission mission;
  if (!RecordMission(f, &mission, &error)) {
    std::fprintf(stderr, "magpie_eval_replay_fidelity: recording: %s\n", error.c_str());
    return 1;
  }
  std::map<std::string, std::string>& files = mission.files;
  std::printf("recorded %s: %s after %.1f s simulated (%.1f s wall), %zu agents, in %s\n",
              f.scenario_file.c_str(), mission.outcome.c_str(), mission.sim_time_s,
              mission.wall_time_s, files.size(), f.work_dir.c_str());
  auto t0 = std::chrono::steady_clock::now();
  if (agents.empty()) {
    for (const auto& [id, file] : files) agents.push_back(id);
  }
  int failures = 0;
  for (const std::string& agent : agents) {
    if (!files.count(agent)) {
      std::fprintf(stderr, "magpie_eval_replay_fidelity: --agent %s: not in the scenario\n",
                   agent.c_str());
      return 2;
    }
    McapFileInfo info;
    if (ReadMcapInfo(files[agent], &info, &error) && info.recorder) {
      std::printf("%s: recording %llu messages, %llu dropped\n", agent.c_str(),
                  static_cast<unsigned long long>(info.recorder->written),
                  static_cast<unsigned long long>(info.recorder->dropped));
    }
    std::vector<OdometrySample> original;
    if (!ReadOdometry(files[agent], "/" + agent + "/odometry", &original, &error)) {
      std::fprintf(stderr, "magpie_eval_replay_fidelity: %s\n", error.c_str());
      return 1;
    }
    std::vector<std::pair<ReplayMode, double>> runs = {{ReplayMode::kLockstep, 0.0},
                                                       {ReplayMode::kLockstepPerMessage, 0.0}};
    if (wall_rate > 0.0) {
      runs.emplace_back(ReplayMode::kWallClock, wall_rate);
      runs.emplace_back(ReplayMode::kWallClockInline, wall_rate);
    }
    for (const auto& [mode, rate] : runs) {
      EstimatorReplayOptions r;
      r.fidelity = f;
      r.agent = agent;
      r.log = files[agent];
      r.mode = mode;
      r.rate = rate;
      char rate_text[32];
      std::snprintf(rate_text, sizeof(rate_text), "%g", rate);
      const std::string name = mode == ReplayMode::kLockstep             ? "lockstep"
                               : mode == ReplayMode::kLockstepPerMessage ? "lockstep-per-message"
                               : mode == ReplayMode::kWallClock
                                   ? std::string("wall-clock-x") + rate_text + "-sim-clock"
                                   : std::string("wall-clock-x") + rate_text + "-inline";
      r.output = f.work_dir + "/replay_" + agent + "_" + name + ".mcap";
      ReplayStats stats;
      t0 = std::chrono::steady_clock::now();
      if (!ReplayEstimator(r, &stats, &error)) {
        std::fprintf(stderr, "magpie_eval_replay_fidelity: %s %s: %s\n", agent.c_str(),
                     name.c_str(), error.c_str());
        ++failures;
        continue;
      }
      const double wall = Since(t0);
      std::vector<OdometrySample> replayed;
      if (!ReadOdometry(r.output, "/" + agent + "/odometry", &replayed, &error)) {
        std::fprintf(stderr, "magpie_eval_replay_fidelity: %s\n", error.c_str());
        return 1;
      }
      const OdometryComparison c = CompareOdometry(original, replayed);
      std::printf("%s %s: %llu inputs replayed in %.1f s: %s\n", agent.c_str(), name.c_str(),
                  static_cast<unsigned long long>(stats.published), wall, c.Summary().c_str());
    }
  }
  return failures == 0 ? 0 : 1;
}
