// A Foxglove WebSocket server for the outside check (ws_check.mjs, Foxglove's own client):
//   magpie_test_foxglove_fixture [--count N] [--samples K]
// Starts a Server on an ephemeral port of 127.0.0.1 and prints "port <n>" on stdout. Advertises
// one channel, /fixture/header: encoding "cdr", schema std_msgs/msg/Header as "ros2msg" text;
// when it gets its first subscriber, publishes K (default 5) samples serialized by our generated
// type (CDR with its encapsulation header, as a DDS writer sends it):
//   stamp.sec = 1700000000 + i, stamp.nanosec = 500000000 + i, frame_id = "mav<i>/base_link",
//   log time = the stamp in ns.
// Accepts client channels with encoding "json"; prints each client message as
//   client_message <topic> <encoding> <schemaName> <payload>
// Serves GET / (a small page). Exits 0 on stdin EOF or after N (default: unlimited) client
// messages.
#include <unistd.h>

#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "magpie/foxglove/server.hpp"
#include "std_msgs/msg/header.hpp"

namespace {

// std_msgs/msg/Header as ROS 2 writes a message definition (rosbag2's "ros2msg" schemas): the
// type's .msg text, then each nested type after a separator line.
constexpr const char* kHeaderSchema =
    "builtin_interfaces/Time stamp\n"
    "string frame_id\n"
    "\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n";

std::vector<uint8_t> Sample(uint32_t i) {
  std_msgs::msg::Header h;
  h.stamp().sec(static_cast<int32_t>(1'700'000'000 + i));
  h.stamp().nanosec(500'000'000u + i);
  h.frame_id("mav" + std::to_string(i) + "/base_link");
  magpie::msgs::PubSubTypeOf<std_msgs::msg::Header>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&h)());
  if (!type.serialize(&h, &payload)) {
    std::fprintf(stderr, "fixture: cannot serialize sample %u\n", i);
    std::exit(1);
  }
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

struct Done {
  std::mutex mu;
  std::condition_variable cv;
  bool stdin_closed = false;
  uint64_t client_messages = 0;
};

}  // namespace

int main(int argc, char** argv) {
  uint64_t count = 0;  // 0: until stdin closes
  uint32_t samples = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--count") == 0) {
      count = std::strtoull(argv[i + 1], nullptr, 10);
    } else if (std::strcmp(argv[i], "--samples") == 0) {
      samples = static_cast<uint32_t>(std::strtoul(argv[i + 1], nullptr, 10));
    } else {
      std::fprintf(stderr, "usage: magpie_test_foxglove_fixture [--count N] [--samples K]\n");
      return 2;
    }
  }

  magpie::foxglove::ServerOptions options;
  options.host = "127.0.0.1";
  options.port = 0;
  options.name = "magpie fixture";
  options.metadata = {{"purpose", "ws_check"}};
  options.http_files["/"] = {"text/html; charset=utf-8",
                             "<!doctype html><title>magpie fixture</title>\n"};
  std::string error;
  const auto server = magpie::foxglove::Server::Create(options, &error);
  if (server == nullptr) {
    std::fprintf(stderr, "fixture: %s\n", error.c_str());
    return 1;
  }
  const uint32_t channel = server->AddChannel(
      {"/fixture/header", "cdr", "std_msgs/msg/Header", kHeaderSchema, "ros2msg"});

  auto done = std::make_shared<Done>();
  server->SetSubscriptionHandler([&](uint32_t c, bool subscribed) {
    if (c != channel || !subscribed) return;
    for (uint32_t i = 0; i < samples; ++i) {
      const std::vector<uint8_t> data = Sample(i);
      const uint64_t log_time = (1'700'000'000ull + i) * 1'000'000'000ull + 500'000'000ull + i;
      server->Publish(channel, log_time, data.data(), data.size());
    }
    std::printf("published %u\n", samples);
    std::fflush(stdout);
  });
  server->SetClientMessageHandler([&, done](const magpie::foxglove::ClientChannel& c,
                                            const uint8_t* data, size_t size) {
    std::printf("client_message %s %s %s %.*s\n", c.topic.c_str(), c.encoding.c_str(),
                c.schema_name.c_str(), static_cast<int>(size), reinterpret_cast<const char*>(data));
    std::fflush(stdout);
    std::lock_guard<std::mutex> lock(done->mu);
    ++done->client_messages;
    done->cv.notify_all();
  });
  std::printf("port %u\n", static_cast<unsigned>(server->port()));
  std::fflush(stdout);

  // Detached: it may still be blocked in read() when the count ends the program.
  std::thread([done] {
    char buffer[256];
    while (::read(STDIN_FILENO, buffer, sizeof buffer) > 0) {
    }
    std::lock_guard<std::mutex> lock(done->mu);
    done->stdin_closed = true;
    done->cv.notify_all();
  }).detach();
  {
    std::unique_lock<std::mutex> lock(done->mu);
    done->cv.wait(
        lock, [&] { return done->stdin_closed || (count > 0 && done->client_messages >= count); });
  }
  server->SetClientMessageHandler(nullptr);
  server->SetSubscriptionHandler(nullptr);
  return 0;
}
