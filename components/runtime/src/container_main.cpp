// magpie_container: one process per MAV. Loads the components its YAML names and runs them on one
// single-threaded executor until SIGINT/SIGTERM, then shuts down in order and exits 0.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/executor.hpp"

namespace {

magpie::runtime::Executor* g_executor = nullptr;

extern "C" void OnSignal(int) {
  if (g_executor != nullptr) g_executor->Shutdown();
}

void PrintUsage(FILE* out) {
  std::fprintf(out,
               "usage: magpie_container <config.yaml> [--agent ID] [--domain N]\n"
               "\n"
               "Runs one MAV's components (plugins) in one process with one DDS participant.\n"
               "\n"
               "  <config.yaml>  container configuration, e.g. bringup/mav1.yaml (see\n"
               "                 docs/architecture.md, 'Container configuration')\n"
               "  --agent ID     override agent_id (the topic namespace rt/<ID>/...)\n"
               "  --domain N     override domain_id (DDS domain, 0..232)\n"
               "  --help         this text\n"
               "\n"
               "Plugins are searched in the config's plugin_path, $MAGPIE_PLUGIN_PATH and\n"
               "<dir of this executable>/../lib. Stops on SIGINT or SIGTERM (exit 0).\n"
               "Exit codes: 0 orderly shutdown, 1 configuration or start-up error, 2 usage.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path;
  std::string agent_override;
  int domain_override = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      PrintUsage(stdout);
      return 0;
    } else if (arg == "--agent" && i + 1 < argc) {
      agent_override = argv[++i];
    } else if (arg == "--domain" && i + 1 < argc) {
      char* end = nullptr;
      domain_override = static_cast<int>(std::strtol(argv[++i], &end, 10));
      if (*end != '\0' || domain_override < 0 || domain_override > 232) {
        std::fprintf(stderr, "magpie_container: --domain: expected an integer in [0, 232]\n");
        return 2;
      }
    } else if (!arg.empty() && arg[0] != '-' && config_path.empty()) {
      config_path = arg;
    } else {
      std::fprintf(stderr, "magpie_container: unexpected argument '%s'\n", arg.c_str());
      PrintUsage(stderr);
      return 2;
    }
  }
  if (config_path.empty()) {
    PrintUsage(stderr);
    return 2;
  }

  magpie::runtime::ContainerConfig config;
  std::string error;
  if (!magpie::runtime::LoadContainerConfig(config_path, &config, &error)) {
    std::fprintf(stderr, "magpie_container: %s\n", error.c_str());
    return 1;
  }
  if (!agent_override.empty()) config.agent_id = agent_override;
  if (domain_override >= 0) config.domain_id = domain_override;

  std::unique_ptr<magpie::runtime::Clock> clock;
  if (config.clock == "sim") {
    clock = std::make_unique<magpie::runtime::SimClock>();
  } else {
    clock = std::make_unique<magpie::runtime::WallClock>();
  }
  magpie::runtime::Executor executor(*clock);
  g_executor = &executor;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  auto container = magpie::runtime::Container::Create(config, executor, &error);
  if (!container) {
    std::fprintf(stderr, "magpie_container: %s\n", error.c_str());
    return 1;
  }
  // Tests and launch scripts wait for this line.
  std::printf("magpie_container: %s running %zu components on domain %d\n",
              config.agent_id.c_str(), container->size(), config.domain_id);
  std::fflush(stdout);
  executor.Spin();
  container->Shutdown();
  std::printf("magpie_container: %s stopped\n", config.agent_id.c_str());
  std::fflush(stdout);
  g_executor = nullptr;
  return 0;
}
