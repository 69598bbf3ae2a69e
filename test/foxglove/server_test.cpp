// The Foxglove WebSocket server (magpie/foxglove/server.hpp) on an ephemeral port, talked to by a
// websocketpp client and by raw sockets (HTTP, refused handshakes, and a client that stops
// reading). Every wait is on a condition with a timeout; nothing sleeps.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include "magpie/foxglove/server.hpp"

namespace magpie::foxglove {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using WsClient = websocketpp::client<websocketpp::config::asio_client>;
using websocketpp::connection_hdl;

constexpr auto kTimeout = 20s;

std::unique_ptr<Server> StartServer(ServerOptions options = {}) {
  options.host = "127.0.0.1";
  options.port = 0;
  std::string error;
  auto server = Server::Create(options, &error);
  EXPECT_NE(server, nullptr) << error;
  if (server != nullptr) {
    EXPECT_NE(server->port(), 0);
  }
  return server;
}

ChannelInfo Channel(const std::string& topic) {
  return ChannelInfo{topic, "cdr", "std_msgs/msg/Header",
                     "builtin_interfaces/Time stamp\nstring frame_id\n", "ros2msg"};
}

uint64_t Le(const std::string& s, size_t offset, int bytes) {
  uint64_t v = 0;
  for (int k = 0; k < bytes; ++k) {
    v |= static_cast<uint64_t>(static_cast<uint8_t>(s[offset + static_cast<size_t>(k)])) << (8 * k);
  }
  return v;
}

std::string U32Le(uint32_t v) {
  std::string s(4, '\0');
  for (int k = 0; k < 4; ++k) s[static_cast<size_t>(k)] = static_cast<char>(v >> (8 * k));
  return s;
}

struct MessageData {
  uint32_t subscription = 0;
  uint64_t log_time = 0;
  std::string payload;
};

// A websocketpp client on its own io thread; records every frame it receives.
class TestClient {
 public:
  struct Frame {
    bool binary;
    std::string data;
  };

  explicit TestClient(uint16_t port, std::vector<std::string> subprotocols = {kSubprotocol}) {
    ws_.clear_access_channels(websocketpp::log::alevel::all);
    ws_.clear_error_channels(websocketpp::log::elevel::all);
    std::error_code ec;
    ws_.init_asio(&io_, ec);
    ws_.set_open_handler([this](connection_hdl h) {
      std::error_code e;
      const auto con = ws_.get_con_from_hdl(h, e);
      std::lock_guard<std::mutex> lock(mu_);
      state_ = State::kOpen;
      // websocketpp's client does not record the server's choice: read the header.
      if (con) subprotocol_ = con->get_response_header("Sec-WebSocket-Protocol");
      cv_.notify_all();
    });
    ws_.set_fail_handler([this](connection_hdl h) {
      std::error_code e;
      const auto con = ws_.get_con_from_hdl(h, e);
      std::lock_guard<std::mutex> lock(mu_);
      state_ = State::kFailed;
      if (con) http_status_ = con->get_response_code();
      cv_.notify_all();
    });
    ws_.set_close_handler([this](connection_hdl h) {
      std::error_code e;
      const auto con = ws_.get_con_from_hdl(h, e);
      std::lock_guard<std::mutex> lock(mu_);
      state_ = State::kClosed;
      if (con) close_code_ = con->get_remote_close_code();
      cv_.notify_all();
    });
    ws_.set_message_handler([this](connection_hdl, WsClient::message_ptr m) {
      std::lock_guard<std::mutex> lock(mu_);
      const bool binary = m->get_opcode() == websocketpp::frame::opcode::binary;
      frames_.push_back(Frame{binary, m->get_payload()});
      if (binary && !frames_.back().data.empty() && frames_.back().data[0] == kOpMessageData) {
        ++message_data_;
      }
      cv_.notify_all();
    });
    const auto con = ws_.get_connection("ws://127.0.0.1:" + std::to_string(port) + "/", ec);
    EXPECT_FALSE(ec) << ec.message();
    for (const auto& p : subprotocols) con->add_subprotocol(p, ec);
    hdl_ = con->get_handle();
    ws_.connect(con);
    thread_ = std::thread([this] { io_.run(); });
  }

  ~TestClient() {
    Close();
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, kTimeout, [&] { return state_ != State::kOpen; });
    }
    io_.stop();
    thread_.join();
  }

  bool WaitOpen() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, kTimeout, [&] { return state_ != State::kConnecting; });
    return state_ == State::kOpen;
  }
  bool WaitFailed(int* http_status) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, kTimeout, [&] { return state_ != State::kConnecting; });
    *http_status = http_status_;
    return state_ == State::kFailed;
  }
  bool WaitClosed(int* close_code) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, kTimeout, [&] { return state_ == State::kClosed; });
    *close_code = close_code_;
    return state_ == State::kClosed;
  }
  std::string subprotocol() {
    std::lock_guard<std::mutex> lock(mu_);
    return subprotocol_;
  }

  void Send(std::string data, bool binary = false) {
    asio::post(io_, [this, data = std::move(data), binary] {
      std::error_code ec;
      ws_.send(hdl_, data,
               binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text, ec);
    });
  }
  void SendJson(const json& j) { Send(j.dump()); }
  void Close() {
    asio::post(io_, [this] {
      std::error_code ec;
      ws_.close(hdl_, websocketpp::close::status::normal, "bye", ec);
    });
  }

  // The n-th (from 0) text message whose "op" is `op`; null after the timeout.
  json WaitJson(const std::string& op, size_t n = 0) {
    json found;
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, kTimeout, [&] {
      size_t seen = 0;
      for (const auto& f : frames_) {
        if (f.binary) continue;
        json j = json::parse(f.data, nullptr, false);
        if (j.is_object() && j.value("op", "") == op && seen++ == n) {
          found = std::move(j);
          return true;
        }
      }
      return false;
    });
    return found;
  }
  size_t CountJson(const std::string& op) {
    std::lock_guard<std::mutex> lock(mu_);
    size_t n = 0;
    for (const auto& f : frames_) {
      if (!f.binary && json::parse(f.data, nullptr, false).value("op", "") == op) ++n;
    }
    return n;
  }
  bool WaitMessageData(size_t count) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, kTimeout, [&] { return message_data_ >= count; });
  }
  std::vector<MessageData> Messages() {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<MessageData> out;
    for (const auto& f : frames_) {
      if (!f.binary || f.data.size() < 13 || f.data[0] != kOpMessageData) continue;
      out.push_back(MessageData{static_cast<uint32_t>(Le(f.data, 1, 4)), Le(f.data, 5, 8),
                                f.data.substr(13)});
    }
    return out;
  }
  std::vector<Frame> Frames() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  bool WaitFrames(size_t count) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, kTimeout, [&] { return frames_.size() >= count; });
  }

 private:
  enum class State { kConnecting, kOpen, kFailed, kClosed };
  asio::io_context io_;
  WsClient ws_;
  connection_hdl hdl_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  State state_ = State::kConnecting;
  std::string subprotocol_;
  int http_status_ = 0;
  int close_code_ = 0;
  std::vector<Frame> frames_;
  size_t message_data_ = 0;
};

// What the server's handlers saw (they run on its io thread).
class Recorder {
 public:
  void Subscription(uint32_t channel, bool subscribed) {
    std::lock_guard<std::mutex> lock(mu_);
    subscriptions_.emplace_back(channel, subscribed);
    cv_.notify_all();
  }
  void ClientMessage(const ClientChannel& channel, const uint8_t* data, size_t size) {
    std::lock_guard<std::mutex> lock(mu_);
    client_messages_.emplace_back(channel, std::string(reinterpret_cast<const char*>(data), size));
    cv_.notify_all();
  }
  bool WaitSubscription(uint32_t channel, bool subscribed) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, kTimeout, [&] {
      return std::find(subscriptions_.begin(), subscriptions_.end(),
                       std::make_pair(channel, subscribed)) != subscriptions_.end();
    });
  }
  std::vector<std::pair<uint32_t, bool>> subscriptions() {
    std::lock_guard<std::mutex> lock(mu_);
    return subscriptions_;
  }
  bool WaitClientMessages(size_t n) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, kTimeout, [&] { return client_messages_.size() >= n; });
  }
  std::vector<std::pair<ClientChannel, std::string>> client_messages() {
    std::lock_guard<std::mutex> lock(mu_);
    return client_messages_;
  }
  void Attach(Server* server) {
    server->SetSubscriptionHandler([this](uint32_t c, bool s) { Subscription(c, s); });
    server->SetClientMessageHandler(
        [this](const ClientChannel& c, const uint8_t* d, size_t n) { ClientMessage(c, d, n); });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::pair<uint32_t, bool>> subscriptions_;
  std::vector<std::pair<ClientChannel, std::string>> client_messages_;
};

// ---- Raw sockets -----------------------------------------------------------------------------

class RawSocket {
 public:
  // receive_buffer > 0: SO_RCVBUF before connecting (a small TCP window: a slow reader).
  explicit RawSocket(uint16_t port, int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0) {
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    }
    timeval tv{static_cast<time_t>(kTimeout.count()), 0};  // a broken server fails, not hangs
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ::setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~RawSocket() { ::close(fd_); }
  bool connected() const { return connected_; }

  bool Write(const std::string& data) {
    size_t done = 0;
    while (done < data.size()) {
      const ssize_t n = ::send(fd_, data.data() + done, data.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }
  // Reads more into the buffer; false on EOF, error or timeout.
  bool Fill() {
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return false;
    buffer_.append(chunk, static_cast<size_t>(n));
    return true;
  }
  std::string ReadToEnd() {
    while (Fill()) {
    }
    return std::move(buffer_);
  }
  // An HTTP response head (up to the blank line).
  bool ReadHead(std::string* head) {
    size_t end;
    while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill()) return false;
    }
    *head = buffer_.substr(0, end + 4);
    buffer_.erase(0, end + 4);
    return true;
  }
  // One unfragmented, unmasked websocket frame from the server.
  bool ReadFrame(uint8_t* opcode, std::string* payload) {
    if (!Need(2)) return false;
    *opcode = static_cast<uint8_t>(buffer_[0]) & 0x0f;
    uint64_t length = static_cast<uint8_t>(buffer_[1]) & 0x7f;
    size_t header = 2;
    if (length == 126 || length == 127) {
      const size_t bytes = length == 126 ? 2 : 8;
      if (!Need(2 + bytes)) return false;
      length = 0;
      for (size_t k = 0; k < bytes; ++k) {
        length = length << 8 | static_cast<uint8_t>(buffer_[2 + k]);
      }
      header += bytes;
    }
    if (!Need(header + length)) return false;
    *payload = buffer_.substr(header, length);
    buffer_.erase(0, header + length);
    return true;
  }
  // A masked client frame (text: opcode 1, binary: 2).
  bool WriteFrame(uint8_t opcode, const std::string& payload) {
    std::string f;
    f.push_back(static_cast<char>(0x80 | opcode));
    if (payload.size() < 126) {
      f.push_back(static_cast<char>(0x80 | payload.size()));
    } else {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>(payload.size() >> 8));
      f.push_back(static_cast<char>(payload.size() & 0xff));
    }
    const char mask[4] = {0x12, 0x34, 0x56, 0x78};
    f.append(mask, 4);
    for (size_t i = 0; i < payload.size(); ++i) f.push_back(payload[i] ^ mask[i % 4]);
    return Write(f);
  }

 private:
  bool Need(size_t n) {
    while (buffer_.size() < n) {
      if (!Fill()) return false;
    }
    return true;
  }
  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
};

std::string UpgradeRequest(uint16_t port, const std::string& protocol_header) {
  return "GET / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
         "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
         "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
         protocol_header + "\r\n";
}

std::string Http(uint16_t port, const std::string& method, const std::string& path) {
  RawSocket s(port);
  EXPECT_TRUE(s.connected());
  s.Write(method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n");
  return s.ReadToEnd();
}

// ---- Tests -----------------------------------------------------------------------------------

TEST(FoxgloveServer, ConnectingClientGetsServerInfoThenTheChannels) {
  ServerOptions options;
  options.name = "magpie test";
  options.metadata = {{"fleet", "mav1,mav2"}};
  options.time_capability = true;
  const auto server = StartServer(options);
  const uint32_t id = server->AddChannel(Channel("rt/mav1/header"));
  EXPECT_EQ(id, 1u);

  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  EXPECT_EQ(client.subprotocol(), "foxglove.websocket.v1");
  ASSERT_TRUE(client.WaitFrames(2));
  const auto frames = client.Frames();
  ASSERT_FALSE(frames[0].binary);
  const json info = json::parse(frames[0].data);
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "magpie test");
  EXPECT_EQ(info["capabilities"], json::array({"clientPublish", "time"}));
  EXPECT_EQ(info["supportedEncodings"], json::array({"json"}));
  EXPECT_EQ(info["metadata"], json({{"fleet", "mav1,mav2"}}));
  EXPECT_TRUE(info["sessionId"].is_string());
  const json advertise = json::parse(frames[1].data);
  EXPECT_EQ(advertise["op"], "advertise");
  ASSERT_EQ(advertise["channels"].size(), 1u);
  const json& c = advertise["channels"][0];
  EXPECT_EQ(c["id"], id);
  EXPECT_EQ(c["topic"], "rt/mav1/header");
  EXPECT_EQ(c["encoding"], "cdr");
  EXPECT_EQ(c["schemaName"], "std_msgs/msg/Header");
  EXPECT_EQ(c["schema"], "builtin_interfaces/Time stamp\nstring frame_id\n");
  EXPECT_EQ(c["schemaEncoding"], "ros2msg");
  EXPECT_EQ(server->stats().clients, 1u);
}

TEST(FoxgloveServer, ChannelsAddedAndRemovedWhileConnectedAreAdvertised) {
  ServerOptions options;
  options.client_publish_encodings = {};
  const auto server = StartServer(options);
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  const json info = client.WaitJson("serverInfo");
  EXPECT_EQ(info["capabilities"], json::array());  // no clientPublish, no time
  EXPECT_FALSE(info.contains("supportedEncodings"));
  EXPECT_EQ(client.WaitJson("advertise")["channels"], json::array());  // always one advertise

  const uint32_t a = server->AddChannel(Channel("/a"));
  const uint32_t b = server->AddChannel(Channel("/b"));
  EXPECT_EQ(b, a + 1);
  EXPECT_EQ(client.WaitJson("advertise", 1)["channels"][0]["topic"], "/a");
  EXPECT_EQ(client.WaitJson("advertise", 2)["channels"][0]["id"], b);
  server->RemoveChannel(a);
  server->RemoveChannel(12345);  // unknown: ignored
  EXPECT_EQ(client.WaitJson("unadvertise")["channelIds"], json::array({a}));
  EXPECT_EQ(server->AddChannel(Channel("/a")), b + 1);  // ids are never reused
}

TEST(FoxgloveServer, SubscribersReceiveMessageDataUntilTheyUnsubscribe) {
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer();
  recorder.Attach(server.get());
  const uint32_t c1 = server->AddChannel(Channel("/one"));
  const uint32_t c2 = server->AddChannel(Channel("/two"));
  EXPECT_FALSE(server->HasSubscribers(c1));
  server->Publish(c1, 1, reinterpret_cast<const uint8_t*>("x"), 1);  // nobody: nothing

  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  client.SendJson(
      {{"op", "subscribe"},
       {"subscriptions", {{{"id", 0}, {"channelId", c1}}, {{"id", 5}, {"channelId", c2}}}}});
  ASSERT_TRUE(recorder.WaitSubscription(c1, true));
  ASSERT_TRUE(recorder.WaitSubscription(c2, true));
  EXPECT_TRUE(server->HasSubscribers(c1));
  EXPECT_TRUE(server->HasSubscribers(c2));
  EXPECT_FALSE(server->HasSubscribers(c2 + 1));
  EXPECT_FALSE(server->HasSubscribers(0xffffffffu));

  const std::vector<std::string> payloads = {std::string("\x00\x01\x00\x00\x2a", 5), "", "abc"};
  for (size_t i = 0; i < payloads.size(); ++i) {
    server->Publish(c1, 1000 + i, reinterpret_cast<const uint8_t*>(payloads[i].data()),
                    payloads[i].size());
  }
  server->Publish(c2, 1'700'000'000'000'000'000ull, reinterpret_cast<const uint8_t*>("two"), 3);
  ASSERT_TRUE(client.WaitMessageData(4));
  auto messages = client.Messages();
  ASSERT_EQ(messages.size(), 4u);
  for (size_t i = 0; i < payloads.size(); ++i) {
    EXPECT_EQ(messages[i].subscription, 0u);
    EXPECT_EQ(messages[i].log_time, 1000 + i);
    EXPECT_EQ(messages[i].payload, payloads[i]);
  }
  EXPECT_EQ(messages[3].subscription, 5u);
  EXPECT_EQ(messages[3].log_time, 1'700'000'000'000'000'000ull);
  EXPECT_EQ(messages[3].payload, "two");
  EXPECT_EQ(server->stats().subscriptions, 2u);

  client.SendJson({{"op", "unsubscribe"}, {"subscriptionIds", {0}}});
  ASSERT_TRUE(recorder.WaitSubscription(c1, false));
  EXPECT_FALSE(server->HasSubscribers(c1));
  server->Publish(c1, 1, reinterpret_cast<const uint8_t*>("late"), 4);
  server->Publish(c2, 2, reinterpret_cast<const uint8_t*>("sync"), 4);
  ASSERT_TRUE(client.WaitMessageData(5));
  messages = client.Messages();
  ASSERT_EQ(messages.size(), 5u);  // "late" was never sent: "sync" is the only new one
  EXPECT_EQ(messages[4].payload, "sync");
  EXPECT_EQ(server->stats().subscriptions, 1u);
  EXPECT_GE(server->stats().messages_sent, 2u + 5u);  // serverInfo, advertise, 5 data

  client.Close();
  ASSERT_TRUE(recorder.WaitSubscription(c2, false));  // the last subscriber left
  EXPECT_FALSE(server->HasSubscribers(c2));
  EXPECT_EQ(server->stats().clients, 0u);
  EXPECT_EQ(server->stats().dropped, 0u);
  EXPECT_EQ(recorder.subscriptions().size(), 4u);
}

TEST(FoxgloveServer, RemovedChannelEndsItsSubscriptions) {
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer();
  recorder.Attach(server.get());
  const uint32_t c = server->AddChannel(Channel("/gone"));
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  client.SendJson({{"op", "subscribe"}, {"subscriptions", {{{"id", 3}, {"channelId", c}}}}});
  ASSERT_TRUE(recorder.WaitSubscription(c, true));
  server->RemoveChannel(c);
  EXPECT_FALSE(server->HasSubscribers(c));
  EXPECT_EQ(server->stats().subscriptions, 0u);
  EXPECT_EQ(client.WaitJson("unadvertise")["channelIds"], json::array({c}));
  // Its subscription id is free again; the channel is not.
  client.SendJson({{"op", "unsubscribe"}, {"subscriptionIds", {3}}});
  EXPECT_NE(client.WaitJson("status")["message"].get<std::string>().find(
                "subscription id 3 is not active"),
            std::string::npos);
}

TEST(FoxgloveServer, TimeFramesOnlyWithTheTimeCapability) {
  for (const bool capability : {true, false}) {
    ServerOptions options;
    options.time_capability = capability;
    Recorder recorder;  // outlives the server: its handlers run until the server is gone
    const auto server = StartServer(options);
    recorder.Attach(server.get());
    const uint32_t c = server->AddChannel(Channel("/sync"));
    TestClient client(server->port());
    ASSERT_TRUE(client.WaitOpen());
    client.SendJson({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", c}}}}});
    ASSERT_TRUE(recorder.WaitSubscription(c, true));
    server->BroadcastTime(1'234'567'890'123ull);
    server->Publish(c, 7, reinterpret_cast<const uint8_t*>("after"), 5);  // same lane: after it
    ASSERT_TRUE(client.WaitMessageData(1));
    std::vector<std::string> time_frames;
    for (const auto& f : client.Frames()) {
      if (f.binary && f.data[0] == kOpTime) time_frames.push_back(f.data);
    }
    if (capability) {
      ASSERT_EQ(time_frames.size(), 1u);
      ASSERT_EQ(time_frames[0].size(), 9u);
      EXPECT_EQ(Le(time_frames[0], 1, 8), 1'234'567'890'123ull);
    } else {
      EXPECT_TRUE(time_frames.empty());
    }
  }
}

TEST(FoxgloveServer, ClientPublishReachesTheHandler) {
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer();
  recorder.Attach(server.get());
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  client.SendJson(
      {{"op", "advertise"},
       {"channels",
        {{{"id", 1}, {"topic", "/cmd"}, {"encoding", "json"}, {"schemaName", "magpie.Command"}}}}});
  client.Send(std::string("\x01", 1) + U32Le(1) + R"({"go":true})", /*binary=*/true);
  ASSERT_TRUE(recorder.WaitClientMessages(1));
  auto received = recorder.client_messages();
  EXPECT_EQ(received[0].first.id, 1u);
  EXPECT_EQ(received[0].first.topic, "/cmd");
  EXPECT_EQ(received[0].first.encoding, "json");
  EXPECT_EQ(received[0].first.schema_name, "magpie.Command");
  EXPECT_EQ(received[0].second, R"({"go":true})");
  EXPECT_EQ(server->stats().client_messages, 1u);

  client.SendJson({{"op", "unadvertise"}, {"channelIds", {1}}});
  client.Send(std::string("\x01", 1) + U32Le(1) + "{}", /*binary=*/true);
  EXPECT_NE(client.WaitJson("status")["message"].get<std::string>().find(
                "channel 1 is not advertised by this client"),
            std::string::npos);
  EXPECT_EQ(recorder.client_messages().size(), 1u);
  EXPECT_EQ(server->stats().client_messages, 1u);
  EXPECT_EQ(server->stats().rejected_client_messages, 1u);
}

TEST(FoxgloveServer, MalformedClientMessagesGetAStatusErrorAndAreCounted) {
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer();
  recorder.Attach(server.get());
  const uint32_t c = server->AddChannel(Channel("/c"));
  const uint32_t d = server->AddChannel(Channel("/d"));
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  client.SendJson({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", c}}}}});
  ASSERT_TRUE(recorder.WaitSubscription(c, true));

  struct Bad {
    std::string data;
    bool binary;
    std::string expected;
  };
  const std::vector<Bad> bad = {
      {"this is not json", false, "message is not valid JSON"},
      {R"({"op":"subscribe","subscriptions":[{"id":2}]})", false,
       "subscribe: field \"subscriptions[0].channelId\" is missing"},
      {R"({"op":"subscribe","subscriptions":[{"id":2,"channelId":99}]})", false,
       "subscribe: channel 99 is not advertised"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + std::to_string(d) + "}]}",
       false, "subscribe: subscription id 1 is already in use"},
      {R"({"op":"subscribe","subscriptions":[{"id":2,"channelId":)" + std::to_string(c) + "}]}",
       false,
       "subscribe: channel " + std::to_string(c) + " is already subscribed (subscription 1)"},
      {R"({"op":"unsubscribe","subscriptionIds":[42]})", false,
       "unsubscribe: subscription id 42 is not active"},
      {R"({"op":"advertise","channels":[{"id":1,"topic":"/x","encoding":"cdr","schemaName":"X"}]})",
       false, "advertise: field \"channels[0].encoding\" must be one of \"json\", got \"cdr\""},
      {R"({"op":"unadvertise","channelIds":[8]})", false,
       "unadvertise: client channel 8 is not advertised"},
      {R"({"op":"fetchAsset","uri":"package://x","requestId":1})", false,
       "op \"fetchAsset\" is not supported"},
      {std::string("\x02\x00\x00\x00\x00", 5), true,
       "0x02 (Service Call Request) is not supported"},
      {std::string("\x01\x09\x00\x00\x00zz", 7), true,
       "Client Message Data: channel 9 is not advertised by this client"},
      {std::string("\x01\x09", 2), true, "2 bytes, expected at least 5"},
      {"", true, "empty binary message"},
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    client.Send(bad[i].data, bad[i].binary);
    const json status = client.WaitJson("status", i);
    ASSERT_FALSE(status.is_null()) << "no status for: " << bad[i].data;
    EXPECT_EQ(status["level"], 2);
    EXPECT_NE(status["message"].get<std::string>().find(bad[i].expected), std::string::npos)
        << status["message"] << "\n  expected: " << bad[i].expected;
  }
  EXPECT_EQ(server->stats().rejected_client_messages, bad.size());
  EXPECT_EQ(server->stats().subscriptions, 1u);  // nothing half-done

  // The connection and the server carry on.
  client.SendJson({{"op", "subscribe"}, {"subscriptions", {{{"id", 2}, {"channelId", d}}}}});
  ASSERT_TRUE(recorder.WaitSubscription(d, true));
  server->Publish(d, 1, reinterpret_cast<const uint8_t*>("ok"), 2);
  ASSERT_TRUE(client.WaitMessageData(1));
  EXPECT_EQ(client.Messages()[0].subscription, 2u);
  TestClient second(server->port());
  EXPECT_TRUE(second.WaitOpen());
}

TEST(FoxgloveServer, ClientAdvertiseIsRefusedWithoutClientPublish) {
  ServerOptions options;
  options.client_publish_encodings = {};
  const auto server = StartServer(options);
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  client.SendJson(
      {{"op", "advertise"},
       {"channels", {{{"id", 1}, {"topic", "/x"}, {"encoding", "json"}, {"schemaName", "X"}}}}});
  EXPECT_NE(client.WaitJson("status")["message"].get<std::string>().find("no clientPublish"),
            std::string::npos);
}

TEST(FoxgloveServer, HandshakeWithoutTheSubprotocolIsRefusedWithHttp400) {
  const auto server = StartServer();
  for (const auto& [header, offered] : std::vector<std::pair<std::string, std::string>>{
           {"", "offered: none"},
           {"Sec-WebSocket-Protocol: chat, superchat\r\n", "offered: \"chat\", \"superchat\""}}) {
    RawSocket s(server->port());
    ASSERT_TRUE(s.connected());
    ASSERT_TRUE(s.Write(UpgradeRequest(server->port(), header)));
    const std::string response = s.ReadToEnd();
    EXPECT_EQ(response.rfind("HTTP/1.1 400", 0), 0u) << response;
    EXPECT_NE(response.find("subprotocol \"foxglove.websocket.v1\" only"), std::string::npos)
        << response;
    EXPECT_NE(response.find(offered), std::string::npos) << response;
  }
  // Offered among others: selected.
  RawSocket s(server->port());
  ASSERT_TRUE(s.Write(
      UpgradeRequest(server->port(), "Sec-WebSocket-Protocol: chat, foxglove.websocket.v1\r\n")));
  std::string head;
  ASSERT_TRUE(s.ReadHead(&head));
  EXPECT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"), std::string::npos)
      << head;
  uint8_t opcode = 0;
  std::string first;
  ASSERT_TRUE(s.ReadFrame(&opcode, &first));  // queued when the server opened the connection
  EXPECT_EQ(json::parse(first)["op"], "serverInfo");
  // A websocketpp client offering another protocol fails with 400.
  TestClient other(server->port(), {"chat"});
  int status = 0;
  EXPECT_TRUE(other.WaitFailed(&status));
  EXPECT_EQ(status, 400);
  EXPECT_EQ(server->stats().clients, 1u);  // only the raw one
}

TEST(FoxgloveServer, ServesHttpFilesOnTheWebsocketPort) {
  ServerOptions options;
  options.http_files["/"] = HttpFile{"text/html; charset=utf-8", "<html>magpie</html>"};
  options.http_files["/app.js"] = HttpFile{"text/javascript", "console.log(1);"};
  const auto server = StartServer(options);

  std::string r = Http(server->port(), "GET", "/");
  EXPECT_EQ(r.rfind("HTTP/1.1 200", 0), 0u) << r;
  EXPECT_NE(r.find("Content-Type: text/html; charset=utf-8\r\n"), std::string::npos) << r;
  EXPECT_NE(r.find("Content-Length: 19\r\n"), std::string::npos) << r;
  EXPECT_EQ(r.substr(r.find("\r\n\r\n") + 4), "<html>magpie</html>");

  r = Http(server->port(), "GET", "/app.js?v=3");
  EXPECT_EQ(r.rfind("HTTP/1.1 200", 0), 0u) << r;
  EXPECT_NE(r.find("Content-Type: text/javascript\r\n"), std::string::npos) << r;
  EXPECT_EQ(r.substr(r.find("\r\n\r\n") + 4), "console.log(1);");

  r = Http(server->port(), "GET", "/missing.html");
  EXPECT_EQ(r.rfind("HTTP/1.1 404", 0), 0u) << r;
  EXPECT_NE(r.find("not found: /missing.html"), std::string::npos) << r;

  r = Http(server->port(), "POST", "/");
  EXPECT_EQ(r.rfind("HTTP/1.1 405", 0), 0u) << r;
  EXPECT_NE(r.find("Allow: GET\r\n"), std::string::npos) << r;

  TestClient client(server->port());  // and the websocket on the same port
  EXPECT_TRUE(client.WaitOpen());
}

// A client that stops reading (a tiny TCP window) costs only its own queue: the publisher is
// never held up, a reading client on the same channel gets every message, and the slow one,
// when it reads again, gets the newest frames in order; every frame it missed was counted.
TEST(FoxgloveServer, ASlowClientNeverSlowsThePublisherAndKeepsTheNewest) {
  constexpr uint32_t kMessages = 1000;
  constexpr size_t kPayload = 64 * 1024;
  ServerOptions options;
  options.client_queue_messages = 16;
  options.client_queue_bytes = 1 << 20;
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer(options);
  recorder.Attach(server.get());
  const uint32_t c = server->AddChannel(Channel("/images"));

  TestClient fast(server->port());
  ASSERT_TRUE(fast.WaitOpen());
  fast.SendJson({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", c}}}}});
  ASSERT_TRUE(recorder.WaitSubscription(c, true));

  RawSocket slow(server->port(), /*receive_buffer=*/4096);
  ASSERT_TRUE(slow.connected());
  ASSERT_TRUE(slow.Write(UpgradeRequest(
      server->port(), "Sec-WebSocket-Protocol: " + std::string(kSubprotocol) + "\r\n")));
  std::string head;
  ASSERT_TRUE(slow.ReadHead(&head));
  ASSERT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << head;
  ASSERT_TRUE(slow.WriteFrame(
      1, R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":)" + std::to_string(c) + "}]}"));
  // Messages are handled in order: once this one's status is back, the subscription is in.
  ASSERT_TRUE(slow.WriteFrame(1, R"({"op":"sync"})"));
  for (;;) {
    uint8_t opcode = 0;
    std::string payload;
    ASSERT_TRUE(slow.ReadFrame(&opcode, &payload));
    if (opcode == 1 && json::parse(payload).value("op", "") == "status") break;
  }
  ASSERT_EQ(server->stats().subscriptions, 2u);

  std::string payload(kPayload, '\0');
  std::chrono::steady_clock::duration in_publish{};
  for (uint32_t i = 0; i < kMessages; ++i) {
    std::memcpy(payload.data(), &i, sizeof i);
    const auto start = std::chrono::steady_clock::now();
    server->Publish(c, i, reinterpret_cast<const uint8_t*>(payload.data()), payload.size());
    in_publish += std::chrono::steady_clock::now() - start;
    ASSERT_TRUE(fast.WaitMessageData(i + 1)) << i;  // paced by the reading client
  }
  // Generous: Publish only copies into queues (64 MiB in all here).
  EXPECT_LT(in_publish, 5s);

  const auto fast_messages = fast.Messages();
  ASSERT_EQ(fast_messages.size(), kMessages);
  for (uint32_t i = 0; i < kMessages; ++i) {
    ASSERT_EQ(fast_messages[i].log_time, i);
    ASSERT_EQ(fast_messages[i].payload.size(), kPayload);
    ASSERT_EQ(std::memcmp(fast_messages[i].payload.data(), &i, sizeof i), 0);
  }
  const ServerStats stats = server->stats();
  EXPECT_GE(stats.dropped, kMessages / 4) << "socket buffers absorbed more than 48 MiB?";
  EXPECT_EQ(stats.dropped_by_channel.at(c), stats.dropped);

  // The slow client reads again: the newest frames, in order, up to the last one.
  std::vector<uint32_t> seen;
  while (seen.empty() || seen.back() != kMessages - 1) {
    uint8_t opcode = 0;
    std::string frame;
    ASSERT_TRUE(slow.ReadFrame(&opcode, &frame)) << "after " << seen.size() << " frames";
    if (opcode != 2) continue;
    ASSERT_EQ(frame.size(), 13 + kPayload);
    ASSERT_EQ(Le(frame, 1, 4), 7u);
    seen.push_back(static_cast<uint32_t>(Le(frame, 13, 4)));
  }
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end());
  EXPECT_EQ(seen.size() + stats.dropped, kMessages);  // each frame either arrived or was counted
}

// Publishers on several threads, channels added and removed meanwhile, a client subscribed to
// the stable channels: it gets every message of theirs, in each publisher's order.
TEST(FoxgloveServer, ConcurrentPublishersAndChannelChanges) {
  constexpr int kThreads = 3;
  constexpr uint32_t kPerThread = 3000;
  ServerOptions options;
  options.client_queue_messages = kThreads * kPerThread;
  Recorder recorder;  // outlives the server: its handlers run until the server is gone
  const auto server = StartServer(options);
  recorder.Attach(server.get());
  std::vector<uint32_t> channels;
  for (int t = 0; t < kThreads; ++t) {
    channels.push_back(server->AddChannel(Channel("/t" + std::to_string(t))));
  }
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  json subscriptions = json::array();
  for (int t = 0; t < kThreads; ++t) {
    subscriptions.push_back({{"id", t}, {"channelId", channels[static_cast<size_t>(t)]}});
  }
  client.SendJson({{"op", "subscribe"}, {"subscriptions", subscriptions}});
  for (const uint32_t c : channels) ASSERT_TRUE(recorder.WaitSubscription(c, true));

  std::thread churn([&] {  // each one an advertise and an unadvertise to the client
    for (int i = 0; i < 300; ++i) {
      const uint32_t id = server->AddChannel(Channel("/churn"));
      server->Publish(id, 0, nullptr, 0);
      server->RemoveChannel(id);
    }
  });
  std::vector<std::thread> publishers;
  for (int t = 0; t < kThreads; ++t) {
    publishers.emplace_back([&, t] {
      for (uint32_t i = 0; i < kPerThread; ++i) {
        server->Publish(channels[static_cast<size_t>(t)], i, reinterpret_cast<const uint8_t*>(&i),
                        sizeof i);
      }
    });
  }
  for (auto& p : publishers) p.join();
  churn.join();
  ASSERT_TRUE(client.WaitMessageData(kThreads * kPerThread));
  ASSERT_FALSE(client.WaitJson("unadvertise", 299).is_null());
  std::map<uint32_t, uint64_t> next;
  for (const auto& m : client.Messages()) {
    ASSERT_EQ(m.log_time, next[m.subscription]++) << "subscription " << m.subscription;
  }
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(next[static_cast<uint32_t>(t)], kPerThread);
  EXPECT_EQ(server->stats().dropped, 0u);
}

TEST(FoxgloveServer, APortInUseIsReported) {
  const auto first = StartServer();
  ServerOptions options;
  options.host = "127.0.0.1";
  options.port = first->port();
  std::string error;
  EXPECT_EQ(Server::Create(options, &error), nullptr);
  EXPECT_EQ(error, "cannot listen on 127.0.0.1:" + std::to_string(first->port()) + ": port " +
                       std::to_string(first->port()) + " in use");
  options.host = "not an address";
  EXPECT_EQ(Server::Create(options, &error), nullptr);
  EXPECT_EQ(error.rfind("cannot listen on not an address:" + std::to_string(first->port()) +
                            ": cannot resolve the host",
                        0),
            0u)
      << error;
}

TEST(FoxgloveServer, StoppingClosesClientsAsGoingAway) {
  auto server = StartServer();
  TestClient client(server->port());
  ASSERT_TRUE(client.WaitOpen());
  ASSERT_FALSE(client.WaitJson("advertise").is_null());
  server.reset();
  int code = 0;
  ASSERT_TRUE(client.WaitClosed(&code));
  EXPECT_EQ(code, 1001);
}

}  // namespace
}  // namespace magpie::foxglove
