// The Foxglove WebSocket protocol (subprotocol "foxglove.websocket.v1",
// https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md), the part a server needs:
// the JSON and binary messages a server sends (serverInfo, advertise, unadvertise, status,
// Message Data, Time) and a parser for what a client sends (subscribe, unsubscribe, advertise,
// unadvertise, Client Message Data). Pure: no sockets, no threads; std types only here (the JSON
// library stays in protocol.cpp). The parser never throws and names the offending field and the
// expected value in its error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace magpie::foxglove {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

// Binary opcodes (first byte of a binary websocket message).
inline constexpr uint8_t kOpMessageData = 0x01;        // server -> client
inline constexpr uint8_t kOpTime = 0x02;               // server -> client
inline constexpr uint8_t kOpClientMessageData = 0x01;  // client -> server
inline constexpr size_t kMessageDataHeaderSize = 1 + 4 + 8;
inline constexpr size_t kClientMessageDataHeaderSize = 1 + 4;

// One channel the server advertises.
struct ChannelInfo {
  std::string topic;            // e.g. "rt/mav1/odometry" or "/scene"
  std::string encoding;         // "cdr" | "json"
  std::string schema_name;      // e.g. "nav_msgs/msg/Odometry" or "foxglove.SceneUpdate"
  std::string schema;           // schema text
  std::string schema_encoding;  // "ros2msg" | "ros2idl" | "jsonschema"; empty: not sent
};

struct AdvertisedChannel {
  uint32_t id = 0;
  ChannelInfo info;
};

enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };

// ---- Server -> client ------------------------------------------------------------------------

// {"op":"serverInfo",...}. `supported_encodings` is written only when not empty; `metadata`
// always (an object, possibly empty); `session_id` only when not empty.
std::string ServerInfoJson(const std::string& name, const std::vector<std::string>& capabilities,
                           const std::vector<std::string>& supported_encodings,
                           const std::map<std::string, std::string>& metadata,
                           const std::string& session_id);
// {"op":"advertise","channels":[{id,topic,encoding,schemaName,schema[,schemaEncoding]}...]}
std::string AdvertiseJson(const std::vector<AdvertisedChannel>& channels);
// {"op":"unadvertise","channelIds":[...]}
std::string UnadvertiseJson(const std::vector<uint32_t>& channel_ids);
// {"op":"status","level":0|1|2,"message":...}
std::string StatusJson(StatusLevel level, const std::string& message);

// Binary Message Data: 0x01, uint32 LE subscription id, uint64 LE log time (ns), payload.
std::string MessageDataFrame(uint32_t subscription_id, uint64_t log_time_ns, const uint8_t* data,
                             size_t size);
// Binary Time: 0x02, uint64 LE timestamp (ns).
std::string TimeFrame(uint64_t timestamp_ns);

// ---- Client -> server ------------------------------------------------------------------------

struct Subscription {
  uint32_t id = 0;          // chosen by the client
  uint32_t channel_id = 0;  // a server channel
};

// A channel the client advertises (clientPublish).
struct ClientAdvertisement {
  uint32_t id = 0;  // chosen by the client
  std::string topic;
  std::string encoding;
  std::string schema_name;
  std::string schema;           // optional: empty when absent
  std::string schema_encoding;  // optional: empty when absent
};

struct ClientMessage {
  enum class Op { kSubscribe, kUnsubscribe, kAdvertise, kUnadvertise, kMessageData };
  Op op = Op::kSubscribe;
  std::vector<Subscription> subscriptions;    // kSubscribe
  std::vector<uint32_t> ids;                  // kUnsubscribe: subscription ids;
                                              // kUnadvertise: client channel ids
  std::vector<ClientAdvertisement> channels;  // kAdvertise
  uint32_t channel_id = 0;                    // kMessageData: client channel id
  const uint8_t* payload = nullptr;           // kMessageData: points into the parsed buffer
  size_t payload_size = 0;
};

// A text (JSON) message from a client. false + *error (e.g. `subscribe: field
// "subscriptions[0].channelId" must be an unsigned 32-bit integer, got "7"`) when it is not
// one of the messages above or is malformed. Known but unsupported ops (getParameters, ...) are
// errors too ("op "getParameters" is not supported by this server"). Never throws.
bool ParseClientText(const std::string& text, ClientMessage* out, std::string* error) noexcept;
// A binary message from a client: only Client Message Data (0x01) is supported. The payload
// points into `data`. Never throws.
bool ParseClientBinary(const uint8_t* data, size_t size, ClientMessage* out,
                       std::string* error) noexcept;

}  // namespace magpie::foxglove
