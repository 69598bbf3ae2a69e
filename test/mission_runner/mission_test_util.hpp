// Helpers shared by the mission-runner tests: shipped scenarios, the small two-agent mission and
// variants of it with extra scenario events.
#pragma once

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "magpie/sim/mission_runner.hpp"

namespace magpie::sim::testing {

inline std::string Scenario(const std::string& name) {
  return std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/" + name + ".yaml";
}

inline MissionRunOptions SmallMission() {
  MissionRunOptions o;
  o.scenario_file = Scenario("two_agents_small");
  o.progress_period_s = 0.0;
  o.work_dir = std::string(MAGPIE_BINARY_DIR) + "/tmp_mission_runner_" + std::to_string(getpid());
  return o;
}

// two_agents_small with `events_yaml` appended to its events, as a scenario file of its own.
inline std::string SmallWith(const std::string& name, const std::string& events_yaml) {
  std::ifstream in(Scenario("two_agents_small"));
  std::stringstream text;
  text << in.rdbuf() << events_yaml;
  const std::string path = std::string(MAGPIE_BINARY_DIR) + "/tmp_" + name + "_" +
                           std::to_string(getpid()) + ".yaml";
  std::ofstream(path) << text.str();
  return path;
}

}  // namespace magpie::sim::testing
