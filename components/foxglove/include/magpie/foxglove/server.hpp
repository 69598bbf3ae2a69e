// A Foxglove WebSocket server (protocol foxglove.websocket.v1, see protocol.hpp) on websocketpp
// and standalone Asio, with one io thread of its own.
//
// - Clients must offer the subprotocol "foxglove.websocket.v1" (others: HTTP 400).
// - The same port answers plain HTTP GET for the files in ServerOptions::http_files (404
//   otherwise), so a web page and its websocket share one port.
// - Publish never blocks on the network: each subscribed client has a bounded queue
//   (ClientQueue: limits in bytes and messages; when full, the oldest frame of the same channel
//   goes first, else the oldest overall; drops counted), and the io thread has at most one write
//   outstanding per client: the next frames are written only once the previous write completed,
//   so a slow client only ever costs its own queue.
// - Malformed or rejected client messages get a status error (level 2) back and are counted;
//   they never close the connection or the server. A client whose control frames (serverInfo,
//   advertise, status) overflow its queue limits is disconnected (close code 1008).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "magpie/foxglove/protocol.hpp"

namespace magpie::foxglove {

struct HttpFile {
  std::string content_type;
  std::string body;
};

struct ServerOptions {
  std::string host = "0.0.0.0";
  uint16_t port = 8765;  // 0: ephemeral (port() tells)
  std::string name = "magpie";
  size_t client_queue_bytes = 32u << 20;  // per client, data frames (bytes of websocket payload)
  size_t client_queue_messages = 4096;    // per client, data frames
  // Data frames wait up to this long for more before they are written (one wake-up and one
  // gathered write per window, not per frame: a few thousand small messages a second cost a
  // fraction of the CPU); 0: written at once. Control frames never wait. ms, [0, 100].
  double send_coalesce_ms = 5.0;
  bool time_capability = false;           // advertise "time" and send BroadcastTime frames
  std::vector<std::string> client_publish_encodings = {"json"};  // "clientPublish" when non-empty
  std::map<std::string, HttpFile> http_files;                    // GET path -> file ("/": page)
  std::map<std::string, std::string> metadata;                   // serverInfo.metadata
};

// A channel a client advertised (clientPublish).
struct ClientChannel {
  uint32_t id;  // chosen by the client, unique per client connection only
  std::string topic, encoding, schema_name;
};

struct ServerStats {
  size_t clients = 0;
  uint64_t messages_sent = 0;  // frames handed to the socket (data and control)
  uint64_t bytes_sent = 0;     // their websocket payload bytes
  uint64_t dropped = 0;        // data frames dropped from client queues (all clients, ever)
  uint64_t rejected_client_messages = 0;  // status errors sent back
  uint64_t client_messages = 0;           // Client Message Data handed to the handler
  // Additions to the agreed API:
  size_t subscriptions = 0;                         // active, over all clients
  std::map<uint32_t, uint64_t> dropped_by_channel;  // `dropped` by channel (0: Time frames)
};

class Server {
 public:
  // Binds and starts the io thread. nullptr + *error (e.g. "cannot listen on 0.0.0.0:8765: port
  // 8765 in use") on failure.
  static std::unique_ptr<Server> Create(const ServerOptions& options, std::string* error);
  ~Server();  // closes the connections (going away), stops and joins the io thread
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  uint16_t port() const;

  // Advertised to current and future clients. Returns the channel id (from 1, never reused);
  // 0 only if ids ran out (2^20 channels). Any thread.
  uint32_t AddChannel(const ChannelInfo& channel);
  // Unadvertises; the channel's subscriptions end (the subscription handler is not called:
  // the caller knows). Unknown ids are ignored. Any thread.
  void RemoveChannel(uint32_t id);
  // Lock-free (one atomic load); any thread.
  bool HasSubscribers(uint32_t channel) const;
  // Never blocks on the network: copies the message into each subscribed client's bounded queue
  // (drops counted) and returns. `log_time_ns`: the Message Data timestamp. Any thread.
  void Publish(uint32_t channel, uint64_t log_time_ns, const uint8_t* data, size_t size);
  // A Time frame to every client (only with options.time_capability; ignored otherwise).
  void BroadcastTime(uint64_t ns);

  // Called on the io thread: a client published on a channel it advertised. May be set any
  // time; once the setter returns, the previous handler is neither running nor called again (so
  // set nullptr before destroying what a handler uses; a handler may call the setters, Publish,
  // AddChannel, ... itself, but the thread calling a setter must not hold a lock a running
  // handler waits for).
  void SetClientMessageHandler(
      std::function<void(const ClientChannel&, const uint8_t*, size_t)> handler);
  // Called on the io thread when a channel gets its first subscriber (true) or loses its last
  // one (false: unsubscribe or disconnect; not on RemoveChannel). Setting it: as above.
  void SetSubscriptionHandler(std::function<void(uint32_t channel, bool subscribed)> handler);

  ServerStats stats() const;

  class Impl;

 private:
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace magpie::foxglove
