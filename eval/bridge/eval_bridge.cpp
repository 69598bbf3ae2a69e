// magpie_eval_bridge: what the bridge costs (docs/results.md "Bridge cost").
//
// Runs a simulated team with every agent in its own container process (magpie_mission
// --processes, real time) and the standalone bridge (magpie_bridge) as a process of its own on
// the same domain, connects a Foxglove WebSocket client (websocketpp, here) and measures the
// bridge process's CPU time (utime + stime from /proc/<pid>/stat) over a window:
//   1. idle: no client subscribed (the bridge reads only the team view's topics);
//   2. every channel but the images subscribed (the mission's rates);
//   3. the same plus one agent's camera (--images AGENT; on demand).
// Prints per window the CPU as % of one core, the messages and bytes per second the client
// received, and the frames the bridge dropped for the client.
//   magpie_eval_bridge [--scenario FILE] [--window S] [--warmup S] [--images AGENT]
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include "magpie/common/cli.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/domain.hpp"

#ifndef MAGPIE_SOURCE_DIR
#define MAGPIE_SOURCE_DIR "."
#endif

namespace {

constexpr const char* kTool = "magpie_eval_bridge";
using Client = websocketpp::client<websocketpp::config::asio_client>;
using nlohmann::json;

pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    if (!log.empty()) {
      FILE* f = std::fopen(log.c_str(), "w");
      if (f) {
        dup2(fileno(f), 1);
        dup2(fileno(f), 2);
      }
    }
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// utime + stime of a process, seconds.
double CpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream in(s.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The port magpie_bridge printed in its log.
int WaitForPort(const std::string& log, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    std::ifstream f(log);
    std::string line;
    while (std::getline(f, line)) {
      const size_t at = line.find("ws://");
      if (at == std::string::npos) continue;
      const size_t colon = line.find(':', at + 5);
      if (colon != std::string::npos) return std::atoi(line.c_str() + colon + 1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return -1;
}

struct Channel {
  uint32_t id = 0;
  std::string topic, schema_name;
};

class Viewer {
 public:
  explicit Viewer(int port) : port_(port) {}
  bool Connect(std::string* error) {
    client_.clear_access_channels(websocketpp::log::alevel::all);
    client_.clear_error_channels(websocketpp::log::elevel::all);
    client_.init_asio();
    client_.set_message_handler([this](websocketpp::connection_hdl, Client::message_ptr m) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (m->get_opcode() == websocketpp::frame::opcode::text) {
        const json j = json::parse(m->get_payload(), nullptr, false);
        if (j.is_object() && j.value("op", "") == "advertise") {
          for (const auto& c : j["channels"]) {
            channels_[c["topic"]] = Channel{c["id"], c["topic"], c.value("schemaName", "")};
          }
        }
        return;
      }
      const std::string& p = m->get_payload();
      if (p.size() >= 13 && static_cast<uint8_t>(p[0]) == 1) {
        ++messages_;
        bytes_ += p.size();
      }
    });
    websocketpp::lib::error_code ec;
    auto con = client_.get_connection("ws://127.0.0.1:" + std::to_string(port_) + "/", ec);
    if (ec) {
      *error = ec.message();
      return false;
    }
    con->add_subprotocol("foxglove.websocket.v1");
    hdl_ = con->get_handle();
    client_.connect(con);
    thread_ = std::thread([this] { client_.run(); });
    return true;
  }
  ~Viewer() {
    websocketpp::lib::error_code ec;
    client_.close(hdl_, websocketpp::close::status::normal, "", ec);
    client_.stop();
    if (thread_.joinable()) thread_.join();
  }
  std::map<std::string, Channel> channels() {
    std::lock_guard<std::mutex> lock(mutex_);
    return channels_;
  }
  void Subscribe(const std::vector<Channel>& list) {
    json subs = json::array();
    for (const auto& c : list) subs.push_back({{"id", next_sub_++}, {"channelId", c.id}});
    websocketpp::lib::error_code ec;
    client_.send(hdl_, json{{"op", "subscribe"}, {"subscriptions", subs}}.dump(),
                 websocketpp::frame::opcode::text, ec);
  }
  void Counts(uint64_t* messages, uint64_t* bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    *messages = messages_;
    *bytes = bytes_;
  }

 private:
  int port_;
  Client client_;
  websocketpp::connection_hdl hdl_;
  std::thread thread_;
  std::mutex mutex_;
  std::map<std::string, Channel> channels_;
  uint64_t messages_ = 0, bytes_ = 0;
  uint32_t next_sub_ = 1;
};

struct Window {
  std::string what;
  double cpu_pct = 0, msgs_per_s = 0, kbytes_per_s = 0;
  size_t channels = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::string scenario = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/mbzirc2017.yaml";
  double window_s = 30.0, warmup_s = 25.0;
  std::string images = "mav1";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_bridge: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scenario") {
      scenario = next();
    } else if (a == "--window") {
      window_s = magpie::common::RequireDoubleArg(kTool, a, next(), 0.1, 3600.0);
    } else if (a == "--warmup") {
      warmup_s = magpie::common::RequireDoubleArg(kTool, a, next(), 0.0, 3600.0);
    } else if (a == "--images") {
      images = next();
    } else {
      std::fprintf(stderr,
                   "usage: magpie_eval_bridge [--scenario FILE] [--window S] [--warmup S] [--images AGENT]\n");
      return 2;
    }
  }
  if (!(window_s > 0) || !(warmup_s >= 0)) {
    std::fprintf(stderr, "magpie_eval_bridge: --window > 0 and --warmup >= 0 s expected\n");
    return 2;
  }
  std::string error;
  const int domain = magpie::runtime::ReserveLocalDomain(0, &error);
  if (domain < 0) {
    std::fprintf(stderr, "magpie_eval_bridge: %s\n", error.c_str());
    return 1;
  }
  const std::string bin = magpie::runtime::ExecutableDir();
  const std::string work = "/tmp/magpie_eval_bridge_" + std::to_string(getpid());
  std::system(("mkdir -p " + work).c_str());
  const double run_s = warmup_s + 3 * window_s + 60;
  const pid_t mission = Spawn({bin + "/magpie_mission", "--scenario", scenario, "--processes",
                               "--speed", "1", "--domain", std::to_string(domain), "--quiet",
                               "--time-limit", std::to_string(run_s)},
                              work + "/mission.log");
  const pid_t bridge = Spawn({bin + "/magpie_bridge", "--domain", std::to_string(domain), "--port",
                              "0", "--host", "127.0.0.1", "--qos",
                              std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml",
                              "--config", std::string(MAGPIE_SOURCE_DIR) + "/bringup/ground.yaml"},
                             work + "/bridge.log");
  auto cleanup = [&] {
    ::kill(-bridge, SIGINT);
    ::kill(-mission, SIGINT);
    int st = 0;
    waitpid(bridge, &st, 0);
    waitpid(mission, &st, 0);
  };
  const int port = WaitForPort(work + "/bridge.log", 20.0);
  if (port <= 0) {
    std::fprintf(stderr, "magpie_eval_bridge: the bridge did not start (see %s/bridge.log)\n", work.c_str());
    cleanup();
    return 1;
  }
  std::printf("team on domain %d (%s, --processes, real time), bridge on port %d; warm-up %.0f s\n",
              domain, scenario.c_str(), port, warmup_s);
  std::fflush(stdout);
  Viewer viewer(port);
  if (!viewer.Connect(&error)) {
    std::fprintf(stderr, "magpie_eval_bridge: %s\n", error.c_str());
    cleanup();
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(warmup_s));
  std::vector<Window> windows;
  auto measure = [&](const std::string& what, size_t channels) {
    uint64_t m0, b0, m1, b1;
    viewer.Counts(&m0, &b0);
    const double c0 = CpuSeconds(bridge);
    const auto t0 = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(window_s));
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double c1 = CpuSeconds(bridge);
    viewer.Counts(&m1, &b1);
    windows.push_back({what, 100.0 * (c1 - c0) / dt, (m1 - m0) / dt, (b1 - b0) / dt / 1e3, channels});
  };
  measure("idle (no subscription)", 0);
  std::vector<Channel> team, camera;
  for (const auto& [topic, c] : viewer.channels()) {
    if (c.schema_name == "sensor_msgs/msg/Image") {
      if (topic == "/" + images + "/camera/image_raw") camera.push_back(c);
      continue;
    }
    team.push_back(c);
  }
  viewer.Subscribe(team);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  measure("every channel but images", team.size());
  viewer.Subscribe(camera);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  measure("... and " + images + "'s camera", team.size() + camera.size());
  cleanup();
  std::string dropped = "?";
  {
    std::ifstream f(work + "/bridge.log");
    std::string line;
    while (std::getline(f, line)) {
      const size_t at = line.find(" dropped for slow clients");
      if (at == std::string::npos) continue;
      const size_t start = line.rfind(", ", at);
      dropped = line.substr(start == std::string::npos ? 0 : start + 2, at - (start + 2));
    }
  }
  std::printf("\n%-34s %9s %13s %12s %10s\n", "window", "channels", "bridge CPU %", "messages/s", "kB/s");
  for (const auto& w : windows) {
    std::printf("%-34s %9zu %13.1f %12.0f %10.0f\n", w.what.c_str(), w.channels, w.cpu_pct,
                w.msgs_per_s, w.kbytes_per_s);
  }
  std::printf("frames dropped for the client over the run: %s\n", dropped.c_str());
  std::printf("target: forwarding every agent's topics without images <= 10 %% of one core: %s\n",
              windows.size() > 1 && windows[1].cpu_pct <= 10.0 ? "met" : "NOT met");
  std::system(("rm -rf " + work).c_str());
  return 0;
}
