// SampleCheck: what a receiver accepts from the wire. Every type of idl/ passes as our generated
// code writes it; a bound, a key length, a boolean, an enum or a float out of range fails with
// the field named; a cut or garbled sample fails without a read past its end.
#include "magpie/cdr/sample_check.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "cdr_test_util.hpp"
#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "magpie_msgs/msg/position_reference.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace magpie::cdr {
namespace {

SampleCheck CompiledFor(const std::string& dds_type, const CheckOptions& options = {}) {
  SampleCheck check;
  const auto* schema = magpie::msgs::FindSchema(dds_type);
  EXPECT_NE(schema, nullptr) << dds_type;
  if (schema == nullptr) return check;
  IdlTypes types;
  std::string error;
  EXPECT_TRUE(types.Parse(schema->ros2idl, &error)) << error;
  EXPECT_TRUE(check.Compile(types, schema->name, options, &error)) << error;
  return check;
}

// Checks an exactly sized copy: a read past the end is a read past the allocation.
bool Passes(const SampleCheck& check, const Bytes& bytes, std::string* why = nullptr) {
  const Bytes copy(bytes);
  std::string local;
  return check.Check(copy.data(), copy.size(), why ? why : &local);
}

TEST(SampleCheck, EveryTypeOfIdlPassesAsOurGeneratedCodeWritesIt) {
  int checked = 0;
  for (const auto& schema : magpie::msgs::AllSchemas()) {
    auto type = magpie::msgs::CreateTypeSupport(schema.dds_type);
    ASSERT_NE(type, nullptr) << schema.dds_type;
    void* data = type->createData();
    eprosima::fastrtps::rtps::SerializedPayload_t payload(type->getSerializedSizeProvider(data)());
    ASSERT_TRUE(type->serialize(data, &payload)) << schema.dds_type;
    const SampleCheck check = CompiledFor(schema.dds_type);
    std::string why;
    EXPECT_TRUE(Passes(check, Bytes(payload.data, payload.data + payload.length), &why))
        << schema.dds_type << ": " << why;
    type->deleteData(data);
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

TEST(SampleCheck, ASequenceOverItsBoundFailsNamingTheField) {
  const SampleCheck check = CompiledFor("magpie_msgs::msg::dds_::ObjectTracks_");
  magpie_msgs::msg::ObjectTracks m;
  m.tracks().resize(64);
  EXPECT_TRUE(Passes(check, Serialize(m)));
  m.tracks().resize(65);  // the generated code writes it: it does not enforce the bound
  std::string why;
  EXPECT_FALSE(Passes(check, Serialize(m), &why));
  EXPECT_EQ(why, "field tracks has 65 elements, more than its bound 64");
  m.tracks().resize(100000);
  EXPECT_FALSE(Passes(check, Serialize(m), &why));
  EXPECT_EQ(why, "field tracks has 100000 elements, more than its bound 64");
}

TEST(SampleCheck, AKeyStringLongerThanAKeyMayHoldFails) {
  const SampleCheck check = CompiledFor("magpie_msgs::msg::dds_::AgentState_");
  magpie_msgs::msg::AgentState m;
  m.agent_id(std::string(255, 'a'));
  EXPECT_TRUE(Passes(check, Serialize(m)));
  m.agent_id(std::string(400, 'a'));
  std::string why;
  EXPECT_FALSE(Passes(check, Serialize(m), &why));
  EXPECT_EQ(why, "field agent_id (a key) has 400 characters, more than the 255 a key may hold");
  CheckOptions no_limit;
  no_limit.key_string_limit = 0;
  EXPECT_TRUE(Passes(CompiledFor("magpie_msgs::msg::dds_::AgentState_", no_limit), Serialize(m)));
}

TEST(SampleCheck, NonFiniteFloatsFailWithTheirPathUnlessAllowed) {
  const SampleCheck check = CompiledFor("nav_msgs::msg::dds_::Odometry_");
  nav_msgs::msg::Odometry m;
  m.header().frame_id("world");
  EXPECT_TRUE(Passes(check, Serialize(m)));
  std::string why;
  m.pose().pose().position().x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(Passes(check, Serialize(m), &why));
  EXPECT_EQ(why, "field pose.pose.position.x is nan");
  m.pose().pose().position().x(0.0);
  m.twist().covariance()[5] = -std::numeric_limits<double>::infinity();
  EXPECT_FALSE(Passes(check, Serialize(m), &why));
  EXPECT_EQ(why, "field twist.covariance[5] is infinite");
  CheckOptions allow;
  allow.finite_floats = false;
  EXPECT_TRUE(Passes(CompiledFor("nav_msgs::msg::dds_::Odometry_", allow), Serialize(m)));

  const SampleCheck tracks = CompiledFor("magpie_msgs::msg::dds_::ObjectTracks_");
  magpie_msgs::msg::ObjectTracks t;
  t.tracks().resize(5);
  t.tracks()[3].position().y(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(Passes(tracks, Serialize(t), &why));
  EXPECT_EQ(why, "field tracks[3].position.y is nan");
}

TEST(SampleCheck, AnImageIsCheckedWithoutVisitingItsPixels) {
  const SampleCheck check = CompiledFor("sensor_msgs::msg::dds_::Image_");
  sensor_msgs::msg::Image m;
  m.width(2048);
  m.height(1536);
  m.encoding("mono8");
  m.step(2048);
  m.data().assign(2048 * 1536, 0xff);
  Bytes bytes = Serialize(m);
  EXPECT_TRUE(Passes(check, bytes));
  bytes.resize(bytes.size() - 1);
  std::string why;
  EXPECT_FALSE(Passes(check, bytes, &why));
  EXPECT_NE(why.find("field data is cut"), std::string::npos) << why;
}

TEST(SampleCheck, EveryCutOfASampleFailsAndNoneReadsPastItsEnd) {
  const SampleCheck check = CompiledFor("magpie_msgs::msg::dds_::PositionReference_");
  magpie_msgs::msg::PositionReference m;
  m.header().frame_id("world");
  m.trajectory().resize(3);
  const Bytes full = Serialize(m);
  ASSERT_TRUE(Passes(check, full));
  for (size_t n = 0; n < full.size(); ++n) {
    const Bytes cut(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n));
    std::string why;
    EXPECT_FALSE(Passes(check, cut, &why)) << n;
    EXPECT_FALSE(why.empty()) << n;
  }
}

// A hand-written schema for what our idl/ does not use: bounded strings, enums, booleans, both
// byte orders.
const char* const kIdl = R"(module t { module msg {
  enum Color { RED, GREEN, BLUE };
  struct S {
    string<8> name;
    Color c;
    boolean flags[2];
    sequence<float, 4> xs;
  };
}; };
)";

Bytes Sample(bool little, const std::string& name, uint32_t color, uint8_t flag, float x) {
  CdrWriter w(little);
  w.String(name);
  w.Put<uint32_t>(color);
  w.Put<uint8_t>(1).Put<uint8_t>(flag);
  w.Put<uint32_t>(2).Put<float>(0.5f).Put<float>(x);
  return w.bytes();
}

TEST(SampleCheck, BoundedStringsEnumsAndBooleansInBothByteOrders) {
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse(kIdl, &error)) << error;
  SampleCheck check;
  ASSERT_TRUE(check.Compile(types, "t/msg/S", {}, &error)) << error;
  std::string why;
  for (bool little : {true, false}) {
    SCOPED_TRACE(little ? "little endian" : "big endian");
    EXPECT_TRUE(Passes(check, Sample(little, "abcdefgh", 2, 1, 1.0f), &why)) << why;
    EXPECT_FALSE(Passes(check, Sample(little, "abcdefghi", 2, 1, 1.0f), &why));
    EXPECT_EQ(why, "field name has 9 characters, more than its bound 8");
    EXPECT_FALSE(Passes(check, Sample(little, "a", 3, 1, 1.0f), &why));
    EXPECT_EQ(why, "field c is 3, not one of its 3 enumerators");
    EXPECT_FALSE(Passes(check, Sample(little, "a", 0, 2, 1.0f), &why));
    EXPECT_EQ(why, "field flags[1] is 2, not a boolean (0 or 1)");
    EXPECT_FALSE(Passes(check, Sample(little, "a", 0, 0, std::nanf("")), &why));
    EXPECT_EQ(why, "field xs[1] is nan");
  }
  Bytes not_cdr = Sample(true, "a", 0, 0, 1.0f);
  not_cdr[1] = 0x07;
  EXPECT_FALSE(Passes(check, not_cdr, &why));
  EXPECT_EQ(why, "encapsulation 0 7 is not classic CDR (00 00 or 00 01)");
  EXPECT_FALSE(check.Compile(types, "t/msg/Nope", {}, &error));
  EXPECT_EQ(error, "unknown type 't/msg/Nope'");
}

TEST(SampleCheck, RandomMutationsNeverReadOutsideTheSample) {
  const SampleCheck check = CompiledFor("magpie_msgs::msg::dds_::ObjectTracks_");
  magpie_msgs::msg::ObjectTracks m;
  m.header().frame_id("world");
  m.tracks().resize(4);
  for (auto& t : m.tracks()) t.color("red");
  const Bytes base = Serialize(m);
  std::mt19937 rng(7);
  int failed = 0;
  for (int i = 0; i < 20000; ++i) {
    Bytes b = base;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) b[4 + rng() % (b.size() - 4)] = static_cast<uint8_t>(rng());
    b.resize(rng() % 5 == 0 ? rng() % b.size() : b.size());
    if (!Passes(check, b)) ++failed;
  }
  EXPECT_GT(failed, 0);
}

}  // namespace
}  // namespace magpie::cdr
