// The container binary itself: two processes discovering each other with no master, orderly
// shutdown on SIGTERM, and one-line errors for bad configurations.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "test_util.hpp"

namespace magpie::runtime {
namespace {
using testing::RunProcess;
using testing::TempDir;

std::string Container() { return testing::BinaryDir() + "/bin/magpie_container"; }

std::string Config(const std::string& agent, int domain, const std::string& components) {
  return "agent_id: " + agent + "\ndomain_id: " + std::to_string(domain) +
         "\nqos_profiles: " + testing::QosFile() + "\ncomponents:\n" + components;
}

TEST(ContainerProcess, TwoContainersDiscoverEachOtherWithoutAMaster) {
  TempDir dir;
  const int domain = testing::UniqueDomain(10);
  const std::string talker = dir.Write(
      "mav1.yaml", Config("mav1", domain,
                          "  heartbeat:\n    plugin: magpie_example_talker\n"
                          "    parameters: {rate_hz: 50}\n"));
  const std::string listener = dir.Write(
      "mav2.yaml", Config("mav2", domain,
                          "  neighbours:\n    plugin: magpie_example_listener\n"
                          "    parameters: {sources: [mav1], exit_after: 20}\n"));
  // The talker runs until killed by its timeout; the listener stops itself after 20 samples.
  pid_t talker_pid = fork();
  if (talker_pid == 0) {
    std::freopen((dir.path() + "/talker.log").c_str(), "w", stderr);
    std::freopen((dir.path() + "/talker.out").c_str(), "w", stdout);
    execl("/usr/bin/timeout", "timeout", "-s", "KILL", "60", Container().c_str(),
          talker.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto r = RunProcess({Container(), listener}, 40, dir, "listener");
  kill(talker_pid, SIGTERM);
  int status = 0;
  waitpid(talker_pid, &status, 0);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("received 20 heartbeats, stopping"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("from mav1/heartbeat"), std::string::npos) << r.err;
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ContainerProcess, SigtermShutsDownInOrderWithExitZero) {
  TempDir dir;
  const std::string cfg = dir.Write(
      "mav1.yaml", Config("mav1", testing::UniqueDomain(11),
                          "  heartbeat:\n    plugin: magpie_example_talker\n"));
  int out_pipe[2];
  ASSERT_EQ(pipe(out_pipe), 0);
  pid_t pid = fork();
  if (pid == 0) {
    dup2(out_pipe[1], STDOUT_FILENO);
    close(out_pipe[0]);
    std::freopen("/dev/null", "w", stderr);
    execl(Container().c_str(), "magpie_container", cfg.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out_pipe[1]);
  // Wait (blocking read, no sleep) for the line the container prints once everything is active.
  FILE* out = fdopen(out_pipe[0], "r");
  char line[512] = {0};
  ASSERT_NE(std::fgets(line, sizeof line, out), nullptr);
  EXPECT_NE(std::string(line).find("mav1 running 1 components"), std::string::npos) << line;
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  std::string rest;
  while (std::fgets(line, sizeof line, out) != nullptr) rest += line;
  fclose(out);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(rest.find("mav1 stopped"), std::string::npos) << rest;
}

struct BadCase {
  const char* name;
  std::string yaml;
  std::string expect;
};

TEST(ContainerProcess, BadConfigsExitNonZeroWithOneLine) {
  TempDir dir;
  const int d = testing::UniqueDomain(12);
  const std::string msgs_lib = testing::BinaryDir() + "/lib/libmagpie_msgs.so";
  const BadCase cases[] = {
      {"missing_plugin", Config("mav1", d, "  t:\n    plugin: /nonexistent/libfoo.so\n"),
       "components.t.plugin: /nonexistent/libfoo.so: plugin file not found"},
      {"no_descriptor", Config("mav1", d, "  t:\n    plugin: " + msgs_lib + "\n"),
       "expected a magpie component plugin exporting magpie_component_descriptor"},
      {"unknown_parameter",
       Config("mav1", d, "  t:\n    plugin: magpie_example_talker\n    parameters: {rait_hz: 3}\n"),
       "components.t.parameters.rait_hz: unknown parameter"},
      {"wrong_type",
       Config("mav1", d, "  t:\n    plugin: magpie_example_talker\n    parameters: {rate_hz: [1]}\n"),
       "components.t.parameters.rate_hz: expected a number in [0.01, 10000] Hz, got [1]"},
      {"out_of_range",
       Config("mav1", d, "  t:\n    plugin: magpie_example_talker\n    parameters: {rate_hz: 0}\n"),
       "components.t.parameters.rate_hz: expected a number in [0.01, 10000] Hz, got 0"},
      {"malformed", "agent_id: mav1\ncomponents: {t: [\n", "malformed YAML"},
      {"missing_qos_file", "agent_id: mav1\nqos_profiles: nowhere.xml\n",
       "nowhere.xml: QoS profile file not found"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir.Write(std::string(c.name) + ".yaml", c.yaml);
    const auto r = RunProcess({Container(), path}, 30, dir, c.name);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    // Exactly one line on stderr, naming the file.
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
}

TEST(ContainerProcess, HelpDocumentsUsage) {
  TempDir dir;
  const auto r = RunProcess({Container(), "--help"}, 10, dir, "help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("usage: magpie_container <config.yaml>"), std::string::npos) << r.out;
  const auto bad = RunProcess({Container()}, 10, dir, "noargs");
  EXPECT_EQ(bad.exit_code, 2);
}

}  // namespace
}  // namespace magpie::runtime
