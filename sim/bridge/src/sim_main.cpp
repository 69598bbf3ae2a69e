// magpie_sim: the simulator alone in its own process (agents run in their own containers and
// follow rt/clock), or for measuring the world's speed.
//
//   magpie_sim --scenario FILE [--seed N] [--duration S] [--speed max|FACTOR] [--report FILE.json]
//              [--domain N] [--camera WxH] [--camera-rate HZ] [--camera-latency S]
//              [--render-threads N] [--render-bands N] [--idle idle|hover] [--octomap FILE]
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/sim/sim_bridge.hpp"

#ifndef MAGPIE_DEFAULT_QOS
#define MAGPIE_DEFAULT_QOS "bringup/qos_profiles.xml"
#endif

namespace {
magpie::runtime::Executor* g_executor = nullptr;
extern "C" void OnSignal(int) {
  if (g_executor) g_executor->Shutdown();
}

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_sim --scenario FILE [options]\n"
      "\n"
      "Runs the simulated world (vehicles, sensors, cameras, objects, gripper) as a DDS\n"
      "participant 'sim', publishing what real drivers publish and rt/clock.\n"
      "\n"
      "  --scenario FILE     scenario YAML (docs/scenarios.md)\n"
      "  --seed N            RNG seed (default: the scenario's)\n"
      "  --duration S        simulated seconds to run (default: the scenario's time limit)\n"
      "  --speed max|F       max: as fast as possible; F: F x real time (default 1)\n"
      "  --report FILE       write a JSON report (real_time_factor, frames, sensor rates)\n"
      "  --domain N          DDS domain (default 42, as bringup/common.yaml)\n"
      "  --qos FILE          QoS profiles XML (default %s)\n"
      "  --camera WxH        camera resolution (default 1024x768)\n"
      "  --camera-rate HZ    camera frame rate (default 15, 0 = off)\n"
      "  --camera-latency S  exposure to publication, frames render meanwhile (default 0.03;\n"
      "                      0 = render and publish in the exposure tick)\n"
      "  --render-threads N  render workers besides the stepping thread (default 1)\n"
      "  --render-bands N    bands of rows per frame, the render threads' unit of work (default 4)\n"
      "  --idle idle|hover   what vehicles without commands do (default idle)\n"
      "  --octomap FILE      export the static obstacles as OctoMap .bt\n",
      MAGPIE_DEFAULT_QOS);
}

magpie::runtime::GivenValue Given(const std::string& value, const std::string& flag) {
  magpie::runtime::GivenValue g;
  g.scalar = value;
  g.origin = "command line: " + flag;
  return g;
}
}  // namespace

int main(int argc, char** argv) {
  namespace rt = magpie::runtime;
  rt::GivenParameters params;
  std::string report_path, speed = "1", qos = MAGPIE_DEFAULT_QOS;
  double duration_s = -1.0;
  int domain = 42;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_sim: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      Usage(stdout);
      return 0;
    } else if (a == "--scenario") {
      params["scenario"] = Given(next(), a);
    } else if (a == "--seed") {
      params["seed"] = Given(next(), a);
    } else if (a == "--duration") {
      duration_s = std::atof(next().c_str());
      if (!(duration_s > 0)) {
        std::fprintf(stderr, "magpie_sim: --duration: expected seconds > 0\n");
        return 2;
      }
    } else if (a == "--speed") {
      speed = next();
    } else if (a == "--report") {
      report_path = next();
    } else if (a == "--domain") {
      domain = std::atoi(next().c_str());
    } else if (a == "--qos") {
      qos = next();
    } else if (a == "--camera") {
      const std::string v = next();
      const auto x = v.find('x');
      if (x == std::string::npos) {
        std::fprintf(stderr, "magpie_sim: --camera: expected WxH, e.g. 2048x1536, got '%s'\n", v.c_str());
        return 2;
      }
      params["camera_width"] = Given(v.substr(0, x), a);
      params["camera_height"] = Given(v.substr(x + 1), a);
    } else if (a == "--camera-rate") {
      params["camera_rate_hz"] = Given(next(), a);
    } else if (a == "--camera-latency") {
      params["camera_latency_s"] = Given(next(), a);
    } else if (a == "--render-threads") {
      params["render_threads"] = Given(next(), a);
    } else if (a == "--render-bands") {
      params["render_bands"] = Given(next(), a);
    } else if (a == "--idle") {
      params["idle_command"] = Given(next(), a);
    } else if (a == "--octomap") {
      params["octomap_file"] = Given(next(), a);
    } else {
      std::fprintf(stderr, "magpie_sim: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (!params.count("scenario")) {
    Usage(stderr);
    return 2;
  }
  double factor = 0.0;  // 0 = max
  if (speed != "max") {
    factor = std::atof(speed.c_str());
    if (!(factor > 0)) {
      std::fprintf(stderr, "magpie_sim: --speed: expected max or a factor > 0, got '%s'\n", speed.c_str());
      return 2;
    }
  }
  params["publish_clock"] = Given("true", "(magpie_sim)");

  rt::SimClock clock;
  rt::Executor executor(clock);
  g_executor = &executor;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::string error;
  auto ctx = rt::Context::Create({"sim", domain, qos}, executor, &error);
  if (!ctx) {
    std::fprintf(stderr, "magpie_sim: %s\n", error.c_str());
    return 1;
  }
  magpie::sim::SimBridge sim;
  sim.Bind(*ctx, "sim", params);
  if (!sim.Configure(&error) || !sim.Activate(&error)) {
    std::fprintf(stderr, "magpie_sim: %s\n", error.c_str());
    return 1;
  }
  if (duration_s <= 0) duration_s = sim.world().scenario().time_limit_s;
  const int64_t end_ns = rt::SToNs(duration_s);
  std::printf("magpie_sim: running '%s' for %.1f s at speed %s\n",
              sim.world().scenario().name.c_str(), duration_s, speed.c_str());
  std::fflush(stdout);

  const auto wall_start = std::chrono::steady_clock::now();
  // Paced (factor > 0): between instants the executor still takes commands arriving from the
  // agents' processes.
  executor.SpinLockstepPaced(clock, end_ns, factor);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double sim_s = rt::NsToS(clock.NowNs());
  const auto& world = sim.world();
  std::printf("magpie_sim: %.1f s simulated in %.2f s wall (x%.1f), %llu frames\n", sim_s, wall_s,
              sim_s / wall_s, static_cast<unsigned long long>(sim.frames_rendered()));
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << "{\n  \"scenario\": \"" << world.scenario().name << "\",\n";
    out << "  \"seed\": " << world.scenario().seed << ",\n";
    out << "  \"sim_time_s\": " << sim_s << ",\n  \"wall_time_s\": " << wall_s << ",\n";
    out << "  \"real_time_factor\": " << sim_s / wall_s << ",\n";
    out << "  \"frames_rendered\": " << sim.frames_rendered() << ",\n";
    out << "  \"camera\": {\"rate_hz\": " << sim.camera_rate_hz() << "},\n";
    out << "  \"objects_total\": " << world.score().objects_total << ",\n";
    out << "  \"objects_delivered\": " << world.score().delivered() << ",\n";
    out << "  \"collisions\": " << world.score().collisions.size() << ",\n";
    out << "  \"crashes\": " << world.score().crashes.size() << ",\n";
    out << "  \"sensor_rates_hz\": {\n";
    for (int i = 0; i < world.num_agents(); ++i) {
      const auto& c = sim.counters(i);
      out << "    \"" << world.agent_id(i) << "\": {\"imu\": " << c.imu / sim_s
          << ", \"magnetometer\": " << c.magnetometer / sim_s << ", \"vio\": " << c.vio / sim_s
          << ", \"gnss\": " << c.gnss / sim_s << ", \"battery\": " << c.battery / sim_s
          << ", \"gripper\": " << c.gripper / sim_s << ", \"camera\": " << c.images / sim_s << "}"
          << (i + 1 < world.num_agents() ? "," : "") << "\n";
    }
    out << "  }\n}\n";
  }
  sim.Shutdown();
  g_executor = nullptr;
  return 0;
}
