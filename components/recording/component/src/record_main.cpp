// magpie_record: records a running team (any participant on the domain) to MCAP. See
// docs/recording.md.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "magpie/recording/mcap_info.hpp"
#include "magpie/recording/recorder.hpp"

namespace {
std::atomic<bool> g_stop{false};

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_record info FILE.mcap\n"
      "       magpie_record [-o FILE.mcap] [--topics REGEX ...] [--exclude REGEX]\n"
      "                     [--agent ID [--all-agents]] [--domain N] [--qos FILE.xml [--profile NAME]]\n"
      "                     [--keystore DIR [--enclave NAME]]  (a secure team; enclave default tools)\n"
      "                     [--compression zstd|lz4|none] [--split-size MB] [--split-duration S]\n"
      "                     [--queue-mb MB] [--duration S] [--no-crc]\n"
      "\n"
      "Joins DDS domain N (default 42, as bringup/common.yaml) and records every topic it\n"
      "discovers (with --agent: that agent's rt/<ID>/... and rt/swarm/... only, unless\n"
      "--all-agents) to an MCAP file readable by Foxglove, Lichtblick and ros2 bag (ros2idl\n"
      "schemas, cdr messages, rosbag2's offered_qos_profiles). SIGINT/SIGTERM or --duration stop it;\n"
      "the file is readable up to its last chunk (at most 1 s old) even if it is killed.\n"
      "'info' lists a file's topics, types, message counts, rates, duration and the drops the\n"
      "recorder stored in it when it closed the file (like ros2 bag info).\n"
      "Exit status: 0 ok, 1 runtime error, 2 usage error.\n");
}

// magpie_record info FILE: one streaming pass over the data section (works on cut files too).
int Info(const std::string& path) {
  magpie::recording::McapFileInfo info;
  std::string error;
  if (!magpie::recording::ReadMcapInfo(path, &info, &error)) {
    std::fprintf(stderr, "magpie_record: %s\n", error.c_str());
    return 1;
  }
  std::fputs(magpie::recording::FormatMcapInfo(info).c_str(), stdout);
  if (!info.error.empty()) {
    std::fprintf(stderr, "magpie_record: %s\n", info.error.c_str());
    return 1;
  }
  return 0;
}

double Number(const std::string& flag, const std::string& v, double lo) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(d >= lo)) {
    std::fprintf(stderr, "magpie_record: %s: expected a number >= %g, got '%s'\n", flag.c_str(), lo, v.c_str());
    std::exit(2);
  }
  return d;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "info") {
    if (argc != 3) {
      Usage(stderr);
      return 2;
    }
    return Info(argv[2]);
  }
  magpie::recording::RecorderOptions o;
  o.domain_id = 42;
  double duration_s = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_record: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      Usage(stdout);
      return 0;
    } else if (a == "-o" || a == "--output") {
      o.output = next();
    } else if (a == "--topics") {
      o.topics.include.push_back(next());
      while (i + 1 < argc && argv[i + 1][0] != '-') o.topics.include.push_back(argv[++i]);
    } else if (a == "--exclude") {
      o.topics.exclude = next();
    } else if (a == "--agent") {
      o.topics.agent = next();
    } else if (a == "--all-agents") {
      o.topics.all_agents = true;
    } else if (a == "--domain") {
      o.domain_id = static_cast<int>(Number(a, next(), 0));
    } else if (a == "--qos") {
      o.qos_file = next();
    } else if (a == "--profile") {
      o.participant_profile = next();
    } else if (a == "--keystore") {
      o.security.keystore = next();
      if (o.security.enclave.empty()) o.security.enclave = "tools";
    } else if (a == "--enclave") {
      o.security.enclave = next();
    } else if (a == "--compression") {
      o.compression = next();
    } else if (a == "--no-crc") {
      o.crc = false;
    } else if (a == "--split-size") {
      o.split_bytes = static_cast<uint64_t>(Number(a, next(), 0) * 1e6);
    } else if (a == "--split-duration") {
      o.split_duration_s = Number(a, next(), 0);
    } else if (a == "--queue-mb") {
      o.queue_bytes = static_cast<uint64_t>(Number(a, next(), 1) * 1e6);
    } else if (a == "--duration") {
      duration_s = Number(a, next(), 0);
    } else {
      std::fprintf(stderr, "magpie_record: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (!o.security.enclave.empty() && o.security.keystore.empty()) {
    std::fprintf(stderr, "magpie_record: --enclave needs --keystore DIR (the team keystore it is in)\n");
    return 2;
  }
  std::string error;
  auto recorder = magpie::recording::Recorder::Create(o, &error);
  if (!recorder) {
    std::fprintf(stderr, "magpie_record: %s\n", error.c_str());
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop.store(true); };
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  if (!recorder->Start(&error)) {
    std::fprintf(stderr, "magpie_record: %s\n", error.c_str());
    return 1;
  }
  std::fprintf(stderr, "magpie_record: recording domain %d to %s\n", o.domain_id, o.output.c_str());
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop.load() &&
         (duration_s <= 0.0 || std::chrono::steady_clock::now() - start <
                                   std::chrono::duration<double>(duration_s))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const bool ok = recorder->Stop(&error);
  const auto s = recorder->stats();
  for (const auto& [topic, t] : s.topics) {
    std::printf("%8llu recorded %6llu dropped  %s  [%s]\n", static_cast<unsigned long long>(t.recorded),
                static_cast<unsigned long long>(t.dropped), topic.c_str(), t.type.c_str());
  }
  std::printf("magpie_record: %llu samples on %zu topics, %llu dropped, %llu bytes in %zu file(s)\n",
              static_cast<unsigned long long>(s.recorded), s.topics.size(),
              static_cast<unsigned long long>(s.dropped), static_cast<unsigned long long>(s.bytes),
              s.files.size());
  if (!ok) {
    std::fprintf(stderr, "magpie_record: %s\n", error.c_str());
    return 1;
  }
  return 0;
}
