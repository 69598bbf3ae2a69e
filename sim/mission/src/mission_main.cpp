// magpie_mission: one command flies the whole MBZIRC-style mission in simulation and says what
// happened. See docs/running.md.
#include <signal.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "magpie/common/cli.hpp"
#include "magpie/recording/recorder.hpp"
#include "magpie/runtime/discovery.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/sim/mission_runner.hpp"
#include "magpie/sim/scenario.hpp"

namespace {
std::atomic<bool> g_interrupted{false};

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_mission --scenario FILE [--seed N] [--speed max|FACTOR] [--report FILE.json]\n"
      "                      [--plot FILE.png] [--time-limit S] [--agent-config FILE]\n"
      "                      [--camera WxH] [--camera-rate HZ] [--domain N] [--quiet]\n"
      "                      [--log-level debug|info|warn|error] [--processes [--launcher CMD]\n"
      "                      [--discovery simple|peers|server [--discovery-peers A,B,..]\n"
      "                      [--discovery-server ADDR[:PORT]]]]\n"
      "                      [--link-loss P] [--link-latency-ms MS] [--record FILE.mcap]\n"
      "                      [--view PORT [--view-host ADDR]] [--fcu direct|px4] [--secure [--keystore DIR]]\n"
      "                      [--no-intra-process]\n"
      "\n"
      "Flies the scenario with the simulator and every agent's full stack (plugins loaded from the\n"
      "agent container config, default bringup/common.yaml) in one process, on a lockstep\n"
      "simulated clock: deterministic for a seed. Prints progress, then a summary table.\n"
      "\n"
      "--processes: each agent's stack runs in its own magpie_container process (config and log\n"
      "  in the work directory), discovering the simulator over DDS with no master, following\n"
      "  rt/clock; time is paced (--speed F, default 1: real time). --launcher CMD prefixes each\n"
      "  container's command line, {id} replaced by the agent id (e.g. 'ip netns exec ns_{id}').\n"
      "--discovery MODE (--processes): simple = multicast (default); peers = unicast initial\n"
      "  peers (--discovery-peers: every host's IPv4, default 127.0.0.1); server = a Discovery\n"
      "  Server this run starts (fast-discovery-server) at --discovery-server ADDR[:PORT]\n"
      "  (default 127.0.0.1, port 11811 + domain). Every process loads a copy of the QoS XML\n"
      "  with these addresses from the work directory (docs/qos.md \"Discovery\").\n"
      "--link-loss P, --link-latency-ms MS: WiFi emulation between agents (team topics): each\n"
      "  sample lost with probability P on each link, delivered MS later (docs/qos.md).\n"
      "--record FILE.mcap: records every topic of the run (every agent; ground truth flagged) with\n"
      "  magpie_record's recorder (docs/recording.md); images are dropped first if it falls behind.\n"
      "--view PORT: serves the run live on ADDR:PORT (default 127.0.0.1; PORT 0: any free, the URL is\n"
      "  printed): the operator page at http://ADDR:PORT/ and a Foxglove WebSocket for Foxglove or\n"
      "  Lichtblick (docs/operator.md). Paced at real time unless --speed is given.\n"
      "--secure: DDS Security on every participant (authenticated, encrypted, per-agent permissions)\n"
      "  with a fresh team keystore in the work directory, or the one in --keystore DIR (made there\n"
      "  if it does not exist) (docs/security.md).\n"
      "--no-intra-process: every sample between the components of an agent's container goes\n"
      "  through DDS (serialised), as between containers: the comparison for the direct path.\n"
      "--fcu px4: the simulator presents each vehicle as a PX4 v1.15 over uXRCE-DDS (px4_msgs on\n"
      "  rt/px4_<i+1>/fmu/..., arming and offboard with acks, PX4's offboard-loss failsafe) and every\n"
      "  agent's container also runs px4_bridge (docs/sim.md PX4 mode). Default direct. In-process only.\n"
      "SIGINT/SIGTERM stop the run: containers stopped, report and plot written (outcome\n"
      "  interrupted).\n"
      "Exit status: 0 all delivered, 3 otherwise, 130 interrupted, 1 configuration error, 2 usage\n"
      "  error.\n");
}
}  // namespace

int main(int argc, char** argv) {
  magpie::sim::MissionRunOptions o;
  std::string report_path, plot_path, record_path;
  bool speed_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_mission: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    // A strict value for option `a`, or a usage error naming what was expected.
    auto number = [&](const std::string& v, long long lo, long long hi, long long* out, const char* what) {
      if (magpie::common::ParseIntArg(v, lo, hi, out)) return true;
      std::fprintf(stderr, "magpie_mission: %s: expected %s, got '%s'\n", a.c_str(), what, v.c_str());
      return false;
    };
    auto real = [&](const std::string& v, double lo, double hi, double* out, const char* what) {
      if (magpie::common::ParseDoubleArg(v, lo, hi, out)) return true;
      std::fprintf(stderr, "magpie_mission: %s: expected %s, got '%s'\n", a.c_str(), what, v.c_str());
      return false;
    };
    if (a == "--help" || a == "-h") {
      Usage(stdout);
      return 0;
    } else if (a == "--scenario") {
      o.scenario_file = next();
    } else if (a == "--seed") {
      long long seed = 0;
      if (!number(next(), 0, std::numeric_limits<long long>::max(), &seed, "a seed, an integer >= 0")) return 2;
      o.seed = static_cast<uint64_t>(seed);
    } else if (a == "--speed") {
      speed_given = true;
      const std::string v = next();
      if (v != "max" && (!magpie::common::ParseDoubleArg(v, 0.0, 1e6, &o.speed) || !(o.speed > 0))) {
        std::fprintf(stderr, "magpie_mission: --speed: expected max or a factor > 0, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--report") {
      report_path = next();
    } else if (a == "--plot") {
      plot_path = next();
    } else if (a == "--time-limit") {
      double limit = 0.0;
      if (!real(next(), 1e-3, 1e6, &limit, "a simulated time in [0.001, 1e6] s")) return 2;
      o.time_limit_s = limit;
    } else if (a == "--agent-config") {
      o.agent_config = next();
    } else if (a == "--camera") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%dx%d", &o.camera_width, &o.camera_height) != 2) {
        std::fprintf(stderr, "magpie_mission: --camera: expected WxH, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--camera-rate") {
      if (!real(next(), 0.0, 1000.0, &o.camera_rate_hz, "a rate in [0, 1000] Hz")) return 2;
    } else if (a == "--domain") {
      long long d = 0;
      if (!number(next(), 0, 232, &d, "a DDS domain id in [0, 232]")) return 2;
      o.domain_id = static_cast<int>(d);
    } else if (a == "--quiet") {
      o.progress_period_s = 0.0;
    } else if (a == "--processes") {
      o.processes = true;
    } else if (a == "--launcher") {
      o.launcher = next();
    } else if (a == "--discovery") {
      o.discovery = next();
      if (o.discovery != "simple" && o.discovery != "peers" && o.discovery != "server") {
        std::fprintf(stderr, "magpie_mission: --discovery: expected simple, peers or server, got '%s'\n",
                     o.discovery.c_str());
        return 2;
      }
    } else if (a == "--discovery-peers") {
      std::stringstream list(next());
      for (std::string addr; std::getline(list, addr, ',');) {
        if (!magpie::runtime::IsIpv4(addr)) {
          std::fprintf(stderr,
                       "magpie_mission: --discovery-peers: expected IPv4 addresses A.B.C.D separated "
                       "by commas, got '%s'\n",
                       addr.c_str());
          return 2;
        }
        o.discovery_peers.push_back(addr);
      }
    } else if (a == "--discovery-server") {
      o.discovery_server = next();
    } else if (a == "--link-loss" || a == "--link-latency-ms") {
      const bool loss = a == "--link-loss";
      if (!real(next(), 0.0, loss ? 1.0 : 60000.0, loss ? &o.link_loss : &o.link_latency_ms,
                loss ? "a probability in [0, 1]" : "a latency in [0, 60000] ms")) {
        return 2;
      }
    } else if (a == "--record") {
      record_path = next();
    } else if (a == "--view") {
      long long port = 0;
      if (!number(next(), 0, 65535, &port, "a TCP port in [0, 65535] (0: any free)")) return 2;
      o.view_port = static_cast<int>(port);
    } else if (a == "--view-host") {
      o.view_host = next();
    } else if (a == "--no-intra-process") {
      o.intra_process = false;
    } else if (a == "--secure") {
      o.secure = true;
    } else if (a == "--keystore") {
      o.keystore = next();
    } else if (a == "--fcu") {
      o.fcu = next();
      if (o.fcu != "direct" && o.fcu != "px4") {
        std::fprintf(stderr, "magpie_mission: --fcu: expected direct or px4, got '%s'\n", o.fcu.c_str());
        return 2;
      }
    } else if (a == "--log-level") {
      o.log_level = next();
    } else {
      std::fprintf(stderr, "magpie_mission: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (o.scenario_file.empty()) {
    Usage(stderr);
    return 2;
  }
  if ((o.processes || o.view_port >= 0) && !speed_given) o.speed = 1.0;  // wall-paced: real time
  if (!o.launcher.empty() && !o.processes) {
    std::fprintf(stderr, "magpie_mission: --launcher needs --processes\n");
    return 2;
  }
  if (o.discovery != "simple" && !o.processes) {
    std::fprintf(stderr, "magpie_mission: --discovery %s needs --processes\n", o.discovery.c_str());
    return 2;
  }
  if (!o.discovery_peers.empty() && o.discovery != "peers") {
    std::fprintf(stderr, "magpie_mission: --discovery-peers needs --discovery peers\n");
    return 2;
  }
  if (!o.discovery_server.empty() && o.discovery != "server") {
    std::fprintf(stderr, "magpie_mission: --discovery-server needs --discovery server\n");
    return 2;
  }
  // The report's and the plot's files must be writable before the run, not found out after it.
  for (const std::string* path : {&report_path, &plot_path}) {
    if (path->empty()) continue;
    std::ofstream probe(*path, std::ios::app);
    if (!probe) {
      std::fprintf(stderr, "magpie_mission: %s %s: cannot write there (%s)\n",
                   path == &report_path ? "--report" : "--plot", path->c_str(), std::strerror(errno));
      return 1;
    }
  }
  // SIGINT/SIGTERM end the run cleanly: containers stopped, report and plot written.
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_interrupted.store(true); };
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  o.interrupt = &g_interrupted;
  magpie::sim::MissionReport r;
  std::string error;
  std::unique_ptr<magpie::recording::Recorder> recorder;
  if (!record_path.empty()) {
    // The recorder needs the run's domain before the run: reserve it here.
    if (o.domain_id < 0) o.domain_id = magpie::runtime::ReserveLocalDomain(0, &error);
    if (o.domain_id < 0) {
      std::fprintf(stderr, "magpie_mission: %s\n", error.c_str());
      return 1;
    }
    magpie::recording::RecorderOptions ro;
    ro.output = record_path;
    ro.domain_id = o.domain_id;
    if (o.secure) {
      // The recorder joins before the run with the keystore's tools enclave: the keystore must
      // exist first, so it is one the user names.
      if (o.keystore.empty()) {
        std::fprintf(stderr, "magpie_mission: --record with --secure needs --keystore DIR (the recorder joins "
                             "with its tools enclave before the run starts)\n");
        return 2;
      }
      const magpie::sim::ScenarioLoadResult loaded = magpie::sim::LoadScenarioFile(o.scenario_file);
      if (!loaded.ok()) {
        std::fprintf(stderr, "%s\n", loaded.ErrorText().c_str());
        return 1;
      }
      std::vector<std::string> ids;
      for (const auto& a : loaded.scenario->agents) ids.push_back(a.id);
      const std::string ks = std::filesystem::absolute(o.keystore).string();
      if (!magpie::sim::PrepareKeystore(ks, ids, ks + ".log", &error)) {
        std::fprintf(stderr, "magpie_mission: --secure: %s\n", error.c_str());
        return 1;
      }
      ro.security = {ks, "tools"};
    }
    recorder = magpie::recording::Recorder::Create(ro, &error);
    if (!recorder || !recorder->Start(&error)) {
      std::fprintf(stderr, "magpie_mission: --record: %s\n", error.c_str());
      return 1;
    }
  }
  const bool ran = magpie::sim::RunMission(o, &r, &error);
  if (recorder) {
    std::string record_error;
    if (!recorder->Stop(&record_error)) {
      std::fprintf(stderr, "magpie_mission: --record: %s\n", record_error.c_str());
    }
    const auto s = recorder->stats();
    std::printf("recorded %llu samples on %zu topics to %s (%llu bytes), %llu dropped\n",
                static_cast<unsigned long long>(s.recorded), s.topics.size(), record_path.c_str(),
                static_cast<unsigned long long>(s.bytes), static_cast<unsigned long long>(s.dropped));
  }
  if (!ran) {
    std::fprintf(stderr, "magpie_mission: %s\n", error.c_str());
    return 1;
  }
  std::printf("\n%s seed %llu: %s, %d/%d objects delivered in %.1f s simulated (%.1f s wall), "
              "%d collisions, %d crashes, min separation %.2f m\n",
              r.scenario.c_str(), static_cast<unsigned long long>(r.seed), r.outcome.c_str(),
              r.objects_delivered, r.objects_total, r.sim_time_s, r.wall_time_s, r.collisions,
              r.crashes, r.min_separation_m > 1e8 ? -1.0 : r.min_separation_m);
  if (r.efficiency > 0.0) {
    std::printf("lower bound %.1f s, efficiency %.2f (docs/mission.md §9)\n", r.lower_bound_s,
                r.efficiency);
  }
  std::printf("%-8s %9s %13s %10s %14s  %s\n", "agent", "delivered", "failed_grasps",
              "distance_m", "est_rmse_m", "final_mode");
  for (const auto& a : r.agents) {
    std::printf("%-8s %9d %13d %10.1f %14.3f  %s\n", a.id.c_str(), a.delivered, a.failed_grasps,
                a.distance_m, a.estimation_rmse_m, a.final_mode.c_str());
  }
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << r.ToJson();
    out.close();
    if (!out) {
      std::fprintf(stderr, "magpie_mission: --report %s: cannot write the report (%s)\n",
                   report_path.c_str(), std::strerror(errno));
      return 1;
    }
  }
  if (!plot_path.empty() && !magpie::sim::WriteMissionPlot(r, plot_path, &error)) {
    std::fprintf(stderr, "magpie_mission: %s\n", error.c_str());
    return 1;
  }
  if (r.outcome == "interrupted") return 130;
  return r.outcome == "all_delivered" ? 0 : 3;
}
