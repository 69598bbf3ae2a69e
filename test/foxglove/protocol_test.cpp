// The Foxglove WebSocket protocol messages (magpie/foxglove/protocol.hpp): what the server sends,
// read back with an independent JSON parser and byte by byte against the spec's layouts, and the
// client message parser, on valid messages, on each kind of malformed field (the error names the
// field and what was expected) and on garbage (never throws, never crashes).
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "magpie/foxglove/protocol.hpp"

namespace magpie::foxglove {
namespace {

using nlohmann::json;

uint64_t Le(const std::string& s, size_t offset, int bytes) {
  uint64_t v = 0;
  for (int k = 0; k < bytes; ++k) {
    v |= static_cast<uint64_t>(static_cast<uint8_t>(s[offset + static_cast<size_t>(k)])) << (8 * k);
  }
  return v;
}

TEST(FoxgloveProtocol, ServerInfoHasEveryField) {
  const json j = json::parse(ServerInfoJson("magpie", {"clientPublish", "time"}, {"json"},
                                            {{"version", "0.1"}, {"site", "field"}}, "123"));
  EXPECT_EQ(j["op"], "serverInfo");
  EXPECT_EQ(j["name"], "magpie");
  EXPECT_EQ(j["capabilities"], json::array({"clientPublish", "time"}));
  EXPECT_EQ(j["supportedEncodings"], json::array({"json"}));
  EXPECT_EQ(j["metadata"], json({{"version", "0.1"}, {"site", "field"}}));
  EXPECT_EQ(j["sessionId"], "123");
}

TEST(FoxgloveProtocol, ServerInfoLeavesOutEmptyOptionalFields) {
  const json j = json::parse(ServerInfoJson("s", {}, {}, {}, ""));
  EXPECT_EQ(j["capabilities"], json::array());
  EXPECT_FALSE(j.contains("supportedEncodings"));
  EXPECT_FALSE(j.contains("sessionId"));
  EXPECT_EQ(j["metadata"], json::object());
}

TEST(FoxgloveProtocol, AdvertiseListsChannelsWithSchemas) {
  const std::string schema = "builtin_interfaces/Time stamp\nstring frame_id\n";
  const json j = json::parse(AdvertiseJson(
      {{7, {"rt/mav1/header", "cdr", "std_msgs/msg/Header", schema, "ros2msg"}},
       {9, {"/scene", "json", "foxglove.SceneUpdate", "{\"type\":\"object\"}", ""}}}));
  EXPECT_EQ(j["op"], "advertise");
  ASSERT_EQ(j["channels"].size(), 2u);
  const json& a = j["channels"][0];
  EXPECT_EQ(a["id"], 7);
  EXPECT_EQ(a["topic"], "rt/mav1/header");
  EXPECT_EQ(a["encoding"], "cdr");
  EXPECT_EQ(a["schemaName"], "std_msgs/msg/Header");
  EXPECT_EQ(a["schema"], schema);
  EXPECT_EQ(a["schemaEncoding"], "ros2msg");
  EXPECT_FALSE(j["channels"][1].contains("schemaEncoding"));  // empty: not sent
  EXPECT_EQ(json::parse(AdvertiseJson({}))["channels"], json::array());
}

TEST(FoxgloveProtocol, InvalidUtf8InATopicIsReplacedNotThrown) {
  std::string json_text;
  ASSERT_NO_THROW(json_text = AdvertiseJson({{1, {"bad\xff", "json", "x", "", ""}}}));
  EXPECT_NO_THROW(json::parse(json_text));
}

TEST(FoxgloveProtocol, UnadvertiseAndStatus) {
  const json u = json::parse(UnadvertiseJson({1, 2}));
  EXPECT_EQ(u["op"], "unadvertise");
  EXPECT_EQ(u["channelIds"], json::array({1, 2}));
  for (const auto& [level, n] : std::vector<std::pair<StatusLevel, int>>{
           {StatusLevel::kInfo, 0}, {StatusLevel::kWarning, 1}, {StatusLevel::kError, 2}}) {
    const json s = json::parse(StatusJson(level, "something \"quoted\""));
    EXPECT_EQ(s["op"], "status");
    EXPECT_EQ(s["level"], n);
    EXPECT_EQ(s["message"], "something \"quoted\"");
  }
}

TEST(FoxgloveProtocol, MessageDataFrameLayout) {
  const uint8_t payload[] = {0x00, 0x01, 0x00, 0x00, 0xde, 0xad};
  const std::string f =
      MessageDataFrame(0x04030201u, 0x0807060504030201ull, payload, sizeof payload);
  ASSERT_EQ(f.size(), 1u + 4u + 8u + sizeof payload);
  EXPECT_EQ(static_cast<uint8_t>(f[0]), 0x01);
  EXPECT_EQ(Le(f, 1, 4), 0x04030201u);
  EXPECT_EQ(Le(f, 5, 8), 0x0807060504030201ull);
  EXPECT_EQ(f.substr(13), std::string(reinterpret_cast<const char*>(payload), sizeof payload));
  EXPECT_EQ(MessageDataFrame(0, 0, nullptr, 0).size(), 13u);
}

TEST(FoxgloveProtocol, TimeFrameLayout) {
  const std::string f = TimeFrame(1'700'000'000'123'456'789ull);
  ASSERT_EQ(f.size(), 9u);
  EXPECT_EQ(static_cast<uint8_t>(f[0]), 0x02);
  EXPECT_EQ(Le(f, 1, 8), 1'700'000'000'123'456'789ull);
}

TEST(FoxgloveProtocol, ParsesSubscribeAndUnsubscribe) {
  ClientMessage m;
  std::string error;
  ASSERT_TRUE(ParseClientText(
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":4294967295,"channelId":5}]})",
      &m, &error))
      << error;
  EXPECT_EQ(m.op, ClientMessage::Op::kSubscribe);
  ASSERT_EQ(m.subscriptions.size(), 2u);
  EXPECT_EQ(m.subscriptions[0].id, 0u);
  EXPECT_EQ(m.subscriptions[0].channel_id, 3u);
  EXPECT_EQ(m.subscriptions[1].id, 4294967295u);
  EXPECT_EQ(m.subscriptions[1].channel_id, 5u);

  ASSERT_TRUE(ParseClientText(R"({"op":"unsubscribe","subscriptionIds":[0,1.0]})", &m, &error))
      << error;
  EXPECT_EQ(m.op, ClientMessage::Op::kUnsubscribe);
  EXPECT_EQ(m.ids, (std::vector<uint32_t>{0, 1}));
  EXPECT_TRUE(m.subscriptions.empty());  // the previous parse's content is gone
}

TEST(FoxgloveProtocol, ParsesClientAdvertiseAndUnadvertise) {
  ClientMessage m;
  std::string error;
  ASSERT_TRUE(ParseClientText(
      R"({"op":"advertise","channels":[
           {"id":1,"topic":"/cmd","encoding":"json","schemaName":"magpie.Cmd"},
           {"id":2,"topic":"/goal","encoding":"json","schemaName":"G","schema":"{}",
            "schemaEncoding":"jsonschema","extra":true}]})",
      &m, &error))
      << error;
  EXPECT_EQ(m.op, ClientMessage::Op::kAdvertise);
  ASSERT_EQ(m.channels.size(), 2u);
  EXPECT_EQ(m.channels[0].id, 1u);
  EXPECT_EQ(m.channels[0].topic, "/cmd");
  EXPECT_EQ(m.channels[0].encoding, "json");
  EXPECT_EQ(m.channels[0].schema_name, "magpie.Cmd");
  EXPECT_EQ(m.channels[0].schema, "");
  EXPECT_EQ(m.channels[1].schema, "{}");
  EXPECT_EQ(m.channels[1].schema_encoding, "jsonschema");

  ASSERT_TRUE(ParseClientText(R"({"op":"unadvertise","channelIds":[1,2]})", &m, &error));
  EXPECT_EQ(m.op, ClientMessage::Op::kUnadvertise);
  EXPECT_EQ(m.ids, (std::vector<uint32_t>{1, 2}));
}

TEST(FoxgloveProtocol, ParsesClientMessageData) {
  const uint8_t frame[] = {0x01, 0x2a, 0x00, 0x00, 0x01, '{', '}'};
  ClientMessage m;
  std::string error;
  ASSERT_TRUE(ParseClientBinary(frame, sizeof frame, &m, &error)) << error;
  EXPECT_EQ(m.op, ClientMessage::Op::kMessageData);
  EXPECT_EQ(m.channel_id, 0x0100002au);
  EXPECT_EQ(m.payload, frame + 5);
  EXPECT_EQ(m.payload_size, 2u);
  ASSERT_TRUE(ParseClientBinary(frame, 5, &m, &error));  // an empty payload is a payload
  EXPECT_EQ(m.payload_size, 0u);
}

// Each malformed message is rejected with an error holding every given fragment.
struct Malformed {
  std::string text;
  std::vector<std::string> fragments;
};

TEST(FoxgloveProtocol, MalformedTextMessagesNameTheFieldAndTheExpectedValue) {
  const std::vector<Malformed> cases = {
      {"", {"not valid JSON"}},
      {"{\"op\":", {"not valid JSON", "line 1"}},
      {"[1,2]", {"JSON object", "\"op\"", "[1,2]"}},
      {"{}", {"field \"op\" is missing", "\"subscribe\""}},
      {R"({"op":3})", {"field \"op\" must be a string", "got 3"}},
      {R"({"op":"subscrib"})", {"unknown op \"subscrib\"", "\"subscribe\", \"unsubscribe\""}},
      {R"({"op":"getParameters","parameterNames":[]})", {"op \"getParameters\" is not supported"}},
      {R"({"op":"subscribe"})", {"subscribe: field \"subscriptions\" is missing", "array"}},
      {R"({"op":"subscribe","subscriptions":{}})",
       {"field \"subscriptions\" must be an array of {id, channelId}, got {}"}},
      {R"({"op":"subscribe","subscriptions":[7]})",
       {"field \"subscriptions[0]\" must be an object", "got 7"}},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":2},{"id":2}]})",
       {"field \"subscriptions[1].channelId\" is missing", "unsigned 32-bit integer"}},
      {R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]})",
       {"field \"subscriptions[0].id\" must be an unsigned 32-bit integer, got -1"}},
      {R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":2}]})",
       {"\"subscriptions[0].id\"", "got 4294967296"}},
      {R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":2}]})",
       {"\"subscriptions[0].id\"", "got 1.5"}},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":"7"}]})",
       {"\"subscriptions[0].channelId\"", "got \"7\""}},
      {R"({"op":"unsubscribe","subscriptionIds":[1,null]})",
       {"unsubscribe: field \"subscriptionIds[1]\"", "got null"}},
      {R"({"op":"unsubscribe"})", {"field \"subscriptionIds\" is missing"}},
      {R"({"op":"advertise","channels":[{"id":1,"encoding":"json","schemaName":"x"}]})",
       {"advertise: field \"channels[0].topic\" is missing", "string"}},
      {R"({"op":"advertise","channels":[{"id":1,"topic":"/a","encoding":5,"schemaName":"x"}]})",
       {"field \"channels[0].encoding\" must be a string, got 5"}},
      {R"({"op":"advertise","channels":[{"id":1,"topic":"/a","encoding":"json"}]})",
       {"field \"channels[0].schemaName\" is missing"}},
      {R"({"op":"advertise","channels":[{"id":1,"topic":"/a","encoding":"json","schemaName":"x","schema":{}}]})",
       {"field \"channels[0].schema\" must be a string"}},
      {R"({"op":"unadvertise","channelIds":"1"})",
       {"unadvertise: field \"channelIds\" must be an array", "got \"1\""}},
  };
  for (const auto& c : cases) {
    ClientMessage m;
    std::string error;
    EXPECT_FALSE(ParseClientText(c.text, &m, &error)) << c.text;
    for (const auto& f : c.fragments) {
      EXPECT_NE(error.find(f), std::string::npos)
          << c.text << "\n  error: " << error << "\n  missing: " << f;
    }
  }
}

TEST(FoxgloveProtocol, MalformedBinaryMessagesSayWhatWasExpected) {
  ClientMessage m;
  std::string error;
  EXPECT_FALSE(ParseClientBinary(nullptr, 0, &m, &error));
  EXPECT_NE(error.find("empty binary message"), std::string::npos) << error;
  const uint8_t service_call[] = {0x02, 0, 0, 0, 0};
  EXPECT_FALSE(ParseClientBinary(service_call, sizeof service_call, &m, &error));
  EXPECT_NE(error.find("0x02 (Service Call Request) is not supported"), std::string::npos) << error;
  const uint8_t unknown[] = {0x7f, 0, 0, 0, 0};
  EXPECT_FALSE(ParseClientBinary(unknown, sizeof unknown, &m, &error));
  EXPECT_NE(error.find("unknown binary opcode 0x7f (expected 0x01"), std::string::npos) << error;
  const uint8_t short_frame[] = {0x01, 1, 0};
  EXPECT_FALSE(ParseClientBinary(short_frame, sizeof short_frame, &m, &error));
  EXPECT_NE(error.find("3 bytes, expected at least 5"), std::string::npos) << error;
}

TEST(FoxgloveProtocol, DeepNestingIsRefusedBeforeParsing) {
  ClientMessage m;
  std::string error;
  const std::string deep = std::string(1'000'000, '[') + std::string(1'000'000, ']');
  EXPECT_FALSE(ParseClientText(deep, &m, &error));
  EXPECT_NE(error.find("more than 32 levels deep"), std::string::npos) << error;
  // Brackets inside strings do not count.
  const std::string in_string = R"({"op":"advertise","channels":[{"id":1,"topic":")" +
                                std::string(100, '[') +
                                R"(\\","encoding":"json","schemaName":"x"}]})";
  ASSERT_TRUE(ParseClientText(in_string, &m, &error)) << error;
  EXPECT_EQ(m.channels.at(0).topic, std::string(100, '[') + "\\");
}

TEST(FoxgloveProtocol, GarbageNeverThrowsOrCrashes) {
  std::mt19937 rng(20240611);
  const std::vector<std::string> valid = {
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3}]})",
      R"({"op":"unsubscribe","subscriptionIds":[0]})",
      R"({"op":"advertise","channels":[{"id":1,"topic":"/c","encoding":"json","schemaName":"x"}]})",
      R"({"op":"unadvertise","channelIds":[1]})",
  };
  size_t accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string text;
    const int kind = i % 4;
    if (kind == 0) {  // random bytes
      text.resize(rng() % 64);
      for (auto& ch : text) ch = static_cast<char>(rng());
    } else if (kind == 1) {  // a valid message cut anywhere
      const std::string& v = valid[rng() % valid.size()];
      text = v.substr(0, rng() % (v.size() + 1));
    } else if (kind == 2) {  // a valid message with a few bytes flipped
      text = valid[rng() % valid.size()];
      for (int k = 0; k < 3; ++k) text[rng() % text.size()] = static_cast<char>(rng());
    } else {  // deep nesting
      const size_t depth = 1 + rng() % 5000;
      text = std::string(depth, '[') + std::string(depth, ']');
    }
    ClientMessage m;
    std::string error;
    bool ok = false;
    ASSERT_NO_THROW(ok = ParseClientText(text, &m, &error));
    if (ok) {
      ++accepted;
    } else {
      EXPECT_FALSE(error.empty()) << text;
    }
    const auto* bytes = reinterpret_cast<const uint8_t*>(text.data());
    ASSERT_NO_THROW(ok = ParseClientBinary(bytes, text.size(), &m, &error));
    if (ok) {
      EXPECT_LE(m.payload_size, text.size());
    }
  }
  EXPECT_GT(accepted, 0u);  // the cut-anywhere inputs include the whole messages
}

}  // namespace
}  // namespace magpie::foxglove
