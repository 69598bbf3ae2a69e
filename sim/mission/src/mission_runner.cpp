#include "magpie/sim/mission_runner.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDescription.hpp>

#include "faulty_members.hpp"
#include "intruders.hpp"
#include "magpie/bridge/bridge.hpp"
#include "magpie/planning/polygon.hpp"
#include "magpie/position_control/options_yaml.hpp"
#include "magpie/planning/region_split.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/discovery.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/sim/sim_bridge.hpp"
#include "magpie_msgs/msg/mission_command.hpp"
#include "magpie_msgs/msg/mission_status.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "nav_msgs/msg/odometry.hpp"

#ifndef MAGPIE_SOURCE_DIR
#define MAGPIE_SOURCE_DIR "."
#endif

namespace magpie::sim {
namespace rt = magpie::runtime;
namespace fs = std::filesystem;

namespace {

// Every participant of the run is in this process: no wall-clock lease to expire (qos_profiles.xml).
constexpr const char* kInProcessProfile = "magpie_participant_inprocess";

using rt::StampNs;

rt::GivenValue Scalar(const std::string& v, const std::string& origin) {
  rt::GivenValue g;
  g.scalar = v;
  g.origin = origin;
  return g;
}

rt::GivenValue List(const std::vector<double>& values, const std::string& origin) {
  rt::GivenValue g;
  g.is_sequence = true;
  for (double v : values) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    g.sequence.push_back(s.str());
  }
  g.origin = origin;
  return g;
}

std::vector<double> Flat(const std::vector<Eigen::Vector2d>& polygon) {
  std::vector<double> out;
  for (const auto& p : polygon) {
    out.push_back(p.x());
    out.push_back(p.y());
  }
  return out;
}

// The operator's view, over DDS like any ground station: every agent's mission status and
// odometry (for the estimation error against the simulator's truth).
class Observer : public rt::Component {
 public:
  Observer(const World* world, std::vector<std::string> agents, bool trace_first)
      : world_(world), agents_(std::move(agents)), trace_first_(trace_first),
        status_(agents_.size()), modes_(agents_.size()), last_team_note_(agents_.size()),
        sq_error_(agents_.size(), 0.0),
        samples_(agents_.size(), 0) {}
  const magpie_msgs::msg::MissionStatus& status(size_t i) const { return status_[i]; }
  const std::vector<std::pair<double, std::string>>& modes(size_t i) const { return modes_[i]; }
  // "t s: agent: team: ... lost; taking over ..." notes of the region takeover, in order.
  const std::vector<std::string>& takeovers() const { return takeovers_; }
  const std::vector<TraceSample>& trace() const { return trace_; }
  // The ground station's command (issuer "ground"): published now, each addressed agent's
  // answer collected from its MissionStatus.
  void SendCommand(uint8_t code, int target, int64_t now_ns) {
    static const char* names[] = {"none", "start", "pause", "resume", "return_and_land", "land"};
    CommandReport c;
    c.t_s = rt::NsToS(now_ns);
    c.command = code < 6 ? names[code] : "unknown";
    c.target = target >= 0 ? agents_[static_cast<size_t>(target)] : "";
    c.sequence = static_cast<uint32_t>(commands_.size() + 1);
    for (size_t i = 0; i < agents_.size(); ++i) {
      if (target < 0 || static_cast<size_t>(target) == i) c.answers.push_back({agents_[i], -1.0, "", ""});
    }
    magpie_msgs::msg::MissionCommand m;
    rt::SetStampNs(m.header().stamp(), now_ns);
    m.issuer("ground");
    m.sequence_number(c.sequence);
    m.command(code);
    m.target(c.target);
    commands_.push_back(c);
    command_pub_->Publish(m);
  }
  const std::vector<CommandReport>& commands() const { return commands_; }
  double rmse(size_t i) const {
    return samples_[i] ? std::sqrt(sq_error_[i] / static_cast<double>(samples_[i])) : 0.0;
  }

 protected:
  rt::CallbackReturn OnConfigure() override {
    for (size_t i = 0; i < agents_.size(); ++i) {
      subs_status_.push_back(CreateSubscription<magpie_msgs::msg::MissionStatus>(
          "rt/" + agents_[i] + "/mission_status", "latched",
          [this, i](const magpie_msgs::msg::MissionStatus& m) {
            if (m.command_issuer() == "ground" && m.command_sequence() >= 1 &&
                m.command_sequence() <= commands_.size()) {
              CommandReport& c = commands_[m.command_sequence() - 1];
              for (auto& a : c.answers) {
                if (a.agent != agents_[i] || a.delay_s >= 0.0) continue;
                a.delay_s = rt::NsToS(StampNs(m.header().stamp())) - c.t_s;
                a.result = m.command_result();
                a.state = m.state();
              }
            }
            if (modes_[i].empty() || modes_[i].back().second != m.state()) {
              modes_[i].emplace_back(rt::NsToS(StampNs(m.header().stamp())), m.state());
            }
            const std::string& why = m.transition_reason();
            if (why.rfind("team: ", 0) == 0 && why != last_team_note_[i]) {
              last_team_note_[i] = why;
              takeovers_.push_back(std::to_string(rt::NsToS(StampNs(m.header().stamp()))) +
                                   " s: " + agents_[i] + ": " + why);
            }
            status_[i] = m;
          }));
      subs_odom_.push_back(CreateSubscription<nav_msgs::msg::Odometry>(
          "rt/" + agents_[i] + "/odometry", "sensor",
          [this, i](const nav_msgs::msg::Odometry& m) { OnOdometry(i, m); }));
    }
    command_pub_ = CreatePublisher<magpie_msgs::msg::MissionCommand>("rt/swarm/mission_command",
                                                                     "mission_command");
    if (trace_first_ && !agents_.empty()) {
      sub_tracks_ = CreateSubscription<magpie_msgs::msg::ObjectTracks>(
          "rt/" + agents_[0] + "/object_tracks", "sensor",
          [this](const magpie_msgs::msg::ObjectTracks& m) { OnTracks(m); });
    }
    return rt::CallbackReturn::kSuccess;
  }

 private:
  // Error of the first agent's best confirmed track: distance (horizontal) to the nearest
  // object still on the ground, at the track's stamp (evaluation reads the truth).
  void OnTracks(const magpie_msgs::msg::ObjectTracks& m) {
    double best = std::numeric_limits<double>::quiet_NaN();
    for (const auto& t : m.tracks()) {
      if (!t.confirmed()) continue;
      const Eigen::Vector2d p(t.position().x(), t.position().y());
      for (const auto& o : world_->objects()) {
        if (o.status != ObjectStatus::kOnGround) continue;
        const double e = (o.p_W.head<2>() - p).norm();
        if (!(e >= best)) best = e;
      }
    }
    last_track_error_m_ = best;
    last_tracks_ns_ = world_->now_ns();
  }
  void OnOdometry(size_t i, const nav_msgs::msg::Odometry& m) {
    // Decimate: one sample in ten per agent is plenty for an RMSE.
    if (++odom_count_[i] % 10 != 0) return;
    const MulticopterState& s = world_->vehicle_state(static_cast<int>(i));
    if (trace_first_ && i == 0) {
      TraceSample ts;
      ts.t_s = rt::NsToS(world_->now_ns());
      ts.altitude_m = s.p_WB.z();
      ts.track_error_m = world_->now_ns() - last_tracks_ns_ <= 500'000'000
                             ? last_track_error_m_
                             : std::numeric_limits<double>::quiet_NaN();
      ts.mode = status_[0].state();
      trace_.push_back(ts);
    }
    // Flight only: on the ground the estimate is not used (see docs/running.md, known issues).
    if (s.on_ground) return;
    const double lag_s = rt::NsToS(world_->now_ns() - StampNs(m.header().stamp()));
    if (lag_s < 0.0 || lag_s > 0.05) return;
    const Eigen::Vector3d truth = s.p_WB - s.v_WB_W * lag_s;  // truth at the estimate's stamp
    const auto& p = m.pose().pose().position();
    sq_error_[i] += (Eigen::Vector3d(p.x(), p.y(), p.z()) - truth).squaredNorm();
    ++samples_[i];
  }
  const World* world_;
  std::vector<std::string> agents_;
  bool trace_first_;
  std::vector<magpie_msgs::msg::MissionStatus> status_;
  std::vector<std::vector<std::pair<double, std::string>>> modes_;
  std::vector<std::string> takeovers_;
  std::vector<CommandReport> commands_;
  std::shared_ptr<rt::Publisher<magpie_msgs::msg::MissionCommand>> command_pub_;
  std::vector<std::string> last_team_note_;
  std::vector<TraceSample> trace_;
  double last_track_error_m_ = std::numeric_limits<double>::quiet_NaN();
  int64_t last_tracks_ns_ = std::numeric_limits<int64_t>::min() / 2;
  std::shared_ptr<rt::Subscription<magpie_msgs::msg::ObjectTracks>> sub_tracks_;
  std::vector<double> sq_error_;
  std::vector<uint64_t> samples_;
  std::vector<uint64_t> odom_count_ = std::vector<uint64_t>(agents_.size(), 0);
  std::vector<std::shared_ptr<rt::Subscription<magpie_msgs::msg::MissionStatus>>> subs_status_;
  std::vector<std::shared_ptr<rt::Subscription<nav_msgs::msg::Odometry>>> subs_odom_;
};

// Discovery of participants in one process still runs on DDS threads, in wall time; the lockstep
// clock would race ahead of it and lose the first samples nondeterministically. So before time
// starts, wait until every writer has matched every reader of its topic in this process, and
// every reader every writer: both ends discover each other separately, and a reader that has not
// yet matched a writer drops the samples that writer hands it.
bool WaitForLocalMatching(const std::vector<rt::Context*>& contexts, double timeout_s,
                          std::string* error) {
  namespace dds = eprosima::fastdds::dds;
  std::map<std::string, int> readers_per_topic, writers_per_topic;
  std::vector<dds::DataWriter*> writers;
  std::vector<dds::DataReader*> readers;
  for (rt::Context* c : contexts) {
    std::vector<dds::DataReader*> r;
    c->dds_subscriber()->get_datareaders(r);
    for (auto* x : r) ++readers_per_topic[x->get_topicdescription()->get_name()];
    readers.insert(readers.end(), r.begin(), r.end());
    std::vector<dds::DataWriter*> w;
    c->dds_publisher()->get_datawriters(w);
    for (auto* x : w) ++writers_per_topic[x->get_topic()->get_name()];
    writers.insert(writers.end(), w.begin(), w.end());
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    std::string missing;
    for (auto* w : writers) {
      dds::PublicationMatchedStatus st;
      w->get_publication_matched_status(st);
      const std::string topic = w->get_topic()->get_name();
      if (st.current_count < readers_per_topic[topic]) missing = topic;
    }
    for (auto* r : readers) {
      dds::SubscriptionMatchedStatus st;
      r->get_subscription_matched_status(st);
      const std::string topic = r->get_topicdescription()->get_name();
      if (st.current_count < writers_per_topic[topic]) missing = topic;
    }
    if (missing.empty()) return true;
    if (std::chrono::steady_clock::now() > deadline) {
      if (error) *error = "DDS discovery inside the process did not complete within " +
                          std::to_string(timeout_s) + " s (e.g. " + missing + ")";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void SetParameter(rt::ContainerConfig* config, const std::string& component,
                  const std::string& key, rt::GivenValue value) {
  for (auto& c : config->components) {
    if (c.name == component) c.parameters[key] = std::move(value);
  }
}

// The scenario-specific parameters of agent i (the same for both modes).
struct Override {
  std::string component, key;
  rt::GivenValue value;
};

std::vector<Override> AgentOverrides(const Scenario& scenario, int i, int n, const std::string& octomap,
                                     double camera_rate_hz, const std::string& origin) {
  std::vector<Override> o;
  o.push_back({"mission", "agent_index", Scalar(std::to_string(i), origin)});
  o.push_back({"mission", "num_agents", Scalar(std::to_string(n), origin)});
  o.push_back({"mission", "arena_boundary_m", List(Flat(scenario.boundary), origin)});
  if (!scenario.regions.empty()) {
    o.push_back({"mission", "region_m", List(Flat(scenario.regions[i]), origin)});
    std::vector<double> team;  // every agent's region, for the takeover: n, x0, y0, ...
    for (const auto& r : scenario.regions) {
      team.push_back(static_cast<double>(r.size()));
      const std::vector<double> flat = Flat(r);
      team.insert(team.end(), flat.begin(), flat.end());
    }
    o.push_back({"mission", "team_regions_m", List(team, origin)});
  }
  o.push_back({"mission", "drop_zone_m",
               List({scenario.drop_zone.center.x(), scenario.drop_zone.center.y(),
                     scenario.drop_zone.height_m}, origin)});
  o.push_back({"mission", "drop_size_m", List({scenario.drop_zone.size.x(), scenario.drop_zone.size.y()}, origin)});
  o.push_back({"mission", "octomap_file", Scalar(octomap, origin)});
  o.push_back({"position_control", "octomap_file", Scalar(octomap, origin)});
  const auto& g = scenario.geodetic_origin;
  o.push_back({"state_estimation", "geodetic_origin",
               List({g.latitude_deg, g.longitude_deg, g.altitude_m}, origin)});
  const AgentSpec& spec = scenario.agents[i];
  const Eigen::Vector3d a = spec.sensors.gps.antenna_offset_B_m;
  o.push_back({"state_estimation", "gnss_antenna_B_m", List({a.x(), a.y(), a.z()}, origin)});
  o.push_back({"object_detection", "camera_position_B_m",
               List({spec.camera.p_BC_m.x(), spec.camera.p_BC_m.y(), spec.camera.p_BC_m.z()},
                    origin)});
  o.push_back({"object_detection", "camera_rpy_offset_rad",
               List({spec.camera.rpy_offset_rad.x(), spec.camera.rpy_offset_rad.y(),
                     spec.camera.rpy_offset_rad.z()}, origin)});
  // Pre-flight checks: each simulated sensor alive at half its configured rate at least (the
  // camera's: --camera-rate; 0: no camera, not checked).
  auto half = [&](const char* key, double rate_hz) {
    std::ostringstream v;
    v.precision(12);
    v << 0.5 * rate_hz;
    o.push_back({"preflight", key, Scalar(v.str(), origin)});
  };
  half("min_imu_hz", spec.sensors.imu.rate_hz);
  half("min_magnetometer_hz", spec.sensors.magnetometer.rate_hz);
  half("min_vio_hz", spec.sensors.vio.rate_hz);
  half("min_gnss_hz", spec.sensors.gps.rate_hz);
  half("min_battery_hz", spec.sensors.battery.rate_hz);
  half("min_gripper_hz", spec.gripper.rate_hz);
  half("min_camera_hz", camera_rate_hz);
  return o;
}

// The overrides as container YAML (merged key by key over the included agent config).
std::string OverridesYaml(const std::vector<Override>& overrides) {
  std::ostringstream y;
  y << "components:\n";
  std::vector<std::string> done;
  for (const auto& first : overrides) {
    if (std::find(done.begin(), done.end(), first.component) != done.end()) continue;
    done.push_back(first.component);
    y << "  " << first.component << ":\n    parameters:\n";
    for (const auto& o : overrides) {
      if (o.component != first.component) continue;
      y << "      " << o.key << ": ";
      if (o.value.is_sequence) {
        y << "[";
        for (size_t k = 0; k < o.value.sequence.size(); ++k) {
          y << (k ? ", " : "") << o.value.sequence[k];
        }
        y << "]\n";
      } else {
        y << "\"" << o.value.scalar << "\"\n";
      }
    }
  }
  return y.str();
}

// A child process running args (PATH searched), its output in log_path; -1 and *error if it
// cannot be started.
pid_t SpawnProcess(std::vector<std::string> args, const std::string& log_path, std::string* error) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (log_fd < 0) {
    *error = "cannot write " + log_path;
    return -1;
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "magpie_mission: cannot start %s\n", argv[0]);
    ::_exit(127);
  }
  ::close(log_fd);
  if (pid < 0) *error = std::string("fork failed for ") + args[0];
  return pid;
}

// --processes: one magpie_container per agent, started through the launcher prefix (e.g.
// "ip netns exec magpie_{id}"), its output in log_path.
pid_t SpawnContainer(const std::string& launcher, const std::string& id, const std::string& exe,
                     const std::string& config, const std::string& log_path, std::string* error) {
  std::vector<std::string> args;
  std::istringstream words(launcher);
  for (std::string w; words >> w;) {
    for (size_t at; (at = w.find("{id}")) != std::string::npos;) w.replace(at, 4, id);
    args.push_back(w);
  }
  args.push_back(exe);
  args.push_back(config);
  const pid_t pid = SpawnProcess(std::move(args), log_path, error);
  if (pid < 0 && error->rfind("fork", 0) == 0) *error = "fork failed for " + id;
  return pid;
}

// Stops the containers (SIGTERM, then SIGKILL after timeout_s) and reaps them.
void StopContainers(const std::vector<pid_t>& pids, double timeout_s) {
  for (pid_t p : pids) {
    if (p <= 0) continue;
    ::kill(p, SIGCONT);  // a frozen one (freeze event) must run to handle SIGTERM
    ::kill(p, SIGTERM);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (pid_t p : pids) {
    if (p <= 0) continue;
    int status = 0;
    while (::waitpid(p, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(p, SIGKILL);
        ::waitpid(p, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

// --processes: before time starts, every simulator output an agent consumes must have matched
// its reader in the agent's process, and every agent output the simulator or the observer
// reads must have matched its writer (discovery over the network, in wall time).
bool WaitForRemoteMatching(rt::Context* sim_ctx, double timeout_s, std::string* error) {
  namespace dds = eprosima::fastdds::dds;
  std::vector<dds::DataWriter*> writers;
  sim_ctx->dds_publisher()->get_datawriters(writers);
  std::vector<dds::DataReader*> readers;
  sim_ctx->dds_subscriber()->get_datareaders(readers);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    std::string missing;
    for (auto* w : writers) {
      const std::string topic = w->get_topic()->get_name();
      if (topic.rfind("rt/truth/", 0) == 0) continue;  // evaluation only: nobody in an agent
      dds::PublicationMatchedStatus st;
      w->get_publication_matched_status(st);
      if (st.current_count < 1) missing = topic;
    }
    for (auto* r : readers) {
      dds::SubscriptionMatchedStatus st;
      r->get_subscription_matched_status(st);
      if (st.current_count < 1) missing = r->get_topicdescription()->get_name();
    }
    if (missing.empty()) return true;
    if (std::chrono::steady_clock::now() > deadline) {
      if (error) *error = "the agents' containers did not match the simulator's topics within " +
                          std::to_string(static_cast<int>(timeout_s)) + " s (e.g. " + missing +
                          "; see the container logs)";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

LowerBound ComputeLowerBound(const std::vector<ObjectSpec>& objects, const Eigen::Vector2d& drop_W,
                             const std::vector<planning::Region>& regions, const std::vector<double>& start_s,
                             const std::vector<BoundLimits>& limits) {
  LowerBound b;
  for (size_t i = 0; i < regions.size() && i < limits.size(); ++i) {
    const BoundLimits& l = limits[i];
    const double z = l.sweep.altitude_m;
    double t = (i < start_s.size() ? start_s[i] : 0.0) + 2.0 * z / l.vertical_speed_mps;  // take-off, landing
    const planning::SweepPlan plan = planning::PlanSweep(regions[i], drop_W, l.sweep);
    if (plan.ok) t += plan.length_m / l.cruise_speed_mps;
    for (const ObjectSpec& o : objects) {
      bool inside = false;
      for (const auto& cell : regions[i].cells) inside = inside || planning::Contains(cell, o.position);
      if (!inside) continue;
      t += 2.0 * std::max(0.0, z - 1.0) / l.vertical_speed_mps;  // sink to it, climb back
      const double trip_speed = l.transit_speed_mps > 0.0 ? l.transit_speed_mps : l.cruise_speed_mps;
      if (o.kind != ObjectKind::kMoving) t += 2.0 * (o.position - drop_W).norm() / trip_speed;
    }
    b.agent_s.push_back(t);
    b.total_s = std::max(b.total_s, t);
  }
  return b;
}

TimeBudget ComputeTimeBudget(const std::vector<std::pair<double, std::string>>& modes, double end_s) {
  TimeBudget b;
  double attempt_servo = 0.0, attempt_grasp = 0.0;  // the pick-up attempt under way
  bool in_attempt = false;
  auto settle = [&](double* servo_to, double* grasp_to) {
    *servo_to += attempt_servo;
    *grasp_to += attempt_grasp;
    attempt_servo = attempt_grasp = 0.0;
    in_attempt = false;
  };
  for (size_t k = 0; k < modes.size(); ++k) {
    const std::string& state = modes[k].second;
    const double t0 = modes[k].first;
    const double t1 = k + 1 < modes.size() ? modes[k + 1].first : end_s;
    const double dt = std::max(0.0, std::min(t1, end_s) - t0);
    if (in_attempt && state != "servo" && state != "grasp" && state != "verify_grasp") {
      if (state == "recover") {
        settle(&b.failed_grasps_s, &b.failed_grasps_s);
      } else if (state == "deliver") {
        settle(&b.servo_s, &b.grasp_s);
      } else {
        settle(&b.servo_s, &b.servo_s);  // given up (object lost, paused, a command)
      }
    }
    if (state == "servo") {
      in_attempt = true;
      attempt_servo += dt;
    } else if (state == "grasp" || state == "verify_grasp") {
      in_attempt = true;
      attempt_grasp += dt;
    } else if (state == "recover") {
      b.failed_grasps_s += dt;
    } else if (state == "explore") {
      b.sweep_s += dt;
    } else if (state == "deliver" || state == "release") {
      b.deliver_s += dt;
    } else if (state == "take_off" || state == "return" || state == "land") {
      b.take_off_land_s += dt;
    } else {
      b.idle_s += dt;
    }
  }
  if (in_attempt) settle(&b.servo_s, &b.grasp_s);  // under way at the end of the run
  return b;
}

namespace {
// The stack's limits the lower bound assumes, from an agent's container config (defaults: the
// components' own).
BoundLimits LimitsOf(const rt::ContainerConfig& config) {
  BoundLimits l;
  l.sweep.altitude_m = 8.0;
  l.sweep.fov_x_rad = 1.5708;
  l.sweep.fov_y_rad = 1.287;
  l.sweep.overlap = 0.3;
  for (const auto& c : config.components) {
    auto number = [&c](const char* key, double* out) {
      auto it = c.parameters.find(key);
      if (it == c.parameters.end() || it->second.is_sequence) return;
      try {
        *out = std::stod(it->second.scalar);
      } catch (const std::exception&) {
      }  // the component refuses it at configure, with the file and key
    };
    if (c.plugin == "magpie_mission_component") {
      number("cruise_speed_mps", &l.cruise_speed_mps);
      number("transit_speed_mps", &l.transit_speed_mps);
      number("sweep_altitude_m", &l.sweep.altitude_m);
      number("camera_fov_x_rad", &l.sweep.fov_x_rad);
      number("camera_fov_y_rad", &l.sweep.fov_y_rad);
      number("overlap", &l.sweep.overlap);
    } else if (c.plugin == "magpie_position_control_component") {
      auto it = c.parameters.find("options_file");
      control::PositionControllerOptions po;
      if (it != c.parameters.end() && control::LoadPositionControllerYaml(it->second.scalar, &po).empty() &&
          po.max_vertical_speed_mps > 0.0) {
        l.vertical_speed_mps = po.max_vertical_speed_mps;
      }
    }
  }
  return l;
}
}  // namespace

bool PrepareKeystore(const std::string& keystore, const std::vector<std::string>& agent_ids,
                     const std::string& log_file, std::string* error) {
  if (fs::exists(keystore + "/enclaves")) return true;
  std::string agents;
  for (const auto& id : agent_ids) agents += (agents.empty() ? "" : ",") + id;
  const std::string cmd = "bash '" + std::string(MAGPIE_SOURCE_DIR) + "/bringup/security/make_keystore.sh' '" +
                          keystore + "' --agents " + agents + " --force > '" + log_file + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    if (error) *error = "making the keystore " + keystore + " failed (see " + log_file + ")";
    return false;
  }
  return true;
}

bool RunMission(const MissionRunOptions& options, MissionReport* report, std::string* error) {
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  ScenarioLoadResult loaded = LoadScenarioFile(options.scenario_file, options.seed);
  if (!loaded.ok()) {
    std::string text;
    for (const auto& e : loaded.errors) text += (text.empty() ? "" : " | ") + e;
    return fail(text);
  }
  Scenario scenario = *loaded.scenario;
  if (options.time_limit_s) scenario.time_limit_s = *options.time_limit_s;
  const std::string work = options.work_dir.empty()
                               ? (fs::temp_directory_path() / ("magpie_mission_" + std::to_string(getpid()))).string()
                               : options.work_dir;
  fs::create_directories(work);
  const std::string agent_config = options.agent_config.empty()
                                       ? std::string(MAGPIE_SOURCE_DIR) + "/bringup/common.yaml"
                                       : fs::absolute(options.agent_config).string();
  // A domain no other process that reserves holds: another simulation on the machine would
  // otherwise exchange samples with this one on the same topic names (docs/running.md).
  std::string domain_error;
  const int domain =
      options.domain_id >= 0 ? options.domain_id : rt::ReserveLocalDomain(0, &domain_error);
  if (domain < 0) return fail(domain_error);

  rt::SimClock clock;
  rt::Executor executor(clock);
  std::string e;
  std::string qos_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml";
  // --discovery: the profile every participant of the run uses across processes, and (peers,
  // server) a copy of the QoS XML with the run's addresses.
  rt::DiscoveryMode discovery = rt::DiscoveryMode::kSimple;
  if (!rt::ParseDiscoveryMode(options.discovery, &discovery)) {
    return fail("--discovery: expected simple, peers or server, got '" + options.discovery + "'");
  }
  if (discovery != rt::DiscoveryMode::kSimple && !options.processes) {
    return fail("--discovery " + options.discovery +
                ": only with --processes (in-process participants need no discovery)");
  }
  const std::string net_profile = rt::DiscoveryProfile(discovery);
  pid_t discovery_server_pid = -1;
  struct ServerReaper {  // the run's Discovery Server never outlives it
    pid_t* pid;
    ~ServerReaper() {
      if (*pid > 0) {
        ::kill(*pid, SIGTERM);
        ::waitpid(*pid, nullptr, 0);
      }
    }
  } server_reaper{&discovery_server_pid};
  if (discovery != rt::DiscoveryMode::kSimple) {
    rt::DiscoveryAddresses addresses;
    if (!options.discovery_peers.empty()) addresses.peers = options.discovery_peers;
    addresses.server_port = static_cast<uint16_t>(11811 + domain);
    if (!options.discovery_server.empty()) {
      const std::string& a = options.discovery_server;
      const size_t colon = a.find(':');
      addresses.server_address = a.substr(0, colon);
      if (colon != std::string::npos) {
        const std::string port = a.substr(colon + 1);
        char* end = nullptr;
        const long v = std::strtol(port.c_str(), &end, 10);
        if (port.empty() || *end != '\0' || v < 1 || v > 65535) {
          return fail("--discovery-server: port '" + port + "', expected 1..65535");
        }
        addresses.server_port = static_cast<uint16_t>(v);
      }
    }
    std::ifstream in(qos_file);
    std::stringstream text;
    text << in.rdbuf();
    std::string xml;
    if (!in || !rt::WithDiscoveryAddresses(text.str(), addresses, &xml, &e)) {
      return fail("--discovery " + options.discovery + ": " + (in ? e : "cannot read " + qos_file));
    }
    qos_file = work + "/qos_profiles.xml";
    std::ofstream(qos_file) << xml;
    if (discovery == rt::DiscoveryMode::kServer) {
      discovery_server_pid = SpawnProcess(
          {"fast-discovery-server", "-i", "0", "-l", addresses.server_address, "-p",
           std::to_string(addresses.server_port)},
          work + "/discovery_server.log", &e);
      if (discovery_server_pid < 0) return fail("--discovery server: " + e);
    }
  }
  if (options.fcu != "direct" && options.fcu != "px4") {
    return fail("--fcu: expected direct or px4, got '" + options.fcu + "'");
  }
  const bool px4 = options.fcu == "px4";
  if (px4 && options.processes) return fail("--fcu px4 runs in-process only (not with --processes) for now");
  if (options.processes && !(options.speed > 0.0)) {
    return fail("--processes needs a finite --speed (the containers follow rt/clock in wall time)");
  }
  // --secure: a fresh keystore for this team.
  rt::SecurityOptions security;
  if (!options.secure && !options.keystore.empty()) return fail("--keystore: only with --secure");
  if (options.secure) {
    security.keystore = options.keystore.empty() ? work + "/keystore" : fs::absolute(options.keystore).string();
    // An existing keystore is used as it is (its enclaves are checked when each participant
    // starts); otherwise a fresh one is made.
    std::vector<std::string> ids;
    for (const auto& a : scenario.agents) ids.push_back(a.id);
    if (!PrepareKeystore(security.keystore, ids, work + "/keystore.log", &e)) return fail("--secure: " + e);
  }
  // --processes: the simulator's participant talks to other processes (the default profile).
  rt::ContextOptions sim_options{"sim", domain, qos_file,
                                 options.processes ? net_profile : std::string(kInProcessProfile)};
  if (options.secure) sim_options.security = {security.keystore, "sim"};
  sim_options.intra_process = options.intra_process;
  if (!options.processes) sim_options.intra_group = "mission";
  auto sim_ctx = rt::Context::Create(sim_options, executor, &e);
  if (!sim_ctx) return fail(e);
  SimBridge sim(scenario);
  rt::GivenParameters sim_params;
  sim_params["stop_when_finished"] = Scalar("false", "(magpie_mission)");
  sim_params["publish_clock"] = Scalar(options.processes ? "true" : "false", "(magpie_mission)");
  sim_params["camera_width"] = Scalar(std::to_string(options.camera_width), "--camera");
  sim_params["camera_height"] = Scalar(std::to_string(options.camera_height), "--camera");
  sim_params["camera_rate_hz"] = Scalar(std::to_string(options.camera_rate_hz), "--camera-rate");
  const std::string octomap = work + "/obstacles.bt";
  sim_params["octomap_file"] = Scalar(octomap, "(magpie_mission)");
  if (px4) sim_params["fcu"] = Scalar("px4", "--fcu");
  sim.Bind(*sim_ctx, "sim", sim_params);
  if (!sim.Configure(&e)) return fail(e);
  const World& world = sim.world();

  // The agents' split of the arena (the same computation each agent's mission does).
  planning::Polygon2 arena(scenario.boundary.begin(), scenario.boundary.end());
  std::vector<planning::Polygon2> manual;
  for (const auto& r : scenario.regions) manual.emplace_back(r.begin(), r.end());
  const int n = world.num_agents();
  planning::RegionSplitResult split = planning::SplitArena(arena, n, manual);
  if (!split.ok) return fail(options.scenario_file + ": arena: " + split.error);

  // WiFi emulation, the same in every container: each reader decides for the samples it takes.
  std::ostringstream link_yaml;
  int link_outages = 0;
  if (options.link_loss < 0.0 || options.link_loss > 1.0 || !(options.link_latency_ms >= 0.0)) {
    return fail("link emulation: expected a loss in [0, 1] and a latency >= 0 ms");
  }
  {
    std::ostringstream outages;
    for (const auto& ev : scenario.events) {
      if (ev.type != ScenarioEvent::Type::kLinkLoss) continue;
      ++link_outages;
      outages << "    - {agent: " << world.agent_id(ev.agent) << ", start_s: " << ev.t_s
              << ", end_s: " << ev.t_s + ev.duration_s << ", loss: " << ev.link_loss << "}\n";
    }
    if (options.link_loss > 0.0 || options.link_latency_ms > 0.0 || link_outages > 0) {
      link_yaml.precision(10);
      link_yaml << "link_emulation:\n  loss: " << options.link_loss
                << "\n  latency_ms: " << options.link_latency_ms
                << "\n  seed: " << world.scenario().seed << "\n";
      if (link_outages > 0) link_yaml << "  outages:\n" << outages.str();
    }
  }
  MissionReport::Link link_counted;
  link_counted.counted = !options.processes;

  std::vector<BoundLimits> limits;  // each agent's, for the lower bound (read with its config)
  std::vector<std::string> ids;
  std::vector<std::unique_ptr<rt::Container>> containers;
  std::vector<pid_t> pids;
  struct Reaper {  // containers never outlive the run, whatever path returns
    std::vector<pid_t>* pids;
    ~Reaper() { StopContainers(*pids, 10.0); }
  } reaper{&pids};
  for (int i = 0; i < n; ++i) {
    const std::string id = world.agent_id(i);
    ids.push_back(id);
    const std::string origin = options.scenario_file + " (agent " + id + ")";
    std::vector<Override> overrides = AgentOverrides(scenario, i, n, octomap, options.camera_rate_hz, origin);
    const std::string cfg_path = work + "/" + id + ".yaml";
    if (options.processes) {
      // Only the components the agent config has get their overrides (a config without the
      // pre-flight checks, say, stays without them).
      {
        std::ofstream(cfg_path) << "include: " << agent_config << "\nagent_id: " << id << "\n";
        rt::ContainerConfig base;
        if (!rt::LoadContainerConfig(cfg_path, &base, &e)) return fail(e);
        overrides.erase(std::remove_if(overrides.begin(), overrides.end(),
                                       [&](const Override& x) {
                                         return std::none_of(base.components.begin(), base.components.end(),
                                                             [&](const auto& c) { return c.name == x.component; });
                                       }),
                        overrides.end());
      }
      std::ofstream(cfg_path) << "# generated by magpie_mission --processes\ninclude: "
                              << agent_config << "\nagent_id: " << id
                              << "\ndomain_id: " << domain << "\nclock: sim\n"
                              << (discovery == rt::DiscoveryMode::kSimple
                                      ? std::string()
                                      : "qos_profiles: " + qos_file + "\nparticipant_profile: " +
                                            net_profile + "\n")
                              << (options.log_level.empty() ? ""
                                                            : "log_level: " + options.log_level + "\n")
                              << link_yaml.str()
                              << (options.secure ? "security: {keystore: " + security.keystore + "}\n" : "")
                              << (options.intra_process ? "" : "intra_process: false\n")
                              << OverridesYaml(overrides);
      rt::ContainerConfig check;  // fail here, with the file and key, not in a child process
      if (!rt::LoadContainerConfig(cfg_path, &check, &e)) return fail(e);
      limits.push_back(LimitsOf(check));
      const std::string exe = (fs::path(rt::ExecutableDir()) / "magpie_container").string();
      const pid_t pid = SpawnContainer(options.launcher, id, exe, cfg_path,
                                       work + "/" + id + ".log", &e);
      if (pid < 0) return fail(e);
      pids.push_back(pid);
      continue;
    }
    std::ofstream(cfg_path) << "# generated by magpie_mission\ninclude: " << agent_config
                            << "\nagent_id: " << id << "\n" << link_yaml.str();
    rt::ContainerConfig config;
    if (!rt::LoadContainerConfig(cfg_path, &config, &e)) return fail(e);
    limits.push_back(LimitsOf(config));
    config.domain_id = domain;
    config.clock = "wall";  // in-process: the shared executor's SimClock is the clock already
    config.participant_profile = kInProcessProfile;
    if (options.secure) config.security = {security.keystore, id};
    config.intra_process = options.intra_process;
    if (!options.processes) config.intra_group = "mission";  // the simulator's sensors as drivers
    if (!options.log_level.empty()) config.log_level = options.log_level;
    for (const auto& o : overrides) SetParameter(&config, o.component, o.key, o.value);
    if (px4) {
      // The companion's link to the (emulated) PX4: namespace and system id as the simulator
      // gives them (px4_<i+1>, i+1), hover thrust from the vehicle (normalised 1 = every rotor
      // at its maximum, as the emulated PX4 maps it).
      const auto& v = scenario.agents[i].vehicle;
      const double weight_n = v.mass_kg * 9.80665;
      std::ostringstream hover;
      hover.precision(12);
      hover << weight_n / (6.0 * v.rotor_max_thrust_n);
      std::ostringstream weight;
      weight.precision(12);
      weight << weight_n;
      rt::ComponentConfig bridge;
      bridge.name = "px4_bridge";
      bridge.plugin = "magpie_px4_bridge";
      bridge.origin = "--fcu px4 (agent " + id + ")";
      bridge.parameters["namespace"] = Scalar("px4_" + std::to_string(i + 1), bridge.origin);
      bridge.parameters["target_system"] = Scalar(std::to_string(i + 1), bridge.origin);
      bridge.parameters["hover_thrust"] = Scalar(hover.str(), bridge.origin);
      bridge.parameters["hover_thrust_n"] = Scalar(weight.str(), bridge.origin);
      // The emulated PX4 stamps on the world's clock, which is the containers' here.
      bridge.parameters["px4_timestamps"] = Scalar("synced", bridge.origin);
      config.components.push_back(bridge);
      // The pre-flight checks also wait for the FCU link (px4_bridge's rt/<a>/fcu/status).
      SetParameter(&config, "preflight", "require_fcu", Scalar("true", bridge.origin));
    }
    auto container = rt::Container::Create(config, executor, &e);
    if (!container) return fail(e);
    containers.push_back(std::move(container));
  }
  Observer observer(&world, ids, options.trace_first_agent);
  observer.Bind(*sim_ctx, "observer");
  if (!observer.Configure(&e) || !observer.Activate(&e)) return fail(e);
  // The scenario's faulty team members: participants of their own on the team's domain.
  std::unique_ptr<FaultyMembers> faulty;
  try {
    faulty = std::make_unique<FaultyMembers>(
        world, domain, qos_file, options.processes ? net_profile : std::string(kInProcessProfile), executor);
  } catch (const std::exception& ex) {
    return fail(ex.what());
  }
  // The scenario's intruders: participants that are not (or pose as) team members.
  std::unique_ptr<Intruders> intruders;
  try {
    intruders = std::make_unique<Intruders>(
        world, domain, qos_file, options.processes ? net_profile : std::string(kInProcessProfile),
        options.secure ? security.keystore : std::string(), work,
        std::string(MAGPIE_SOURCE_DIR) + "/bringup/security/make_keystore.sh", executor);
  } catch (const std::exception& ex) {
    return fail(ex.what());
  }
  if (options.processes) {
    if (!WaitForRemoteMatching(sim_ctx.get(), 60.0, &e)) return fail(e + " in " + work);
  } else {
    std::vector<rt::Context*> contexts = {sim_ctx.get()};
    for (auto& c : containers) contexts.push_back(&c->context());
    if (!options.secure) {
      // Faulty members and intruders match the team before time starts too (with security on
      // they join without the team's certificates, or with bad ones: they never match).
      for (rt::Context* c : faulty->contexts()) contexts.push_back(c);
      for (rt::Context* c : intruders->contexts()) contexts.push_back(c);
    }
    if (!WaitForLocalMatching(contexts, 30.0, &e)) return fail(e);
  }
  // --view: the ground station's bridge on the run's domain, on the simulated clock.
  std::unique_ptr<bridge::Bridge> view;
  if (options.view_port >= 0) {
    bridge::BridgeOptions bo;
    bo.domain_id = domain;
    bo.qos_file = qos_file;
    bo.participant_profile = options.processes ? net_profile : std::string(kInProcessProfile);
    // The ground station's enclave: reads everything, may publish the mission command.
    if (options.secure) bo.security = {security.keystore, "ground"};
    bo.server.host = options.view_host;
    bo.server.port = static_cast<uint16_t>(options.view_port);
    bo.server.name = "magpie_mission " + scenario.name;
    bo.server.time_capability = true;
    bo.issuer = "operator";
    for (const auto& p : scenario.boundary) bo.arena.boundary.push_back(p);
    for (const auto& reg : split.regions) {
      if (!reg.cells.empty()) {
        bo.arena.regions.emplace_back(reg.cells.front().begin(), reg.cells.front().end());
      }
    }
    bo.arena.drop_center = Eigen::Vector3d(scenario.drop_zone.center.x(),
                                           scenario.drop_zone.center.y(), scenario.drop_zone.height_m);
    bo.arena.drop_size = scenario.drop_zone.size;
    for (const auto& b : scenario.boxes) {  // drawn axis-aligned (their bounding box)
      const double c = std::abs(std::cos(b.yaw_rad)), s = std::abs(std::sin(b.yaw_rad));
      const Eigen::Vector3d half(0.5 * (c * b.size_m.x() + s * b.size_m.y()),
                                 0.5 * (s * b.size_m.x() + c * b.size_m.y()), 0.5 * b.size_m.z());
      bo.arena.obstacles.push_back({b.center_m - half, b.center_m + half});
    }
    for (const auto& cyl : scenario.cylinders) {
      const Eigen::Vector3d half(cyl.radius_m, cyl.radius_m, 0.5 * cyl.height_m);
      const Eigen::Vector3d centre(cyl.center_m.x(), cyl.center_m.y(),
                                   cyl.base_z_m + 0.5 * cyl.height_m);
      bo.arena.obstacles.push_back({centre - half, centre + half});
    }
    const rt::SimClock* c = &clock;
    bo.clock = [c] { return c->NowNs(); };
    view = bridge::Bridge::Create(bo, &e);
    if (!view || !view->Start(&e)) return fail("--view: " + e);
    std::printf("view: operator page http://%s:%u/ , Foxglove WebSocket ws://%s:%u/\n",
                options.view_host.c_str(), view->port(), options.view_host.c_str(), view->port());
    std::fflush(stdout);
  }
  if (!sim.Activate(&e)) return fail(e);

  // Bookkeeping sampled once per simulated second.
  std::vector<AgentReport> agents(n);
  std::vector<Eigen::Vector3d> last_p(n);
  for (int i = 0; i < n; ++i) {
    agents[i].id = ids[i];
    last_p[i] = world.vehicle_state(i).p_WB;
  }
  std::vector<std::pair<double, double>> separation;
  int64_t next_sample_ns = 0, next_progress_ns = 0;
  const int64_t end_ns = rt::SToNs(scenario.time_limit_s);
  std::string outcome = "time_limit";
  std::vector<bool> lost(n, false);       // killed, or its container died
  std::vector<int64_t> thaw_ns(n, -1);    // frozen until then (-1: not frozen)
  auto all_landed = [&] {
    for (int i = 0; i < n; ++i) {
      const auto& s = world.vehicle_state(i);
      const std::string state = observer.status(i).state();
      if (s.crashed) continue;
      if (thaw_ns[i] >= 0) return false;      // frozen: it will come back
      if (lost[i] && s.on_ground) continue;  // landed by its FCU
      if (!s.on_ground || (state != "landed" && state != "idle")) return false;
    }
    return true;
  };
  bool took_off = false;
  std::vector<std::string> child_incidents;
  // Agent faults of the scenario (kill, freeze): applied here, to the agent's flight stack. A
  // lost agent (killed, or its container died) is done once its vehicle is down: the FCU's
  // failsafe lands it (fcu_failsafe.hpp).
  size_t next_fault = 0;
  auto incident = [&](int k, const std::string& what) {
    child_incidents.push_back(std::to_string(world.now_s()) + " s: " + ids[k] + ": " + what);
  };
  auto apply_faults = [&](int64_t now) {
    const auto& events = scenario.events;
    for (; next_fault < events.size() && rt::SToNs(events[next_fault].t_s) <= now; ++next_fault) {
      const ScenarioEvent& ev = events[next_fault];
      if (ev.type == ScenarioEvent::Type::kOperatorCommand) {
        observer.SendCommand(ev.command, ev.agent, now);
        continue;
      }
      const int k = ev.agent;
      if (k < 0 || k >= n || lost[k]) continue;
      std::string err;
      if (ev.type == ScenarioEvent::Type::kKill) {
        lost[k] = true;
        if (options.processes) {
          if (pids[k] > 0) ::kill(pids[k], SIGKILL);
        } else {
          const rt::LinkStats& ls = containers[k]->context().link_stats();
          link_counted.samples += ls.samples;
          link_counted.lost += ls.lost;
          link_counted.retried += ls.retried;
          link_counted.delayed += ls.delayed;
          containers[k]->Shutdown();
        }
        incident(k, options.processes ? "stack killed (scenario event, SIGKILL)"
                                      : "stack killed (scenario event, its components stopped)");
      } else if (ev.type == ScenarioEvent::Type::kFreeze && thaw_ns[k] < 0) {
        thaw_ns[k] = now + rt::SToNs(ev.duration_s);
        if (options.processes) {
          if (pids[k] > 0) ::kill(pids[k], SIGSTOP);
        } else if (!containers[k]->Pause(&err)) {
          incident(k, "freeze failed: " + err);
        }
        incident(k, "stack frozen for " + std::to_string(ev.duration_s) + " s (scenario event)");
      }
    }
    for (int k = 0; k < n; ++k) {
      if (thaw_ns[k] < 0 || now < thaw_ns[k]) continue;
      thaw_ns[k] = -1;
      std::string err;
      if (options.processes) {
        if (pids[k] > 0) ::kill(pids[k], SIGCONT);
      } else if (!containers[k]->Resume(&err)) {
        incident(k, "thaw failed: " + err);
      }
      incident(k, "stack thawed");
    }
  };
  auto stop = [&]() -> bool {
    const int64_t now = world.now_ns();
    if (options.interrupt != nullptr && options.interrupt->load()) {
      outcome = "interrupted";
      return true;
    }
    apply_faults(now);
    faulty->Step(now);
    intruders->Step(now);
    if (now >= next_sample_ns) {
      next_sample_ns = now + rt::kNsPerS;
      double min_sep = 1e9;
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p = world.vehicle_state(i).p_WB;
        agents[i].distance_m += (p - last_p[i]).norm();
        last_p[i] = p;
        agents[i].path.push_back(p);
        took_off = took_off || !world.vehicle_state(i).on_ground;
        for (int j = i + 1; j < n; ++j) {
          min_sep = std::min(min_sep, (p - world.vehicle_state(j).p_WB).norm());
        }
      }
      separation.emplace_back(world.now_s(), min_sep);
    }
    if (options.progress_period_s > 0 && now >= next_progress_ns) {
      next_progress_ns = now + rt::SToNs(options.progress_period_s);
      std::printf("[%7.1f s] delivered %d/%d |", world.now_s(), world.score().delivered(),
                  world.score().objects_total);
      for (int i = 0; i < n; ++i) {
        std::printf(" %s %s %.1fV |", ids[i].c_str(),
                    observer.status(i).state().empty() ? "-" : observer.status(i).state().c_str(),
                    world.battery(i).voltage_v());
      }
      std::printf("\n");
      std::fflush(stdout);
    }
    for (size_t k = 0; k < pids.size(); ++k) {  // --processes: a container that died
      int status = 0;
      if (pids[k] > 0 && ::waitpid(pids[k], &status, WNOHANG) == pids[k]) {
        pids[k] = -1;
        // The others fly on; this agent's vehicle is left to its FCU's failsafe.
        lost[k] = true;
        incident(static_cast<int>(k), "container exited (" +
                                          (WIFSIGNALED(status)
                                               ? "signal " + std::to_string(WTERMSIG(status))
                                               : "status " + std::to_string(WEXITSTATUS(status))) +
                                          ", log " + work + "/" + ids[k] + ".log)");
      }
    }
    const bool all_delivered = world.score().objects_total > 0 &&
                               world.score().delivered() == world.score().objects_total;
    if (took_off && all_landed()) {
      outcome = all_delivered ? "all_delivered" : "aborted";
      return true;
    }
    return false;
  };

  const auto wall_start = std::chrono::steady_clock::now();
  executor.SpinLockstepPaced(clock, end_ns, options.speed, stop);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  MissionReport& r = *report;
  r = MissionReport();
  r.scenario = scenario.name;
  r.seed = world.scenario().seed;
  r.outcome = outcome;
  r.sim_time_s = world.now_s();
  r.wall_time_s = wall_s;
  r.objects_total = world.score().objects_total;
  r.objects_delivered = world.score().delivered();
  r.collisions = static_cast<int>(world.score().collisions.size());
  r.crashes = static_cast<int>(world.score().crashes.size());
  r.min_separation_m = world.score().min_separation_airborne_m;
  auto name = [&](int a) { return a >= 0 && a < n ? ids[a] : std::string("obstacle"); };
  for (const auto& c : world.score().collisions) {
    r.incidents.push_back(std::to_string(c.t_s) + " s: " + name(c.agent) + ": collision with " +
                          name(c.other_agent) + " (" + c.what + ")");
  }
  for (const auto& c : world.score().crashes) {
    r.incidents.push_back(std::to_string(c.t_s) + " s: " + name(c.agent) + ": crash (" + c.reason + ")");
  }
  for (const auto& c : child_incidents) r.incidents.push_back(c);
  for (const auto& d : world.score().deliveries) {
    if (d.agent >= 0 && d.agent < n) ++agents[d.agent].delivered;
  }
  for (int i = 0; i < n; ++i) {
    agents[i].failed_grasps = static_cast<int>(observer.status(i).failed_grasps());
    agents[i].estimation_rmse_m = observer.rmse(i);
    agents[i].final_mode = lost[i] ? "lost" : observer.status(i).state();
    if (!observer.status(i).command_issuer().empty()) {
      agents[i].last_command = observer.status(i).command_issuer() + " #" +
                               std::to_string(observer.status(i).command_sequence());
      agents[i].last_command_result = observer.status(i).command_result();
    }
    agents[i].modes = observer.modes(i);
    agents[i].time_budget = ComputeTimeBudget(agents[i].modes, world.now_s());
    agents[i].fcu_failsafes = static_cast<int>(sim.counters(i).command_timeouts);
    agents[i].fcu_resumptions = static_cast<int>(sim.counters(i).failsafe_resumptions);
    if (!options.processes && !lost[i]) {
      agents[i].rejected_samples = containers[i]->context().rejected_total();
      for (const auto& [topic, rej] : containers[i]->context().rejected()) {
        agents[i].rejections.push_back(topic + ": " + std::to_string(rej.malformed) + " (last: " +
                                       rej.last_reason + ")");
      }
      agents[i].unauthenticated_participants =
          static_cast<int>(containers[i]->context().unauthenticated_participants());
      agents[i].authentication_failures = containers[i]->context().authentication_failures();
    }
  }
  {
    // The bound for this scenario and split, with each agent's own limits (docs/mission.md).
    std::vector<double> start_s;
    for (int i = 0; i < n; ++i) {
      double start = 0.0;  // the start command (the first take-off)
      for (const auto& [t, state] : agents[i].modes) {
        if (state == "take_off") {
          start = t;
          break;
        }
      }
      start_s.push_back(start);
    }
    std::vector<ObjectSpec> specs;
    for (const auto& o : world.objects()) specs.push_back(o.spec);
    const LowerBound bound = ComputeLowerBound(specs, scenario.drop_zone.center.head<2>(), split.regions, start_s, limits);
    r.lower_bound_s = bound.total_s;
    r.efficiency = outcome == "all_delivered" && world.now_s() > 0.0 ? bound.total_s / world.now_s() : 0.0;
  }
  r.faulty_members = static_cast<int>(faulty->size());
  r.intruders = intruders->Reports();
  r.faulty_samples = faulty->samples_sent();
  r.agents = agents;
  r.takeovers = observer.takeovers();
  r.commands = observer.commands();
  r.link = link_counted;
  r.link.enabled = !link_yaml.str().empty();
  r.link.loss = options.link_loss;
  r.link.latency_ms = options.link_latency_ms;
  r.link.outages = link_outages;
  for (int i = 0; i < n && !options.processes; ++i) {
    if (lost[i]) continue;  // killed: counted when it was
    const rt::LinkStats& ls = containers[i]->context().link_stats();
    r.link.samples += ls.samples;
    r.link.lost += ls.lost;
    r.link.retried += ls.retried;
    r.link.delayed += ls.delayed;
  }
  for (const auto& o : world.objects()) {
    ObjectReport obj;
    obj.id = o.id;
    obj.color = o.spec.color;
    obj.kind = o.spec.kind == ObjectKind::kMoving ? "moving" : "static";
    obj.start = o.spec.position;
    obj.final = o.p_W.head<2>();
    obj.delivered = o.status == ObjectStatus::kDelivered;
    r.objects.push_back(obj);
  }
  r.separation = separation;
  r.boundary = scenario.boundary;
  for (const auto& reg : split.regions) {
    for (const auto& cell : reg.cells) r.regions.push_back(cell);
  }
  r.drop_center = scenario.drop_zone.center;
  r.drop_size = scenario.drop_zone.size;
  r.trace = observer.trace();

  if (view) {
    const bridge::BridgeStats vs = view->stats();
    std::printf("view: %zu channels, %llu samples forwarded, %llu dropped for slow clients, "
                "%llu operator commands sent, %llu rejected\n",
                vs.channels, static_cast<unsigned long long>(vs.forwarded),
                static_cast<unsigned long long>(vs.server.dropped),
                static_cast<unsigned long long>(vs.commands_sent),
                static_cast<unsigned long long>(vs.commands_rejected));
    view.reset();
  }
  faulty.reset();
  intruders.reset();
  for (auto& c : containers) c->Shutdown();
  observer.Shutdown();
  sim.Shutdown();
  return true;
}

std::string MissionReport::ToJson() const {
  std::ostringstream s;
  s.precision(6);
  // Strings with JSON escapes; numbers that are not finite as null (JSON has no NaN), with the
  // reason next to them where one is known.
  auto quoted = [](const std::string& text) {
    std::string q = "\"";
    for (unsigned char c : text) {
      if (c == '"' || c == '\\') {
        q += '\\';
        q += static_cast<char>(c);
      } else if (c < 0x20) {
        char esc[8];
        std::snprintf(esc, sizeof esc, "\\u%04x", c);
        q += esc;
      } else {
        q += static_cast<char>(c);
      }
    }
    return q + "\"";
  };
  auto num = [](double v) {
    if (!std::isfinite(v)) return std::string("null");
    std::ostringstream o;
    o.precision(6);
    o << v;
    return o.str();
  };
  s << "{\n  \"scenario\": " << quoted(scenario) << ",\n  \"seed\": " << seed << ",\n";
  s << "  \"outcome\": " << quoted(outcome) << ",\n";
  s << "  \"sim_time_s\": " << num(sim_time_s) << ",\n  \"wall_time_s\": " << num(wall_time_s) << ",\n";
  s << "  \"lower_bound_s\": " << num(lower_bound_s) << ",\n  \"efficiency\": ";
  if (efficiency > 0.0) {
    s << num(efficiency) << ",\n";
  } else {
    s << "null,\n  \"efficiency_reason\": \"not every object was delivered\",\n";
  }
  s << "  \"objects_total\": " << objects_total << ",\n  \"objects_delivered\": " << objects_delivered << ",\n";
  s << "  \"collisions\": " << collisions << ",\n  \"crashes\": " << crashes << ",\n";
  s << "  \"min_separation_m\": " << (min_separation_m > 1e8 ? std::string("-1") : num(min_separation_m)) << ",\n";
  auto strings = [&s, &quoted](const char* key, const std::vector<std::string>& list) {
    s << "  \"" << key << "\": [";
    for (size_t i = 0; i < list.size(); ++i) s << (i ? ", " : "") << quoted(list[i]);
    s << "],\n";
  };
  strings("incidents", incidents);
  strings("takeovers", takeovers);
  s << "  \"commands\": [";
  for (size_t i = 0; i < commands.size(); ++i) {
    const CommandReport& c = commands[i];
    s << (i ? "," : "") << "\n    {\"t_s\": " << num(c.t_s) << ", \"command\": " << quoted(c.command)
      << ", \"target\": " << quoted(c.target) << ", \"sequence\": " << c.sequence
      << ", \"answers\": [";
    for (size_t k = 0; k < c.answers.size(); ++k) {
      const auto& a = c.answers[k];
      s << (k ? ", " : "") << "{\"agent\": " << quoted(a.agent) << ", \"delay_s\": " << num(a.delay_s)
        << ", \"result\": " << quoted(a.result) << ", \"state\": " << quoted(a.state) << "}";
    }
    s << "]}";
  }
  s << (commands.empty() ? "],\n" : "\n  ],\n");
  if (faulty_members > 0) {
    s << "  \"faulty_members\": {\"participants\": " << faulty_members << ", \"samples_sent\": " << faulty_samples
      << "},\n";
  }
  if (!intruders.empty()) {
    s << "  \"intruders\": [";
    for (size_t i = 0; i < intruders.size(); ++i) {
      const IntruderReport& x = intruders[i];
      s << (i ? "," : "") << "\n    {\"name\": " << quoted(x.name) << ", \"kind\": " << quoted(x.kind)
        << ", \"target\": " << quoted(x.target) << ", \"start_s\": " << num(x.start_s)
        << ", \"end_s\": " << num(x.end_s) << ", \"wall_s\": " << num(x.wall_s)
        << ", \"images_read\": " << x.images_read << ", \"samples_sent\": " << x.samples_sent
        << ", \"readers_reached\": " << x.readers_reached << ", \"writers_reached\": " << x.writers_reached
        << ", \"refused\": [";
      for (size_t k = 0; k < x.refused.size(); ++k) s << (k ? ", " : "") << quoted(x.refused[k]);
      s << "]}";
    }
    s << "\n  ],\n";
  }
  if (link.enabled) {
    s << "  \"link_emulation\": {\"loss\": " << link.loss << ", \"latency_ms\": " << link.latency_ms
      << ", \"outages\": " << link.outages;
    if (link.counted) {
      s << ", \"samples\": " << link.samples << ", \"lost\": " << link.lost
        << ", \"retried\": " << link.retried << ", \"delayed\": " << link.delayed
        << ", \"measured_loss\": "
        << num(link.samples ? static_cast<double>(link.lost) / link.samples : 0.0);
    }
    s << "},\n";
  }
  s << "  \"agents\": [\n";
  for (size_t i = 0; i < agents.size(); ++i) {
    const AgentReport& a = agents[i];
    s << "    {\"id\": " << quoted(a.id) << ", \"delivered\": " << a.delivered
      << ", \"failed_grasps\": " << a.failed_grasps << ", \"distance_m\": " << num(a.distance_m)
      << ", \"estimation_rmse_m\": " << num(a.estimation_rmse_m);
    if (!std::isfinite(a.estimation_rmse_m)) {
      s << ", \"estimation_rmse_m_reason\": \"no finite state estimate was compared with the truth\"";
    }
    s << ", \"rejected_samples\": " << a.rejected_samples << ", \"rejections\": [";
    for (size_t k = 0; k < a.rejections.size(); ++k) s << (k ? ", " : "") << quoted(a.rejections[k]);
    const TimeBudget& tb = a.time_budget;
    s << "], \"time_budget_s\": {\"sweep\": " << num(tb.sweep_s) << ", \"servo\": " << num(tb.servo_s)
      << ", \"grasp\": " << num(tb.grasp_s) << ", \"failed_grasp_attempts\": " << num(tb.failed_grasps_s)
      << ", \"deliver\": " << num(tb.deliver_s) << ", \"take_off_land\": " << num(tb.take_off_land_s)
      << ", \"idle\": " << num(tb.idle_s) << "}";
    s << ", \"unauthenticated_participants\": " << a.unauthenticated_participants
      << ", \"authentication_failures\": " << a.authentication_failures;
    s << ", \"final_mode\": " << quoted(a.final_mode) << ", \"last_command\": " << quoted(a.last_command)
      << ", \"last_command_result\": " << quoted(a.last_command_result) << "}"
      << (i + 1 < agents.size() ? "," : "") << "\n";
  }
  s << "  ],\n  \"objects\": [\n";
  for (size_t i = 0; i < objects.size(); ++i) {
    const ObjectReport& o = objects[i];
    s << "    {\"id\": " << o.id << ", \"color\": " << quoted(o.color) << ", \"kind\": " << quoted(o.kind)
      << ", \"delivered\": " << (o.delivered ? "true" : "false") << ", \"start\": ["
      << num(o.start.x()) << ", " << num(o.start.y()) << "], \"final\": [" << num(o.final.x()) << ", "
      << num(o.final.y()) << "]}" << (i + 1 < objects.size() ? "," : "") << "\n";
  }
  s << "  ]\n}\n";
  return s.str();
}

}  // namespace magpie::sim
