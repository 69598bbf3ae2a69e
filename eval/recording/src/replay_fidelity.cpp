#include "magpie/recording/replay_fidelity.hpp"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "magpie/recording/mcap_reader.hpp"
#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/sim/mission_runner.hpp"
#include "magpie/sim/scenario.hpp"
#include "nav_msgs/msg/odometry.hpp"

namespace magpie::recording {
namespace fs = std::filesystem;

namespace {

constexpr const char* kInProcessProfile = "magpie_participant_inprocess";

std::string SourceDir() { return MAGPIE_SOURCE_DIR; }

// A number as magpie_mission writes the scenario's parameters into an agent's config
// (precision 12), so the replayed estimator is given exactly the same values.
std::string Num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

std::string YamlList(const std::vector<std::string>& items, bool quoted) {
  std::string s = "[";
  for (size_t i = 0; i < items.size(); ++i) {
    s += (i ? ", " : "") + (quoted ? "\"" + items[i] + "\"" : items[i]);
  }
  return s + "]";
}

bool WriteText(const std::string& path, const std::string& text, std::string* error) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) {
    if (error) *error = "cannot write " + path;
    return false;
  }
  return true;
}

// "imu|gnss/fix|..." of a topic list.
std::string Alternatives(const std::vector<std::string>& topics) {
  std::string s;
  for (const auto& t : topics) s += (s.empty() ? "" : "|") + t;
  return s;
}

}  // namespace

const std::vector<std::string>& EstimatorInputs() {
  static const std::vector<std::string> topics = {"imu", "gnss/fix", "vio/odometry",
                                                  "magnetic_field"};
  return topics;
}

const std::vector<std::string>& EstimatorOutputs() {
  static const std::vector<std::string> topics = {"odometry", "estimator/status"};
  return topics;
}

bool RecordMission(const FidelityOptions& options, RecordedMission* out, std::string* error) {
  std::error_code ec;
  fs::create_directories(options.work_dir, ec);
  std::vector<std::string> recorded = EstimatorInputs();
  recorded.insert(recorded.end(), EstimatorOutputs().begin(), EstimatorOutputs().end());
  std::vector<std::string> wait = EstimatorInputs();
  wait.push_back("odometry");
  // Every agent's container: the flight stack of common.yaml plus the recorder.
  const std::string config = options.work_dir + "/record_agent.yaml";
  if (!WriteText(config,
                 "# replay fidelity: the flight stack and the recorder, log time on the "
                 "simulated clock\ninclude: " + SourceDir() + "/bringup/common.yaml\n"
                 "components:\n  recorder:\n    plugin: magpie_recorder\n    parameters:\n"
                 "      output_path: \"" + options.work_dir + "/{agent}.mcap\"\n"
                 "      log_time: clock\n"
                 "      topics: [\"rt/[^/]+/(" + Alternatives(recorded) + ")\"]\n"
                 "      wait_for_topics: " + YamlList(wait, false) + "\n",
                 error)) {
    return false;
  }
  sim::MissionRunOptions m;
  m.scenario_file = options.scenario_file;
  m.agent_config = config;
  m.work_dir = options.work_dir + "/mission";
  m.time_limit_s = options.sim_time_s;
  m.progress_period_s = 0.0;
  m.speed = 0.0;  // lockstep, as fast as possible
  m.camera_width = options.camera_width;
  m.camera_height = options.camera_height;
  sim::MissionReport report;
  if (!sim::RunMission(m, &report, error)) return false;
  *out = RecordedMission();
  out->outcome = report.outcome;
  out->sim_time_s = report.sim_time_s;
  out->wall_time_s = report.wall_time_s;
  for (const auto& a : report.agents) {
    const std::string f = options.work_dir + "/" + a.id + ".mcap";
    if (!fs::exists(f)) {
      if (error) *error = "the recorder of " + a.id + " wrote no " + f;
      return false;
    }
    out->files[a.id] = f;
  }
  return true;
}

bool ReplayEstimator(const EstimatorReplayOptions& o, ReplayStats* stats, std::string* error) {
  auto fail = [error](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  const bool lockstep = o.mode == ReplayMode::kLockstep || o.mode == ReplayMode::kLockstepPerMessage;
  if (!lockstep && !(o.rate > 0.0)) {
    return fail("wall-clock replay: expected a rate > 0, got " + std::to_string(o.rate));
  }
  const sim::ScenarioLoadResult loaded = sim::LoadScenarioFile(o.fidelity.scenario_file);
  if (!loaded.ok()) return fail(loaded.ErrorText());
  const sim::Scenario& scenario = *loaded.scenario;
  const int index = scenario.AgentIndex(o.agent);
  if (index < 0) {
    return fail(o.fidelity.scenario_file + ": agents: expected an agent '" + o.agent + "'");
  }
  // The agent's estimator as magpie_mission configures it (common.yaml + the scenario's
  // geodetic origin and antenna offset), and the recorder for its odometry.
  const auto& g = scenario.geodetic_origin;
  const Eigen::Vector3d a = scenario.agents[static_cast<size_t>(index)].sensors.gps.antenna_offset_B_m;
  const std::string config_path = o.fidelity.work_dir + "/replay_" + o.agent + ".yaml";
  if (!WriteText(config_path,
                 "# replay fidelity: the state estimator alone, and the recorder of its output\n"
                 "include: " + SourceDir() + "/bringup/common.yaml\nagent_id: " + o.agent + "\n"
                 "components:\n  state_estimation:\n    parameters:\n"
                 "      geodetic_origin: " +
                     YamlList({Num(g.latitude_deg), Num(g.longitude_deg), Num(g.altitude_m)}, false) +
                     "\n      gnss_antenna_B_m: " +
                     YamlList({Num(a.x()), Num(a.y()), Num(a.z())}, false) +
                     "\n  recorder:\n    plugin: magpie_recorder\n    parameters:\n"
                     "      output_path: \"" + o.output + "\"\n"
                     "      log_time: clock\n"
                     "      topics: [\"rt/" + o.agent + "/odometry\"]\n"
                     "      wait_for_topics: [odometry]\n",
                 error)) {
    return false;
  }
  runtime::ContainerConfig config;
  if (!runtime::LoadContainerConfig(config_path, &config, error)) return false;
  config.components.erase(
      std::remove_if(config.components.begin(), config.components.end(),
                     [](const runtime::ComponentConfig& c) {
                       return c.name != "state_estimation" && c.name != "recorder";
                     }),
      config.components.end());
  std::string e;
  const int domain = runtime::ReserveLocalDomain(31, &e);
  if (domain < 0) return fail(e);
  config.domain_id = domain;
  config.participant_profile = kInProcessProfile;
  // Lockstep: the replay drives this executor's clock. Wall clock: the container follows the
  // replayed rt/clock, as a container with clock: sim does, or runs on the wall clock.
  config.clock = o.mode == ReplayMode::kWallClock ? "sim" : "wall";
  runtime::SimClock clock;
  runtime::WallClock wall_clock;
  runtime::Executor executor(o.mode == ReplayMode::kWallClockInline
                                 ? static_cast<runtime::Clock&>(wall_clock)
                                 : static_cast<runtime::Clock&>(clock));
  auto container = runtime::Container::Create(config, executor, error);
  if (!container) return false;

  ReplayOptions r;
  r.file = o.log;
  r.domain_id = domain;
  r.qos_file = SourceDir() + "/bringup/qos_profiles.xml";
  r.participant_profile = kInProcessProfile;
  r.topics.include = {"rt/" + o.agent + "/(" + Alternatives(EstimatorInputs()) + ")"};
  r.wait_for_readers_s = 30.0;
  if (lockstep) {
    r.lockstep_executor = &executor;
    r.lockstep_clock = &clock;
    r.lockstep_group_instants = o.mode == ReplayMode::kLockstep;
    r.rate = 0.0;
  } else {
    r.rate = o.rate;
    r.clock = true;
    r.clock_hz = 400.0;  // the simulator's physics rate
  }
  auto replayer = Replayer::Create(r, error);
  if (!replayer) return false;
  bool ok = false;
  if (lockstep) {
    ok = replayer->Run(nullptr, error);
  } else {
    std::thread spin([&executor] { executor.Spin(); });
    ok = replayer->Run(nullptr, error);
    // The last samples' callbacks: the executor takes what is queued within a few ms.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    executor.Shutdown();
    spin.join();
  }
  container.reset();  // the recorder closes its file (summary and metadata)
  if (stats) *stats = replayer->stats();
  return ok;
}

bool ReadOdometry(const std::string& file, const std::string& topic,
                  std::vector<OdometrySample>* out, std::string* error) {
  McapReader reader;
  if (!reader.Open(file, error)) return false;
  out->clear();
  nav_msgs::msg::OdometryPubSubType type;
  McapMessage m;
  while (reader.Next(&m)) {
    if (reader.channels().at(m.channel_id).topic != topic) continue;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(m.data.size()));
    std::memcpy(payload.data, m.data.data(), m.data.size());
    payload.length = static_cast<uint32_t>(m.data.size());
    nav_msgs::msg::Odometry odom;
    if (!type.deserialize(&payload, &odom)) {
      if (error) {
        *error = file + ": " + topic + " message " + std::to_string(m.sequence) +
                 ": expected a nav_msgs/Odometry, does not decode";
      }
      return false;
    }
    OdometrySample s;
    s.stamp_ns = static_cast<int64_t>(odom.header().stamp().sec()) * 1000000000LL +
                 odom.header().stamp().nanosec();
    s.log_time_ns = m.log_time_ns;
    s.p = {odom.pose().pose().position().x(), odom.pose().pose().position().y(),
           odom.pose().pose().position().z()};
    s.cdr = m.data;
    out->push_back(std::move(s));
  }
  if (!reader.error().empty()) {
    if (error) *error = reader.error();
    return false;
  }
  return true;
}

OdometryComparison CompareOdometry(const std::vector<OdometrySample>& original,
                                   const std::vector<OdometrySample>& replayed) {
  OdometryComparison c;
  c.original = original.size();
  c.replayed = replayed.size();
  std::map<int64_t, const OdometrySample*> by_stamp;
  for (const OdometrySample& s : replayed) {
    if (!by_stamp.emplace(s.stamp_ns, &s).second) ++c.duplicates;
  }
  std::map<int64_t, bool> seen;
  double sum_sq = 0.0;
  for (const OdometrySample& s : original) {
    if (!seen.emplace(s.stamp_ns, true).second) {
      ++c.duplicates;
      continue;
    }
    const auto it = by_stamp.find(s.stamp_ns);
    if (it == by_stamp.end()) {
      ++c.missing;
      continue;
    }
    ++c.matched;
    if (it->second->cdr == s.cdr) {
      ++c.bit_identical;
    } else if (c.first_difference_ns < 0) {
      c.first_difference_ns = s.stamp_ns;
    }
    const double d = (it->second->p - s.p).norm();
    if (d > 1e-3) ++c.above_1mm;
    sum_sq += d * d;
    if (d > c.max_position_diff_m) {
      c.max_position_diff_m = d;
      c.max_at_stamp_ns = s.stamp_ns;
    }
  }
  for (const auto& [stamp, s] : by_stamp) c.extra += seen.count(stamp) ? 0 : 1;
  c.rms_position_diff_m = c.matched > 0 ? std::sqrt(sum_sq / static_cast<double>(c.matched)) : 0.0;
  return c;
}

std::string OdometryComparison::Summary() const {
  char buf[400];
  std::snprintf(buf, sizeof(buf),
                "%zu original, %zu replayed, %zu matched by stamp (%zu missing, %zu extra), "
                "%zu bit-identical; position difference max %.3g m",
                original, replayed, matched, missing, extra, bit_identical, max_position_diff_m);
  std::string s = buf;
  if (max_position_diff_m > 0.0) {
    std::snprintf(buf, sizeof(buf), " (at %.4f s), rms %.3g m, %zu above 1 mm",
                  1e-9 * static_cast<double>(max_at_stamp_ns), rms_position_diff_m, above_1mm);
    s += buf;
  }
  if (first_difference_ns >= 0) {
    std::snprintf(buf, sizeof(buf), "; first differing sample at %.4f s",
                  1e-9 * static_cast<double>(first_difference_ns));
    s += buf;
  }
  return s;
}

}  // namespace magpie::recording
