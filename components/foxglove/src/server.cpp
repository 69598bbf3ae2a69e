// The transport adapter: websocketpp (0.8.2, header-only) on standalone Asio, one io thread.
//
// Threads: Publish / AddChannel / RemoveChannel / BroadcastTime run on any thread and touch only
// the channel table (mu_), the clients' ClientQueues (each its own mutex) and asio::post. Every
// websocketpp call runs on the io thread.
//
// One write outstanding per client: websocketpp keeps an unbounded send queue of its own, so
// frames stay in our bounded ClientQueue until the previous write completed. websocketpp has no
// "write done" callback; it does release a prepared message right after its write completed
// (connection::handle_write_frame clears m_current_msgs). So each frame goes out as a message we
// prepared ourselves (frame header built with websocketpp::frame, as hybi13 does for a server:
// unmasked, uncompressed) owned by a shared_ptr whose deleter counts the client's frames in
// flight down and, at zero, posts the next Pump. A pump hands over a batch of frames (at most
// kBatchBytes) that websocketpp writes in one gathered write.
#include "magpie/foxglove/server.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <shared_mutex>
#include <system_error>
#include <thread>
#include <utility>

#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "magpie/foxglove/client_queue.hpp"

namespace magpie::foxglove {
namespace {

using WsConfig = websocketpp::config::asio;
using WsServer = websocketpp::server<WsConfig>;
using WsMessage = WsConfig::message_type;
using websocketpp::connection_hdl;

constexpr uint32_t kTimeChannel = 0;            // queue channel of Time frames (channel ids from 1)
constexpr size_t kBatchBytes = 256u << 10;      // frames handed to one gathered write
constexpr size_t kMinControlBytes = 64u << 20;  // control lane limits: at least these
constexpr size_t kMinControlMessages = 1024;
constexpr long kCloseHandshakeTimeoutMs = 1000;
constexpr auto kShutdownDeadline = std::chrono::milliseconds(1500);

using ClientMessageHandler = std::function<void(const ClientChannel&, const uint8_t*, size_t)>;
using SubscriptionHandler = std::function<void(uint32_t, bool)>;

// Subscriber count per channel id, readable without a lock: blocks of atomics allocated on
// first use and kept until destruction. Writers hold Server::Impl::mu_ exclusively.
class SubscriberCounts {
 public:
  static constexpr uint32_t kBlockSize = 1024;
  static constexpr uint32_t kBlocks = 1024;
  static constexpr uint32_t kMaxId = kBlockSize * kBlocks - 1;

  SubscriberCounts() {
    for (auto& b : blocks_) b.store(nullptr, std::memory_order_relaxed);
  }
  ~SubscriberCounts() {
    for (auto& b : blocks_) delete[] b.load(std::memory_order_relaxed);
  }
  SubscriberCounts(const SubscriberCounts&) = delete;
  SubscriberCounts& operator=(const SubscriberCounts&) = delete;

  uint32_t Get(uint32_t id) const {
    if (id > kMaxId) return 0;
    const std::atomic<uint32_t>* b = blocks_[id / kBlockSize].load(std::memory_order_acquire);
    return b == nullptr ? 0 : b[id % kBlockSize].load(std::memory_order_relaxed);
  }
  void Set(uint32_t id, uint32_t n) {
    if (id > kMaxId) return;
    std::atomic<std::atomic<uint32_t>*>& slot = blocks_[id / kBlockSize];
    std::atomic<uint32_t>* b = slot.load(std::memory_order_relaxed);
    if (b == nullptr) {
      b = new std::atomic<uint32_t>[kBlockSize];
      for (uint32_t k = 0; k < kBlockSize; ++k) b[k].store(0, std::memory_order_relaxed);
      slot.store(b, std::memory_order_release);
    }
    b[id % kBlockSize].store(n, std::memory_order_relaxed);
  }

 private:
  std::array<std::atomic<std::atomic<uint32_t>*>, kBlocks> blocks_;
};

std::string ListenError(const std::string& host, uint16_t port, const std::error_code& ec) {
  std::string where = "cannot listen on " + host + ":" + std::to_string(port) + ": ";
  // asio's own "asio.system" category does not map to std::errc: compare with asio's codes.
  if (ec == asio::error::address_in_use) return where + "port " + std::to_string(port) + " in use";
  return where + ec.message();
}

}  // namespace

// One websocket connection.
struct ClientState {
  ClientState(connection_hdl h, size_t bytes, size_t messages)
      : hdl(std::move(h)),
        queue(bytes, messages, std::max(bytes, kMinControlBytes),
              std::max(messages, kMinControlMessages)) {}

  const connection_hdl hdl;
  ClientQueue queue;
  std::atomic<bool> wake_posted{false};  // a Pump is posted and has not started yet
  std::atomic<int> in_flight{0};         // frames handed to websocketpp, not yet released
  // io thread only:
  std::unique_ptr<asio::steady_timer> coalesce;  // the posted Pump waits for more frames
  bool open = true;
  std::map<uint32_t, ClientChannel> channels;  // advertised by the client
  // under Server::Impl::mu_:
  std::map<uint32_t, uint32_t> subscriptions;  // subscription id -> channel id
};

class Server::Impl {
 public:
  explicit Impl(const ServerOptions& options) : options_(options) {
    std::vector<std::string> capabilities;
    if (!options_.client_publish_encodings.empty()) capabilities.push_back("clientPublish");
    if (options_.time_capability) capabilities.push_back("time");
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    server_info_ = ServerInfoJson(
        options_.name, capabilities, options_.client_publish_encodings, options_.metadata,
        std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count()));
  }

  ~Impl() {
    if (thread_.joinable()) {
      asio::post(io_, [this] { BeginShutdown(); });
      thread_.join();
    }
    stopping_->store(true);
    std::unique_lock<std::shared_mutex> lock(mu_);
    channels_.clear();
    clients_.clear();
  }

  bool Start(std::string* error) {
    std::error_code ec;
    ws_.clear_access_channels(websocketpp::log::alevel::all);
    ws_.clear_error_channels(websocketpp::log::elevel::all);
    ws_.init_asio(&io_, ec);
    if (ec) return Fail(error, "cannot initialise websocketpp: " + ec.message());
    ws_.set_reuse_addr(true);
    ws_.set_user_agent("magpie-foxglove");
    ws_.set_close_handshake_timeout(kCloseHandshakeTimeoutMs);
    ws_.set_socket_init_handler([](connection_hdl, asio::ip::tcp::socket& s) {
      std::error_code ignored;
      s.set_option(asio::ip::tcp::no_delay(true), ignored);
    });
    ws_.set_validate_handler([this](connection_hdl h) { return OnValidate(h); });
    ws_.set_http_handler([this](connection_hdl h) { OnHttp(h); });
    ws_.set_open_handler([this](connection_hdl h) { OnOpen(h); });
    ws_.set_close_handler([this](connection_hdl h) { OnClose(h); });
    ws_.set_fail_handler([this](connection_hdl h) { OnClose(h); });
    ws_.set_message_handler(
        [this](connection_hdl h, WsServer::message_ptr m) { OnMessage(h, std::move(m)); });

    // A host name is resolved here: websocketpp's listen(host, service, ec) resolves with the
    // throwing asio overload.
    asio::ip::tcp::endpoint endpoint(asio::ip::make_address(options_.host, ec), options_.port);
    if (ec) {
      asio::ip::tcp::resolver resolver(io_);
      const auto results = resolver.resolve(options_.host, std::to_string(options_.port), ec);
      if (ec || results.empty()) {
        return Fail(error, "cannot listen on " + options_.host + ":" +
                               std::to_string(options_.port) + ": cannot resolve the host: " +
                               (ec ? ec.message() : std::string("no address")));
      }
      endpoint = results.begin()->endpoint();
    }
    ws_.listen(endpoint, ec);
    if (ec) return Fail(error, ListenError(options_.host, options_.port, ec));
    const asio::ip::tcp::endpoint local = ws_.get_local_endpoint(ec);
    if (ec) return Fail(error, "cannot read the listening port: " + ec.message());
    port_ = local.port();
    ws_.start_accept(ec);
    if (ec) {
      return Fail(error, "cannot accept on port " + std::to_string(port_) + ": " + ec.message());
    }
    thread_ = std::thread([this] { Run(); });
    return true;
  }

  uint16_t port() const { return port_; }

  uint32_t AddChannel(const ChannelInfo& info) {
    std::unique_lock<std::shared_mutex> lock(mu_);
    if (next_channel_id_ > SubscriberCounts::kMaxId) return 0;
    const uint32_t id = next_channel_id_++;
    channels_[id].info = info;
    counts_.Set(id, 0);
    const std::string advertise = AdvertiseJson({AdvertisedChannel{id, info}});
    for (const auto& [hdl, client] : clients_) EnqueueControl(client, advertise);
    return id;
  }

  void RemoveChannel(uint32_t id) {
    std::unique_lock<std::shared_mutex> lock(mu_);
    const auto it = channels_.find(id);
    if (it == channels_.end()) return;
    for (const auto& [client, subscription_id] : it->second.subscribers) {
      client->subscriptions.erase(subscription_id);
      client->queue.DiscardChannel(id);
    }
    channels_.erase(it);
    counts_.Set(id, 0);
    const std::string unadvertise = UnadvertiseJson({id});
    for (const auto& [hdl, client] : clients_) EnqueueControl(client, unadvertise);
  }

  bool HasSubscribers(uint32_t channel) const { return counts_.Get(channel) > 0; }

  void Publish(uint32_t channel, uint64_t log_time_ns, const uint8_t* data, size_t size) {
    if (!HasSubscribers(channel)) return;
    std::shared_lock<std::shared_mutex> lock(mu_);
    const auto it = channels_.find(channel);
    if (it == channels_.end()) return;
    for (const auto& [client, subscription_id] : it->second.subscribers) {
      client->queue.Push(channel, MessageDataFrame(subscription_id, log_time_ns, data, size));
      Wake(client);
    }
  }

  void BroadcastTime(uint64_t ns) {
    if (!options_.time_capability) return;
    const std::string frame = TimeFrame(ns);
    std::shared_lock<std::shared_mutex> lock(mu_);
    for (const auto& [hdl, client] : clients_) {
      client->queue.Push(kTimeChannel, frame);
      Wake(client);
    }
  }

  void SetClientMessageHandler(ClientMessageHandler handler) {
    std::lock_guard<std::recursive_mutex> lock(handlers_mu_);
    client_message_handler_ = std::make_shared<const ClientMessageHandler>(std::move(handler));
  }

  void SetSubscriptionHandler(SubscriptionHandler handler) {
    std::lock_guard<std::recursive_mutex> lock(handlers_mu_);
    subscription_handler_ = std::make_shared<const SubscriptionHandler>(std::move(handler));
  }

  ServerStats stats() const {
    ServerStats s;
    s.messages_sent = messages_sent_.load();
    s.bytes_sent = bytes_sent_.load();
    s.rejected_client_messages = rejected_.load();
    s.client_messages = client_messages_.load();
    std::shared_lock<std::shared_mutex> lock(mu_);
    s.clients = clients_.size();
    s.dropped_by_channel = closed_dropped_;
    for (const auto& [hdl, client] : clients_) {
      s.subscriptions += client->subscriptions.size();
      for (const auto& [channel, n] : client->queue.dropped_by_channel()) {
        s.dropped_by_channel[channel] += n;
      }
    }
    for (const auto& [channel, n] : s.dropped_by_channel) s.dropped += n;
    return s;
  }

 private:
  struct Channel {
    ChannelInfo info;
    std::vector<std::pair<std::shared_ptr<ClientState>, uint32_t>> subscribers;  // subscription id
  };

  static bool Fail(std::string* error, const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  }

  void Run() {
    for (;;) {
      try {
        io_.run();
        return;
      } catch (const std::exception&) {
        // A handler threw (ours catch theirs): keep serving.
      }
    }
  }

  // ---- Sending (io thread, except Wake / EnqueueControl) -----------------------------------

  // Data frames wait up to send_coalesce_ms for more before the write (one wake-up and one
  // gathered write per window instead of one per frame); control frames go at once.
  void Wake(const std::shared_ptr<ClientState>& client, bool now = false) {
    if (client->wake_posted.exchange(true)) return;
    asio::post(io_, [this, client, now] {
      if (now || options_.send_coalesce_ms <= 0.0 || !client->coalesce) {
        client->wake_posted.store(false);
        Pump(client);
        return;
      }
      client->coalesce->expires_after(std::chrono::microseconds(
          static_cast<int64_t>(options_.send_coalesce_ms * 1000.0)));
      client->coalesce->async_wait([this, client](const std::error_code& ec) {
        client->wake_posted.store(false);
        if (!ec) Pump(client);
      });
    });
  }

  // Any thread. A client whose control lane is full is closed (it reads nothing).
  void EnqueueControl(const std::shared_ptr<ClientState>& client, std::string json) {
    if (client->queue.PushControl(std::move(json))) {
      Wake(client, /*now=*/true);
      return;
    }
    asio::post(io_, [this, client] {
      if (!client->open) return;
      client->open = false;
      client->queue.Clear();
      std::error_code ec;
      ws_.close(client->hdl, websocketpp::close::status::policy_violation,
                "client too slow: control queue full", ec);
    });
  }

  void Pump(const std::shared_ptr<ClientState>& client) {
    if (!client->open || client->in_flight.load() > 0) return;
    std::error_code ec;
    const WsServer::connection_ptr con = ws_.get_con_from_hdl(client->hdl, ec);
    if (ec || !con) return;
    size_t batch = 0;
    QueuedFrame frame;
    while (batch < kBatchBytes && client->queue.Pop(&frame)) {
      const size_t size = frame.data.size();
      const auto op =
          frame.binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text;
      auto* raw = new WsMessage(WsMessage::con_msg_man_ptr(), op, 0);
      raw->set_header(websocketpp::frame::prepare_header(
          websocketpp::frame::basic_header(op, size, /*fin=*/true, /*mask=*/false),
          websocketpp::frame::extended_header(size)));
      raw->get_raw_payload().swap(frame.data);
      raw->set_prepared(true);
      client->in_flight.fetch_add(1);
      // The deleter runs when websocketpp lets go of the frame: written, or the connection gone
      // (then possibly while this Impl is torn down: `stopping` outlives it).
      const WsServer::message_ptr message(raw, [this, client, stopping = stopping_](WsMessage* m) {
        delete m;
        if (client->in_flight.fetch_sub(1) != 1 || stopping->load()) return;
        asio::post(io_, [this, client] { Pump(client); });
      });
      if (con->send(message)) {  // not open any more: the rest goes nowhere
        client->open = false;
        client->queue.Clear();
        return;
      }
      messages_sent_.fetch_add(1, std::memory_order_relaxed);
      bytes_sent_.fetch_add(size, std::memory_order_relaxed);
      batch += size;
    }
  }

  // ---- Connections (io thread) -------------------------------------------------------------

  bool OnValidate(connection_hdl hdl) {
    std::error_code ec;
    const WsServer::connection_ptr con = ws_.get_con_from_hdl(hdl, ec);
    if (ec || !con) return false;
    const std::vector<std::string>& offered = con->get_requested_subprotocols();
    if (std::find(offered.begin(), offered.end(), kSubprotocol) != offered.end()) {
      con->select_subprotocol(kSubprotocol, ec);
      return !ec;
    }
    std::string list;
    for (const auto& p : offered) list += (list.empty() ? "\"" : ", \"") + p + "\"";
    con->set_status(websocketpp::http::status_code::bad_request);
    con->append_header("Content-Type", "text/plain; charset=utf-8");
    con->set_body(std::string("this server speaks the websocket subprotocol \"") + kSubprotocol +
                  "\" only (Sec-WebSocket-Protocol); offered: " + (list.empty() ? "none" : list) +
                  "\n");
    return false;
  }

  void OnHttp(connection_hdl hdl) {
    std::error_code ec;
    const WsServer::connection_ptr con = ws_.get_con_from_hdl(hdl, ec);
    if (ec || !con) return;
    std::string path = con->get_resource();
    path = path.substr(0, path.find_first_of("?#"));
    con->append_header("Cache-Control", "no-cache");
    if (con->get_request().get_method() != "GET") {
      con->set_status(websocketpp::http::status_code::method_not_allowed);
      con->append_header("Allow", "GET");
      con->append_header("Content-Type", "text/plain; charset=utf-8");
      con->set_body("method not allowed\n");
      return;
    }
    const auto it = options_.http_files.find(path);
    if (it == options_.http_files.end()) {
      con->set_status(websocketpp::http::status_code::not_found);
      con->append_header("Content-Type", "text/plain; charset=utf-8");
      con->set_body("not found: " + path + "\n");
      return;
    }
    con->set_status(websocketpp::http::status_code::ok);
    con->append_header("Content-Type", it->second.content_type);
    con->set_body(it->second.body);
  }

  void OnOpen(connection_hdl hdl) {
    auto client = std::make_shared<ClientState>(hdl, options_.client_queue_bytes,
                                                options_.client_queue_messages);
    client->coalesce = std::make_unique<asio::steady_timer>(io_);
    std::unique_lock<std::shared_mutex> lock(mu_);
    if (shutting_down_) return;
    clients_[hdl] = client;
    std::vector<AdvertisedChannel> all;
    for (const auto& [id, channel] : channels_) all.push_back(AdvertisedChannel{id, channel.info});
    EnqueueControl(client, server_info_);
    EnqueueControl(client, AdvertiseJson(all));  // the spec: always at least one advertise
  }

  void OnClose(connection_hdl hdl) {
    std::shared_ptr<ClientState> client;
    std::vector<uint32_t> lost;
    {
      std::unique_lock<std::shared_mutex> lock(mu_);
      const auto it = clients_.find(hdl);
      if (it == clients_.end()) return;  // a failed handshake, or plain HTTP
      client = it->second;
      clients_.erase(it);
      for (const auto& [subscription_id, channel] : client->subscriptions) {
        if (DropSubscriberLocked(channel, client)) lost.push_back(channel);
      }
      client->subscriptions.clear();
      for (const auto& [channel, n] : client->queue.dropped_by_channel()) {
        closed_dropped_[channel] += n;
      }
      if (shutting_down_ && clients_.empty()) shutdown_timer_.cancel();
    }
    client->open = false;
    client->queue.Clear();
    for (const uint32_t channel : lost) NotifySubscription(channel, false);
  }

  // Removes `client` from `channel`'s subscribers; true if that was the last one.
  bool DropSubscriberLocked(uint32_t channel, const std::shared_ptr<ClientState>& client) {
    const auto ch = channels_.find(channel);
    if (ch == channels_.end()) return false;
    auto& subs = ch->second.subscribers;
    subs.erase(
        std::remove_if(subs.begin(), subs.end(), [&](const auto& s) { return s.first == client; }),
        subs.end());
    counts_.Set(channel, static_cast<uint32_t>(subs.size()));
    return subs.empty();
  }

  void BeginShutdown() {
    work_.reset();  // io_.run() returns once the connections are gone
    std::error_code ec;
    ws_.stop_listening(ec);
    std::vector<connection_hdl> open;
    {
      std::unique_lock<std::shared_mutex> lock(mu_);
      shutting_down_ = true;
      for (const auto& [hdl, client] : clients_) open.push_back(hdl);
    }
    for (const auto& hdl : open) {
      ws_.close(hdl, websocketpp::close::status::going_away, "server shutting down", ec);
    }
    if (open.empty()) return;
    // Clients that do not answer the close handshake in time are cut off with the io loop.
    shutdown_timer_.expires_after(kShutdownDeadline);
    shutdown_timer_.async_wait([this](const std::error_code& e) {
      if (!e) io_.stop();
    });
  }

  // ---- Client messages (io thread) ---------------------------------------------------------

  std::shared_ptr<ClientState> FindClient(const connection_hdl& hdl) const {
    std::shared_lock<std::shared_mutex> lock(mu_);
    const auto it = clients_.find(hdl);
    return it == clients_.end() ? nullptr : it->second;
  }

  void Reject(const std::shared_ptr<ClientState>& client, const std::string& why) {
    rejected_.fetch_add(1);
    EnqueueControl(client, StatusJson(StatusLevel::kError, why));
  }

  void OnMessage(connection_hdl hdl, WsServer::message_ptr msg) {
    const std::shared_ptr<ClientState> client = FindClient(hdl);
    if (!client || !client->open) return;
    ClientMessage m;
    std::string error;
    const std::string& payload = msg->get_payload();
    const bool ok = msg->get_opcode() == websocketpp::frame::opcode::text
                        ? ParseClientText(payload, &m, &error)
                        : ParseClientBinary(reinterpret_cast<const uint8_t*>(payload.data()),
                                            payload.size(), &m, &error);
    if (!ok) {
      Reject(client, error);
      return;
    }
    switch (m.op) {
      case ClientMessage::Op::kSubscribe:
        return HandleSubscribe(client, m.subscriptions);
      case ClientMessage::Op::kUnsubscribe:
        return HandleUnsubscribe(client, m.ids);
      case ClientMessage::Op::kAdvertise:
        return HandleAdvertise(client, m.channels);
      case ClientMessage::Op::kUnadvertise:
        return HandleUnadvertise(client, m.ids);
      case ClientMessage::Op::kMessageData:
        return HandleMessageData(client, m);
    }
  }

  void HandleSubscribe(const std::shared_ptr<ClientState>& client,
                       const std::vector<Subscription>& subscriptions) {
    std::vector<std::string> errors;
    std::vector<uint32_t> gained;
    {
      std::unique_lock<std::shared_mutex> lock(mu_);
      for (const Subscription& s : subscriptions) {
        const std::string sub = std::to_string(s.id);
        const std::string ch = std::to_string(s.channel_id);
        if (client->subscriptions.count(s.id) != 0) {
          errors.push_back("subscribe: subscription id " + sub + " is already in use");
          continue;
        }
        const auto channel = channels_.find(s.channel_id);
        if (channel == channels_.end()) {
          errors.push_back("subscribe: channel " + ch + " is not advertised");
          continue;
        }
        const auto same =
            std::find_if(client->subscriptions.begin(), client->subscriptions.end(),
                         [&](const auto& existing) { return existing.second == s.channel_id; });
        if (same != client->subscriptions.end()) {
          errors.push_back("subscribe: channel " + ch + " is already subscribed (subscription " +
                           std::to_string(same->first) + ")");
          continue;
        }
        client->subscriptions[s.id] = s.channel_id;
        auto& subs = channel->second.subscribers;
        subs.emplace_back(client, s.id);
        counts_.Set(s.channel_id, static_cast<uint32_t>(subs.size()));
        if (subs.size() == 1) gained.push_back(s.channel_id);
      }
    }
    for (const auto& e : errors) Reject(client, e);
    for (const uint32_t channel : gained) NotifySubscription(channel, true);
  }

  void HandleUnsubscribe(const std::shared_ptr<ClientState>& client,
                         const std::vector<uint32_t>& ids) {
    std::vector<std::string> errors;
    std::vector<uint32_t> lost;
    {
      std::unique_lock<std::shared_mutex> lock(mu_);
      for (const uint32_t id : ids) {
        const auto it = client->subscriptions.find(id);
        if (it == client->subscriptions.end()) {
          errors.push_back("unsubscribe: subscription id " + std::to_string(id) + " is not active");
          continue;
        }
        const uint32_t channel = it->second;
        client->subscriptions.erase(it);
        client->queue.DiscardChannel(channel);
        if (DropSubscriberLocked(channel, client)) lost.push_back(channel);
      }
    }
    for (const auto& e : errors) Reject(client, e);
    for (const uint32_t channel : lost) NotifySubscription(channel, false);
  }

  void HandleAdvertise(const std::shared_ptr<ClientState>& client,
                       const std::vector<ClientAdvertisement>& channels) {
    const auto& encodings = options_.client_publish_encodings;
    if (encodings.empty()) {
      Reject(client, "advertise: this server does not accept client channels (no clientPublish)");
      return;
    }
    for (size_t i = 0; i < channels.size(); ++i) {
      const ClientAdvertisement& a = channels[i];
      if (client->channels.count(a.id) != 0) {
        Reject(client, "advertise: client channel " + std::to_string(a.id) +
                           " is already advertised (unadvertise it first)");
        continue;
      }
      if (std::find(encodings.begin(), encodings.end(), a.encoding) == encodings.end()) {
        std::string list;
        for (const auto& e : encodings) list += (list.empty() ? "\"" : ", \"") + e + "\"";
        Reject(client, "advertise: field \"channels[" + std::to_string(i) +
                           "].encoding\" must be one of " + list + ", got \"" + a.encoding + "\"");
        continue;
      }
      client->channels[a.id] = ClientChannel{a.id, a.topic, a.encoding, a.schema_name};
    }
  }

  void HandleUnadvertise(const std::shared_ptr<ClientState>& client,
                         const std::vector<uint32_t>& ids) {
    for (const uint32_t id : ids) {
      if (client->channels.erase(id) == 0) {
        Reject(client, "unadvertise: client channel " + std::to_string(id) + " is not advertised");
      }
    }
  }

  void HandleMessageData(const std::shared_ptr<ClientState>& client, const ClientMessage& m) {
    const auto it = client->channels.find(m.channel_id);
    if (it == client->channels.end()) {
      Reject(client, "Client Message Data: channel " + std::to_string(m.channel_id) +
                         " is not advertised by this client");
      return;
    }
    client_messages_.fetch_add(1);
    // Held during the call: once a setter returns, the previous handler is neither running nor
    // called again (the setter, called from a handler, re-enters on this thread).
    std::lock_guard<std::recursive_mutex> lock(handlers_mu_);
    const std::shared_ptr<const ClientMessageHandler> handler = client_message_handler_;
    if (!handler || !*handler) return;
    try {
      (*handler)(it->second, m.payload, m.payload_size);
    } catch (const std::exception& e) {
      Reject(client, "client message on \"" + it->second.topic + "\" failed: " + e.what());
    } catch (...) {
      Reject(client, "client message on \"" + it->second.topic + "\" failed");
    }
  }

  void NotifySubscription(uint32_t channel, bool subscribed) {
    std::lock_guard<std::recursive_mutex> lock(handlers_mu_);  // as in HandleMessageData
    const std::shared_ptr<const SubscriptionHandler> handler = subscription_handler_;
    if (!handler || !*handler) return;
    try {
      (*handler)(channel, subscribed);
    } catch (...) {  // the caller's bug; the server keeps serving
    }
  }

  const ServerOptions options_;
  std::string server_info_;
  // Set once the io thread is joined; shared with the frames' deleters, which may run while io_
  // is destroyed.
  const std::shared_ptr<std::atomic<bool>> stopping_ = std::make_shared<std::atomic<bool>>(false);
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_ = asio::make_work_guard(io_);
  WsServer ws_;  // after io_: its acceptor belongs to io_
  asio::steady_timer shutdown_timer_{io_};
  std::thread thread_;
  uint16_t port_ = 0;

  mutable std::shared_mutex mu_;  // channels_, clients_, ClientState::subscriptions
  std::map<uint32_t, Channel> channels_;
  uint32_t next_channel_id_ = 1;
  std::map<connection_hdl, std::shared_ptr<ClientState>, std::owner_less<connection_hdl>> clients_;
  std::map<uint32_t, uint64_t> closed_dropped_;  // drops of clients gone
  bool shutting_down_ = false;
  SubscriberCounts counts_;

  std::recursive_mutex handlers_mu_;  // held while a handler runs
  std::shared_ptr<const ClientMessageHandler> client_message_handler_;
  std::shared_ptr<const SubscriptionHandler> subscription_handler_;

  std::atomic<uint64_t> messages_sent_{0};
  std::atomic<uint64_t> bytes_sent_{0};
  std::atomic<uint64_t> rejected_{0};
  std::atomic<uint64_t> client_messages_{0};
};

std::unique_ptr<Server> Server::Create(const ServerOptions& options, std::string* error) {
  if (!(options.send_coalesce_ms >= 0.0 && options.send_coalesce_ms <= 100.0)) {
    if (error) {
      *error = "send_coalesce_ms = " + std::to_string(options.send_coalesce_ms) +
               ", expected [0, 100] ms";
    }
    return nullptr;
  }
  auto impl = std::make_unique<Impl>(options);
  std::string local_error;
  if (!impl->Start(error != nullptr ? error : &local_error)) return nullptr;
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Server::~Server() = default;

uint16_t Server::port() const { return impl_->port(); }
uint32_t Server::AddChannel(const ChannelInfo& channel) { return impl_->AddChannel(channel); }
void Server::RemoveChannel(uint32_t id) { impl_->RemoveChannel(id); }
bool Server::HasSubscribers(uint32_t channel) const { return impl_->HasSubscribers(channel); }
void Server::Publish(uint32_t channel, uint64_t log_time_ns, const uint8_t* data, size_t size) {
  impl_->Publish(channel, log_time_ns, data, size);
}
void Server::BroadcastTime(uint64_t ns) { impl_->BroadcastTime(ns); }
void Server::SetClientMessageHandler(
    std::function<void(const ClientChannel&, const uint8_t*, size_t)> handler) {
  impl_->SetClientMessageHandler(std::move(handler));
}
void Server::SetSubscriptionHandler(
    std::function<void(uint32_t channel, bool subscribed)> handler) {
  impl_->SetSubscriptionHandler(std::move(handler));
}
ServerStats Server::stats() const { return impl_->stats(); }

}  // namespace magpie::foxglove
