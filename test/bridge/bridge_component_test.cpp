// The bridge loaded into a container (magpie_bridge_component): bad parameters are errors that
// name them; a good config serves the operator page on its port.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

#include "magpie/runtime/container.hpp"
#include "magpie/runtime/executor.hpp"
#include "../runtime/test_util.hpp"

namespace magpie::bridge {
namespace {
namespace rt = magpie::runtime;

std::string Config(int domain, const std::string& parameters) {
  return "agent_id: ground\ndomain_id: " + std::to_string(domain) + "\nqos_profiles: " +
         rt::testing::QosFile() + "\nplugin_path: [" + rt::testing::BinaryDir() +
         "/lib]\ncomponents:\n  bridge:\n    plugin: magpie_bridge_component\n    parameters: " +
         parameters + "\n";
}

// A TCP port free right now (the kernel's pick for port 0).
int FreePort() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(s);
    return -1;
  }
  ::close(s);
  return ntohs(a.sin_port);
}

// GET path over plain HTTP/1.0; the whole response.
std::string Get(int port, const std::string& path) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
    const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (::send(s, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size())) {
      char buf[4096];
      for (ssize_t n; (n = ::recv(s, buf, sizeof(buf), 0)) > 0;) out.append(buf, static_cast<size_t>(n));
    }
  }
  ::close(s);
  return out;
}

TEST(BridgeComponent, BadArenaParametersAreErrorsNamingThem) {
  rt::testing::TempDir dir;
  rt::SimClock clock;
  rt::Executor executor(clock);
  const std::pair<const char*, const char*> cases[] = {
      {"{port: 0, drop_zone_m: [1, 2]}", "drop_zone_m: got 2 numbers, expected x, y, top z"},
      {"{port: 0, arena_boundary_m: [0, 0, 1, 1]}", "arena_boundary_m"},
      {"{port: 0, drop_size_m: [0, 3]}", "drop_size_m"},
      {"{port: 70000}", "port"},
  };
  for (const auto& [params, expected] : cases) {
    rt::ContainerConfig config;
    std::string error;
    ASSERT_TRUE(rt::LoadContainerConfig(dir.Write("c.yaml", Config(rt::testing::UniqueDomain(0), params)),
                                        &config, &error)) << error;
    EXPECT_EQ(rt::Container::Create(config, executor, &error), nullptr) << params;
    EXPECT_NE(error.find(expected), std::string::npos) << params << " -> " << error;
  }
}

TEST(BridgeComponent, ServesTheOperatorPageOnItsPort) {
  rt::testing::TempDir dir;
  rt::SimClock clock;
  rt::Executor executor(clock);
  const int port = FreePort();
  ASSERT_GT(port, 0);
  rt::ContainerConfig config;
  std::string error;
  ASSERT_TRUE(rt::LoadContainerConfig(
      dir.Write("c.yaml", Config(rt::testing::UniqueDomain(1),
                                 "{host: 127.0.0.1, port: " + std::to_string(port) +
                                     ", arena_boundary_m: [0, 0, 90, 0, 90, 60, 0, 60], "
                                     "drop_zone_m: [45, -4, 0.5]}")),
      &config, &error)) << error;
  auto container = rt::Container::Create(config, executor, &error);
  ASSERT_NE(container, nullptr) << error;
  const std::string page = Get(port, "/");
  EXPECT_EQ(page.rfind("HTTP/1.", 0), 0u) << page.substr(0, 100);
  EXPECT_NE(page.find(" 200 "), std::string::npos) << page.substr(0, 100);
  EXPECT_NE(page.find("<!doctype html>"), std::string::npos);
  EXPECT_NE(Get(port, "/nothing").find(" 404 "), std::string::npos);
  container->Shutdown();
  EXPECT_EQ(Get(port, "/"), "");  // the port is closed with the component
}

// bringup/ground.yaml: the team's common settings, no flight stack, the bridge.
TEST(BridgeComponent, ShippedGroundStationConfigRunsOnlyTheBridge) {
  rt::ContainerConfig config;
  std::string error;
  ASSERT_TRUE(rt::LoadContainerConfig(rt::testing::SourceDir() + "/bringup/ground.yaml", &config, &error))
      << error;
  EXPECT_EQ(config.agent_id, "ground");
  std::vector<std::string> enabled;
  for (const auto& c : config.components) {
    if (c.enabled) enabled.push_back(c.plugin);
  }
  EXPECT_EQ(enabled, std::vector<std::string>{"magpie_bridge_component"});
}

}  // namespace
}  // namespace magpie::bridge
