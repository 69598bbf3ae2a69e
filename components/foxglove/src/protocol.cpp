#include "magpie/foxglove/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>

#include <nlohmann/json.hpp>

namespace magpie::foxglove {
namespace {

using Json = nlohmann::json;
using OrderedJson = nlohmann::ordered_json;  // "op" first, as the spec's examples

// Invalid UTF-8 (a topic name from elsewhere) is replaced, never thrown about.
template <class J>
std::string Dump(const J& j) {
  return j.dump(-1, ' ', false, J::error_handler_t::replace);
}

// A received value, short, for an error message.
std::string Show(const Json& v) {
  std::string s = Dump(v);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

void PutLe(std::string* out, size_t offset, uint64_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) {
    (*out)[offset + static_cast<size_t>(k)] = static_cast<char>((v >> (8 * k)) & 0xffu);
  }
}

// Error reporting for one client message: "<op>: field "<path>" <problem>".
class Checker {
 public:
  Checker(const char* op, std::string* error) : op_(op), error_(error) {}

  bool Fail(const std::string& path, const std::string& problem) const {
    if (error_ != nullptr) *error_ = std::string(op_) + ": field \"" + path + "\" " + problem;
    return false;
  }

  // obj[key] as an unsigned 32-bit integer (integral floats accepted: the spec says "number").
  bool U32(const Json& obj, const char* key, const std::string& path, uint32_t* out) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return Fail(path, "is missing (expected an unsigned 32-bit integer)");
    return U32Value(*it, path, out);
  }

  bool U32Value(const Json& v, const std::string& path, uint32_t* out) const {
    constexpr uint64_t kMax = std::numeric_limits<uint32_t>::max();
    if (v.is_number_unsigned()) {
      const uint64_t u = v.get<uint64_t>();
      if (u <= kMax) {
        *out = static_cast<uint32_t>(u);
        return true;
      }
    } else if (v.is_number_float()) {
      const double d = v.get<double>();
      if (std::isfinite(d) && d >= 0 && d <= static_cast<double>(kMax) && std::floor(d) == d) {
        *out = static_cast<uint32_t>(d);
        return true;
      }
    }
    return Fail(path, "must be an unsigned 32-bit integer, got " + Show(v));
  }

  // obj[key] as a string; absent is an error unless `optional`.
  bool String(const Json& obj, const char* key, const std::string& path, std::string* out,
              bool optional = false) const {
    const auto it = obj.find(key);
    if (it == obj.end() || (optional && it->is_null())) {
      if (optional) return true;
      return Fail(path, "is missing (expected a string)");
    }
    if (!it->is_string()) return Fail(path, "must be a string, got " + Show(*it));
    *out = it->get<std::string>();
    return true;
  }

  const Json* Array(const Json& obj, const char* key, const char* expected) const {
    const auto it = obj.find(key);
    if (it == obj.end()) {
      Fail(key, std::string("is missing (expected an array of ") + expected + ")");
      return nullptr;
    }
    if (!it->is_array()) {
      Fail(key, std::string("must be an array of ") + expected + ", got " + Show(*it));
      return nullptr;
    }
    return &*it;
  }

  bool Object(const Json& v, const std::string& path, const char* expected) const {
    if (v.is_object()) return true;
    return Fail(path, std::string("must be an object ") + expected + ", got " + Show(v));
  }

 private:
  const char* op_;
  std::string* error_;
};

std::string Index(const char* key, size_t i) {
  return std::string(key) + "[" + std::to_string(i) + "]";
}

bool ParseSubscribe(const Json& j, ClientMessage* out, std::string* error) {
  const Checker c("subscribe", error);
  const Json* subs = c.Array(j, "subscriptions", "{id, channelId}");
  if (subs == nullptr) return false;
  out->op = ClientMessage::Op::kSubscribe;
  for (size_t i = 0; i < subs->size(); ++i) {
    const Json& s = (*subs)[i];
    const std::string path = Index("subscriptions", i);
    Subscription sub;
    if (!c.Object(s, path, "{id, channelId}") || !c.U32(s, "id", path + ".id", &sub.id) ||
        !c.U32(s, "channelId", path + ".channelId", &sub.channel_id)) {
      return false;
    }
    out->subscriptions.push_back(sub);
  }
  return true;
}

bool ParseIds(const Json& j, const char* op, const char* key, ClientMessage::Op kind,
              ClientMessage* out, std::string* error) {
  const Checker c(op, error);
  const Json* ids = c.Array(j, key, "unsigned 32-bit integers");
  if (ids == nullptr) return false;
  out->op = kind;
  for (size_t i = 0; i < ids->size(); ++i) {
    uint32_t id = 0;
    if (!c.U32Value((*ids)[i], Index(key, i), &id)) return false;
    out->ids.push_back(id);
  }
  return true;
}

bool ParseAdvertise(const Json& j, ClientMessage* out, std::string* error) {
  const Checker c("advertise", error);
  const Json* channels = c.Array(j, "channels", "{id, topic, encoding, schemaName}");
  if (channels == nullptr) return false;
  out->op = ClientMessage::Op::kAdvertise;
  for (size_t i = 0; i < channels->size(); ++i) {
    const Json& ch = (*channels)[i];
    const std::string path = Index("channels", i);
    ClientAdvertisement a;
    if (!c.Object(ch, path, "{id, topic, encoding, schemaName}") ||
        !c.U32(ch, "id", path + ".id", &a.id) ||
        !c.String(ch, "topic", path + ".topic", &a.topic) ||
        !c.String(ch, "encoding", path + ".encoding", &a.encoding) ||
        !c.String(ch, "schemaName", path + ".schemaName", &a.schema_name) ||
        !c.String(ch, "schema", path + ".schema", &a.schema, /*optional=*/true) ||
        !c.String(ch, "schemaEncoding", path + ".schemaEncoding", &a.schema_encoding,
                  /*optional=*/true)) {
      return false;
    }
    out->channels.push_back(std::move(a));
  }
  return true;
}

constexpr const char* kExpectedOps =
    "\"subscribe\", \"unsubscribe\", \"advertise\" or \"unadvertise\"";

// Client messages nest 3 levels deep; the JSON library's dump recurses, so deeper input is
// refused before it is parsed.
constexpr int kMaxDepth = 32;

int NestingDepth(const std::string& text) {
  int depth = 0;
  int max_depth = 0;
  bool in_string = false;
  bool escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      max_depth = std::max(max_depth, ++depth);
      if (max_depth > kMaxDepth) break;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return max_depth;
}

bool ParseText(const std::string& text, ClientMessage* out, std::string* error) {
  if (NestingDepth(text) > kMaxDepth) {
    *error = "message nests arrays/objects more than " + std::to_string(kMaxDepth) + " levels deep";
    return false;
  }
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.what(): "[json.exception.parse_error.101] parse error at line 1, column 2: ..."
    std::string what = e.what();
    const size_t close = what.find("] ");
    if (close != std::string::npos) what = what.substr(close + 2);
    *error = "message is not valid JSON: " + what;
    return false;
  }
  if (!j.is_object()) {
    *error = "message must be a JSON object with an \"op\" field, got " + Show(j);
    return false;
  }
  const auto op_it = j.find("op");
  if (op_it == j.end()) {
    *error = std::string("field \"op\" is missing (expected ") + kExpectedOps + ")";
    return false;
  }
  if (!op_it->is_string()) {
    *error =
        std::string("field \"op\" must be a string (") + kExpectedOps + "), got " + Show(*op_it);
    return false;
  }
  const std::string op = op_it->get<std::string>();
  if (op == "subscribe") return ParseSubscribe(j, out, error);
  if (op == "unsubscribe") {
    return ParseIds(j, "unsubscribe", "subscriptionIds", ClientMessage::Op::kUnsubscribe, out,
                    error);
  }
  if (op == "advertise") return ParseAdvertise(j, out, error);
  if (op == "unadvertise") {
    return ParseIds(j, "unadvertise", "channelIds", ClientMessage::Op::kUnadvertise, out, error);
  }
  for (const char* known : {"getParameters", "setParameters", "subscribeParameterUpdates",
                            "unsubscribeParameterUpdates", "subscribeConnectionGraph",
                            "unsubscribeConnectionGraph", "fetchAsset"}) {
    if (op == known) {
      *error = "op \"" + op + "\" is not supported by this server (expected " + kExpectedOps + ")";
      return false;
    }
  }
  *error = "unknown op " + Show(*op_it) + " (expected " + kExpectedOps + ")";
  return false;
}

}  // namespace

std::string ServerInfoJson(const std::string& name, const std::vector<std::string>& capabilities,
                           const std::vector<std::string>& supported_encodings,
                           const std::map<std::string, std::string>& metadata,
                           const std::string& session_id) {
  OrderedJson j;
  j["op"] = "serverInfo";
  j["name"] = name;
  j["capabilities"] = capabilities;
  if (!supported_encodings.empty()) j["supportedEncodings"] = supported_encodings;
  j["metadata"] = OrderedJson::object();
  for (const auto& [k, v] : metadata) j["metadata"][k] = v;
  if (!session_id.empty()) j["sessionId"] = session_id;
  return Dump(j);
}

std::string AdvertiseJson(const std::vector<AdvertisedChannel>& channels) {
  OrderedJson j;
  j["op"] = "advertise";
  j["channels"] = OrderedJson::array();
  for (const auto& c : channels) {
    OrderedJson ch;
    ch["id"] = c.id;
    ch["topic"] = c.info.topic;
    ch["encoding"] = c.info.encoding;
    ch["schemaName"] = c.info.schema_name;
    ch["schema"] = c.info.schema;
    if (!c.info.schema_encoding.empty()) ch["schemaEncoding"] = c.info.schema_encoding;
    j["channels"].push_back(std::move(ch));
  }
  return Dump(j);
}

std::string UnadvertiseJson(const std::vector<uint32_t>& channel_ids) {
  OrderedJson j;
  j["op"] = "unadvertise";
  j["channelIds"] = channel_ids;
  return Dump(j);
}

std::string StatusJson(StatusLevel level, const std::string& message) {
  OrderedJson j;
  j["op"] = "status";
  j["level"] = static_cast<int>(level);
  j["message"] = message;
  return Dump(j);
}

std::string MessageDataFrame(uint32_t subscription_id, uint64_t log_time_ns, const uint8_t* data,
                             size_t size) {
  std::string out(kMessageDataHeaderSize + size, '\0');
  out[0] = static_cast<char>(kOpMessageData);
  PutLe(&out, 1, subscription_id, 4);
  PutLe(&out, 5, log_time_ns, 8);
  if (size > 0) {
    out.replace(kMessageDataHeaderSize, size, reinterpret_cast<const char*>(data), size);
  }
  return out;
}

std::string TimeFrame(uint64_t timestamp_ns) {
  std::string out(1 + 8, '\0');
  out[0] = static_cast<char>(kOpTime);
  PutLe(&out, 1, timestamp_ns, 8);
  return out;
}

bool ParseClientText(const std::string& text, ClientMessage* out, std::string* error) noexcept {
  std::string local_error;
  std::string* err = error != nullptr ? error : &local_error;
  try {
    *out = ClientMessage();
    return ParseText(text, out, err);
  } catch (const std::exception& e) {  // bad_alloc, or a JSON library surprise
    *err = std::string("cannot parse message: ") + e.what();
  } catch (...) {
    *err = "cannot parse message";
  }
  return false;
}

bool ParseClientBinary(const uint8_t* data, size_t size, ClientMessage* out,
                       std::string* error) noexcept {
  std::string local_error;
  std::string* err = error != nullptr ? error : &local_error;
  try {
    *out = ClientMessage();
    if (data == nullptr || size == 0) {
      *err = "empty binary message (expected opcode 0x01 Client Message Data)";
      return false;
    }
    const uint8_t op = data[0];
    if (op == 0x02) {
      *err = "binary opcode 0x02 (Service Call Request) is not supported by this server";
      return false;
    }
    if (op != kOpClientMessageData) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", op);
      *err = std::string("unknown binary opcode ") + hex + " (expected 0x01 Client Message Data)";
      return false;
    }
    if (size < kClientMessageDataHeaderSize) {
      *err = "Client Message Data: " + std::to_string(size) +
             " bytes, expected at least 5 (opcode 0x01, uint32 LE channel id)";
      return false;
    }
    out->op = ClientMessage::Op::kMessageData;
    out->channel_id = static_cast<uint32_t>(data[1]) | static_cast<uint32_t>(data[2]) << 8 |
                      static_cast<uint32_t>(data[3]) << 16 | static_cast<uint32_t>(data[4]) << 24;
    out->payload = data + kClientMessageDataHeaderSize;
    out->payload_size = size - kClientMessageDataHeaderSize;
    return true;
  } catch (...) {  // nothing here throws; noexcept stays honest if that changes
    *err = "cannot parse binary message";
  }
  return false;
}

}  // namespace magpie::foxglove
