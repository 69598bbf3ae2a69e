// magpie_replay: publishes a recorded MCAP file back onto DDS. See docs/recording.md.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "magpie/recording/replayer.hpp"

namespace {
std::atomic<bool> g_stop{false};

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_replay FILE.mcap [--rate F] [--clock [--clock-hz HZ]] [--topics REGEX ...]\n"
      "                     [--exclude REGEX] [--remap FROM:=TO ...] [--domain N]\n"
      "                     [--qos FILE.xml [--profile NAME]] [--wait-for-readers S]\n"
      "\n"
      "Publishes the recorded samples (their exact bytes) on DDS domain N (default 42) with their\n"
      "types and QoS, paced by their log times x F (--rate 0: as fast as possible). --clock also\n"
      "publishes rt/clock (rosgraph_msgs/Clock) from the log time, for containers with clock: sim.\n"
      "--topics/--exclude select by recorded DDS name (rt/...); --remap renames (ROS or DDS names).\n"
      "Exit status: 0 ok, 1 error, 2 usage error.\n");
}
}  // namespace

int main(int argc, char** argv) {
  magpie::recording::ReplayOptions o;
  o.domain_id = 42;
  std::string error;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_replay: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](double lo) {
      const std::string v = next();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(d >= lo)) {
        std::fprintf(stderr, "magpie_replay: %s: expected a number >= %g, got '%s'\n", a.c_str(), lo, v.c_str());
        std::exit(2);
      }
      return d;
    };
    if (a == "-h" || a == "--help") {
      Usage(stdout);
      return 0;
    } else if (a == "--rate") {
      o.rate = number(0);
    } else if (a == "--clock") {
      o.clock = true;
    } else if (a == "--clock-hz") {
      o.clock_hz = number(1e-3);
    } else if (a == "--topics") {
      o.topics.include.push_back(next());
      while (i + 1 < argc && argv[i + 1][0] != '-') o.topics.include.push_back(argv[++i]);
    } else if (a == "--exclude") {
      o.topics.exclude = next();
    } else if (a == "--remap") {
      if (!magpie::recording::ParseRemap(next(), &o.remap, &error)) {
        std::fprintf(stderr, "magpie_replay: %s\n", error.c_str());
        return 2;
      }
    } else if (a == "--domain") {
      o.domain_id = static_cast<int>(number(0));
    } else if (a == "--qos") {
      o.qos_file = next();
    } else if (a == "--profile") {
      o.participant_profile = next();
    } else if (a == "--wait-for-readers") {
      o.wait_for_readers_s = number(0);
    } else if (!a.empty() && a[0] != '-' && o.file.empty()) {
      o.file = a;
    } else {
      std::fprintf(stderr, "magpie_replay: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (o.file.empty()) {
    Usage(stderr);
    return 2;
  }
  auto replayer = magpie::recording::Replayer::Create(o, &error);
  if (!replayer) {
    std::fprintf(stderr, "magpie_replay: %s\n", error.c_str());
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop.store(true); };
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  const bool ok = replayer->Run(&g_stop, &error);
  const auto& s = replayer->stats();
  for (const auto& [topic, n] : s.published_by_topic) {
    std::printf("%8llu  %s\n", static_cast<unsigned long long>(n), topic.c_str());
  }
  std::printf("magpie_replay: %llu published, %llu skipped%s\n",
              static_cast<unsigned long long>(s.published), static_cast<unsigned long long>(s.skipped),
              s.truncated ? " (the file ends early: a cut recording, played up to its last chunk)" : "");
  if (!ok) {
    std::fprintf(stderr, "magpie_replay: %s\n", error.c_str());
    return 1;
  }
  return 0;
}
