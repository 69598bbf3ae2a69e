// magpie_bridge: the ground station's bridge as a command: joins a DDS domain, serves every
// topic of a running team to Foxglove / Lichtblick (Foxglove WebSocket) and the operator page
// on one port. See docs/operator.md.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "magpie/bridge/bridge.hpp"
#include "magpie/bridge/bridge_component.hpp"
#include "magpie/runtime/container.hpp"

namespace {
std::atomic<bool> g_stop{false};

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_bridge [--port P] [--host ADDR] [--domain N] [--qos FILE.xml [--profile NAME]]\n"
      "                     [--config CONTAINER.yaml] [--drop-size X Y] [--topics REGEX ...]\n"
      "                     [--exclude REGEX] [--issuer NAME] [--duration S]\n"
      "                     [--keystore DIR [--enclave NAME]]  (a secure team; enclave default ground)\n"
      "\n"
      "Joins DDS domain N (default 42, as bringup/common.yaml) and serves the team on port P\n"
      "(default 8765): a Foxglove WebSocket (foxglove.websocket.v1; in Foxglove or Lichtblick:\n"
      "open connection, Foxglove WebSocket, ws://HOST:P) with every discovered topic of a known\n"
      "type (cdr, ros2idl schemas), /magpie/scene (foxglove.SceneUpdate) and /magpie/operator, and\n"
      "the operator page at http://HOST:P/ (map, agents, pause / resume / return and land / land).\n"
      "--config reads the arena (arena_boundary_m, drop_zone_m) from the mission component of a\n"
      "container YAML, e.g. bringup/ground.yaml. SIGINT/SIGTERM or --duration stop it.\n"
      "Exit status: 0 ok, 1 runtime error, 2 usage error.\n");
}

double Number(const std::string& flag, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(d >= lo && d <= hi)) {
    std::fprintf(stderr, "magpie_bridge: %s: expected a number in [%g, %g], got '%s'\n", flag.c_str(),
                 lo, hi, v.c_str());
    std::exit(2);
  }
  return d;
}

std::vector<double> Numbers(const magpie::runtime::GivenValue& v, const std::string& key, bool* ok) {
  std::vector<double> out;
  for (const std::string& s : v.sequence) {
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') {
      std::fprintf(stderr, "magpie_bridge: %s: %s: expected numbers, got '%s'\n", v.origin.c_str(),
                   key.c_str(), s.c_str());
      *ok = false;
    }
    out.push_back(d);
  }
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  magpie::bridge::BridgeOptions o;
  o.domain_id = 42;
  std::string config;
  std::vector<double> drop_size = {3.0, 3.0};
  double duration_s = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_bridge: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      Usage(stdout);
      return 0;
    } else if (a == "--port") {
      o.server.port = static_cast<uint16_t>(Number(a, next(), 0, 65535));
    } else if (a == "--host") {
      o.server.host = next();
    } else if (a == "--domain") {
      o.domain_id = static_cast<int>(Number(a, next(), 0, 232));
    } else if (a == "--qos") {
      o.qos_file = next();
    } else if (a == "--profile") {
      o.participant_profile = next();
    } else if (a == "--keystore") {
      o.security.keystore = next();
      if (o.security.enclave.empty()) o.security.enclave = "ground";
    } else if (a == "--enclave") {
      o.security.enclave = next();
    } else if (a == "--config") {
      config = next();
    } else if (a == "--drop-size") {
      drop_size[0] = Number(a, next(), 0.01, 1000);
      drop_size[1] = Number(a, next(), 0.01, 1000);
    } else if (a == "--topics") {
      while (i + 1 < argc && argv[i + 1][0] != '-') o.topics.include.push_back(argv[++i]);
    } else if (a == "--exclude") {
      o.topics.exclude = next();
    } else if (a == "--issuer") {
      o.issuer = next();
    } else if (a == "--duration") {
      duration_s = Number(a, next(), 0, 1e9);
    } else {
      std::fprintf(stderr, "magpie_bridge: unknown argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (!o.security.enclave.empty() && o.security.keystore.empty()) {
    std::fprintf(stderr, "magpie_bridge: --enclave needs --keystore DIR (the team keystore it is in)\n");
    return 2;
  }
  if (!config.empty()) {
    magpie::runtime::ContainerConfig c;
    std::string error;
    if (!magpie::runtime::LoadContainerConfig(config, &c, &error)) {
      std::fprintf(stderr, "magpie_bridge: %s\n", error.c_str());
      return 2;
    }
    bool ok = true;
    std::vector<double> boundary, drop;
    for (const auto& comp : c.components) {
      if (comp.plugin != "magpie_mission_component") continue;
      if (auto it = comp.parameters.find("arena_boundary_m"); it != comp.parameters.end()) {
        boundary = Numbers(it->second, "arena_boundary_m", &ok);
      }
      if (auto it = comp.parameters.find("drop_zone_m"); it != comp.parameters.end()) {
        drop = Numbers(it->second, "drop_zone_m", &ok);
      }
    }
    if (!ok) return 2;
    if (!magpie::bridge::ArenaFromParameters(boundary, drop, drop_size, &o.arena, &error)) {
      std::fprintf(stderr, "magpie_bridge: %s: %s\n", config.c_str(), error.c_str());
      return 2;
    }
  }
  std::string error;
  auto bridge = magpie::bridge::Bridge::Create(o, &error);
  if (!bridge) {
    std::fprintf(stderr, "magpie_bridge: %s\n", error.c_str());
    return 2;
  }
  if (!bridge->Start(&error)) {
    std::fprintf(stderr, "magpie_bridge: %s\n", error.c_str());
    return 1;
  }
  std::printf("magpie_bridge: domain %d, Foxglove WebSocket ws://%s:%u/, operator page http://%s:%u/\n",
              o.domain_id, o.server.host.c_str(), bridge->port(), o.server.host.c_str(), bridge->port());
  std::fflush(stdout);
  signal(SIGINT, [](int) { g_stop = true; });
  signal(SIGTERM, [](int) { g_stop = true; });
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s) {
      break;
    }
  }
  const magpie::bridge::BridgeStats s = bridge->stats();
  bridge->Stop();
  std::printf("magpie_bridge: %zu channels, %llu samples forwarded, %llu dropped for slow clients, "
              "%llu commands sent, %llu rejected\n",
              s.channels, static_cast<unsigned long long>(s.forwarded),
              static_cast<unsigned long long>(s.server.dropped),
              static_cast<unsigned long long>(s.commands_sent),
              static_cast<unsigned long long>(s.commands_rejected));
  return 0;
}
