// CdrPrinter: samples serialized by our fastddsgen types (the bytes a Fast DDS 2.9 DataWriter
// sends) printed from the types' ros2idl schema texts alone (magpie/msgs/schemas.hpp), exact
// lines for nested structs, fixed arrays, sequences of structs (bounded and not), big byte
// sequences; --field selection; every truncation of a sample and mutated samples give an error,
// never a crash; big-endian and hand-written IDL (typedef, enum, const bounds, nested arrays);
// schema parse errors.
#include "magpie/cdr/cdr_printer.hpp"

#include "cdr_test_util.hpp"

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "magpie_msgs/msg/position_reference.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/camera_info.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace magpie::cdr {
namespace {

struct Printed {
  bool ok = false;
  std::string text;
  std::string error;
};

// Prints `bytes` as `dds_type` from its schema text.
Printed Print(const std::string& dds_type, const Bytes& bytes, const PrintOptions& options = {}) {
  Printed p;
  const auto* schema = magpie::msgs::FindSchema(dds_type);
  if (!schema) {
    p.error = "no schema for " + dds_type;
    return p;
  }
  IdlTypes types;
  if (!types.Parse(schema->ros2idl, &p.error)) return p;
  // Exactly sized copy: a read past the end is a read past the allocation.
  const Bytes copy(bytes);
  p.ok = PrintCdr(types, schema->name, copy.data(), copy.size(), options, &p.text, &p.error);
  return p;
}

PrintOptions Field(const std::string& field) {
  PrintOptions o;
  o.field = field;
  return o;
}

// A sample of `dds_type` cut at every length: each is an error naming the end, none crashes.
void ExpectEveryTruncationFails(const std::string& dds_type, const Bytes& bytes) {
  const auto* schema = magpie::msgs::FindSchema(dds_type);
  ASSERT_NE(schema, nullptr) << dds_type;
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse(schema->ros2idl, &error)) << error;
  for (size_t len = 0; len < bytes.size(); ++len) {
    const Bytes cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(len));
    std::string text;
    error.clear();
    EXPECT_FALSE(PrintCdr(types, schema->name, cut.data(), cut.size(), {}, &text, &error))
        << dds_type << " cut at " << len << " of " << bytes.size() << ":\n" << text;
    const std::string expected = "sample ends at byte " + std::to_string(len) + " inside ";
    EXPECT_EQ(error.rfind(expected, 0), 0u) << dds_type << " cut at " << len << ": " << error;
  }
  std::string text;
  EXPECT_TRUE(PrintCdr(types, schema->name, bytes.data(), bytes.size(), {}, &text, &error))
      << dds_type << ": " << error;
}

nav_msgs::msg::Odometry MakeOdometry() {  // as test/interop/dump_cdr.cpp
  nav_msgs::msg::Odometry odom;
  odom.header().stamp().sec(1234);
  odom.header().stamp().nanosec(500000000);
  odom.header().frame_id("world");
  odom.child_frame_id("mav1/base_link");
  odom.pose().pose().position().x(12.5);
  odom.pose().pose().position().y(-3.25);
  odom.pose().pose().position().z(8.0);
  odom.pose().pose().orientation().z(0.70710678);
  odom.pose().pose().orientation().w(0.70710678);
  for (int i = 0; i < 36; ++i) odom.pose().covariance()[i] = i * 0.5;
  odom.twist().twist().linear().x(0.1 + 0.2);
  odom.twist().twist().angular().z(-0.25);
  odom.twist().covariance()[35] = 1e-300;
  return odom;
}

const char* const kOdometryText = R"(header:
  stamp:
    sec: 1234
    nanosec: 500000000
  frame_id: "world"
child_frame_id: "mav1/base_link"
pose:
  pose:
    position:
      x: 12.5
      y: -3.25
      z: 8.0
    orientation:
      x: 0.0
      y: 0.0
      z: 0.70710678
      w: 0.70710678
  covariance: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, ... (20 more)]
twist:
  twist:
    linear:
      x: 0.30000000000000004
      y: 0.0
      z: 0.0
    angular:
      x: 0.0
      y: 0.0
      z: -0.25
  covariance: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, ... (20 more)]
)";

TEST(CdrPrinter, OdometryPrintsEveryField) {
  auto odom = MakeOdometry();
  const Printed p = Print("nav_msgs::msg::dds_::Odometry_", Serialize(odom));
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, kOdometryText);
}

TEST(CdrPrinter, WholeArraysWithoutALimitAndRootByAnyName) {
  auto odom = MakeOdometry();
  const Bytes bytes = Serialize(odom);
  PrintOptions all;
  all.max_array_items = 0;
  const Printed p = Print("nav_msgs::msg::dds_::Odometry_", bytes, all);
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_NE(
      p.text.find("  covariance: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, "
                  "5.5, 6.0, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0, 9.5, 10.0, 10.5, 11.0, 11.5, "
                  "12.0, 12.5, 13.0, 13.5, 14.0, 14.5, 15.0, 15.5, 16.0, 16.5, 17.0, 17.5]\n"),
      std::string::npos)
      << p.text;
  EXPECT_NE(p.text.find(", 0.0, 1e-300]\n"), std::string::npos) << p.text;

  const auto* schema = magpie::msgs::FindSchema("nav_msgs::msg::dds_::Odometry_");
  ASSERT_NE(schema, nullptr);
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse(schema->ros2idl, &error)) << error;
  ASSERT_FALSE(types.Structs().empty());
  EXPECT_EQ(types.Structs().front()->name, "nav_msgs::msg::Odometry");
  for (const char* name : {"nav_msgs/msg/Odometry", "nav_msgs::msg::Odometry",
                           "::nav_msgs::msg::Odometry", "nav_msgs::msg::dds_::Odometry_"}) {
    std::string text;
    EXPECT_TRUE(PrintCdr(types, name, bytes.data(), bytes.size(), {}, &text, &error)) << name;
    EXPECT_EQ(text, kOdometryText) << name;
  }
  std::string text;
  EXPECT_FALSE(PrintCdr(types, "nav_msgs/msg/Odometri", bytes.data(), bytes.size(), {}, &text,
                        &error));
  EXPECT_EQ(error.rfind("unknown type 'nav_msgs/msg/Odometri' (the schema defines "
                        "nav_msgs::msg::Odometry, ",
                        0),
            0u)
      << error;
}

TEST(CdrPrinter, AgentStatePrintsEveryField) {
  magpie_msgs::msg::AgentState state;
  state.agent_id("mav2");
  state.header().stamp().sec(99);
  state.header().stamp().nanosec(7);
  state.header().frame_id("world");
  state.position().x(45.0);
  state.position().y(30.5);
  state.position().z(8.0);
  state.velocity().x(-2.0);
  state.yaw(1.5);
  state.position_stddev(0.03);
  state.mode(3);
  state.estimator_health(1);
  state.battery_voltage(23.5f);
  state.battery_percentage(0.1f);
  state.has_claim(true);
  state.claim_position().x(47.5);
  state.claim_position().y(12.0);
  state.claim_color("gr\"e\\en\n");
  state.claim_priority(4.25);
  state.claim_carrying(false);
  state.priority(-2);
  state.team_index(-1);
  state.sweep_next_index(4000000000u);
  state.sweep_waypoints(12);
  state.sweep_end_index(10);
  state.helping(true);
  state.help_region(2);
  state.help_begin_index(6);
  state.help_next_index(7);
  state.help_begin_fraction(0.5f);
  state.sweep_end_fraction(0.25f);
  const Printed p = Print("magpie_msgs::msg::dds_::AgentState_", Serialize(state));
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, R"(agent_id: "mav2"
header:
  stamp:
    sec: 99
    nanosec: 7
  frame_id: "world"
position:
  x: 45.0
  y: 30.5
  z: 8.0
velocity:
  x: -2.0
  y: 0.0
  z: 0.0
yaw: 1.5
position_stddev: 0.03
mode: 3
estimator_health: 1
battery_voltage: 23.5
battery_percentage: 0.1
has_claim: true
claim_position:
  x: 47.5
  y: 12.0
  z: 0.0
claim_color: "gr\"e\\en\n"
claim_priority: 4.25
claim_carrying: false
priority: -2
team_index: -1
sweep_next_index: 4000000000
sweep_waypoints: 12
sweep_end_index: 10
helping: true
help_region: 2
help_begin_index: 6
help_next_index: 7
help_begin_fraction: 0.5
sweep_end_fraction: 0.25
)");
}

magpie_msgs::msg::ObjectTracks MakeTracks(int n) {  // as test/interop/dump_cdr.cpp
  magpie_msgs::msg::ObjectTracks tracks;
  tracks.header().stamp().sec(5);
  tracks.header().frame_id("world");
  for (int k = 0; k < n; ++k) {
    magpie_msgs::msg::ObjectTrack t;
    t.id(10 + k);
    t.color(k % 2 ? "yellow" : "red");
    t.confirmed(k == 0);
    t.position().x(1.0 + k);
    t.position().y(2.0 + k);
    t.velocity().x(0.28 * k);
    for (int i = 0; i < 9; ++i) t.position_covariance()[i] = (i % 4 == 0) ? 0.01 * (k + 1) : 0.0;
    t.hits(3 + k);
    t.time_since_update(0.1 * k);
    tracks.tracks().push_back(t);
  }
  return tracks;
}

TEST(CdrPrinter, ObjectTracksPrintsSequenceOfStructsAsItems) {
  auto tracks = MakeTracks(2);
  const Printed p = Print("magpie_msgs::msg::dds_::ObjectTracks_", Serialize(tracks));
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, R"(header:
  stamp:
    sec: 5
    nanosec: 0
  frame_id: "world"
tracks:
- id: 10
  color: "red"
  confirmed: true
  position:
    x: 1.0
    y: 2.0
    z: 0.0
  velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  position_covariance: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01]
  hits: 3
  time_since_update: 0.0
- id: 11
  color: "yellow"
  confirmed: false
  position:
    x: 2.0
    y: 3.0
    z: 0.0
  velocity:
    x: 0.28
    y: 0.0
    z: 0.0
  position_covariance: [0.02, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.02]
  hits: 4
  time_since_update: 0.1
)");

  auto none = MakeTracks(0);
  const Printed empty = Print("magpie_msgs::msg::dds_::ObjectTracks_", Serialize(none));
  ASSERT_TRUE(empty.ok) << empty.error;
  EXPECT_EQ(empty.text, R"(header:
  stamp:
    sec: 5
    nanosec: 0
  frame_id: "world"
tracks: []
)");
}

TEST(CdrPrinter, LongSequenceOfStructsPrintsTheFirstItems) {
  auto tracks = MakeTracks(20);
  const Bytes bytes = Serialize(tracks);
  PrintOptions three;
  three.max_array_items = 3;
  const Printed p = Print("magpie_msgs::msg::dds_::ObjectTracks_", bytes, three);
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_NE(p.text.find("- id: 12\n"), std::string::npos) << p.text;
  EXPECT_EQ(p.text.find("- id: 13\n"), std::string::npos) << p.text;
  EXPECT_NE(p.text.find("  position_covariance: [0.03, 0.0, 0.0, ... (6 more)]\n"
                        "  hits: 5\n"
                        "  time_since_update: 0.2\n"
                        "- ... (17 more)\n"),
            std::string::npos)
      << p.text;
  EXPECT_EQ(p.text.substr(p.text.size() - 16), "- ... (17 more)\n");

  const Printed all = Print("magpie_msgs::msg::dds_::ObjectTracks_", bytes);  // 16 of 20
  ASSERT_TRUE(all.ok) << all.error;
  EXPECT_NE(all.text.find("- id: 25\n"), std::string::npos);
  EXPECT_EQ(all.text.find("- id: 26\n"), std::string::npos);
  EXPECT_NE(all.text.find("- ... (4 more)\n"), std::string::npos);
}

TEST(CdrPrinter, ImageDataPrintsAsAByteCount) {
  sensor_msgs::msg::Image image;
  image.header().stamp().sec(10);
  image.header().stamp().nanosec(20);
  image.header().frame_id("mav1/camera");
  image.height(480);
  image.width(640);
  image.encoding("rgb8");
  image.step(1920);
  image.data().assign(480 * 1920, 0);
  for (size_t i = 0; i < image.data().size(); ++i) image.data()[i] = static_cast<uint8_t>(i);
  const Bytes bytes = Serialize(image);
  const Printed p = Print("sensor_msgs::msg::dds_::Image_", bytes);
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, R"(header:
  stamp:
    sec: 10
    nanosec: 20
  frame_id: "mav1/camera"
height: 480
width: 640
encoding: "rgb8"
is_bigendian: 0
step: 1920
data: <921600 bytes>
)");
  const Printed pixel = Print("sensor_msgs::msg::dds_::Image_", bytes, Field("data[921599]"));
  ASSERT_TRUE(pixel.ok) << pixel.error;
  EXPECT_EQ(pixel.text, "255\n");

  // Up to max_array_items bytes print as numbers.
  image.height(1);
  image.width(2);
  image.step(6);
  image.data() = {0, 1, 2, 253, 254, 255};
  const Printed small = Print("sensor_msgs::msg::dds_::Image_", Serialize(image));
  ASSERT_TRUE(small.ok) << small.error;
  EXPECT_NE(small.text.find("\ndata: [0, 1, 2, 253, 254, 255]\n"), std::string::npos) << small.text;
  PrintOptions five;
  five.max_array_items = 5;
  const Printed cut = Print("sensor_msgs::msg::dds_::Image_", Serialize(image), five);
  ASSERT_TRUE(cut.ok) << cut.error;
  EXPECT_NE(cut.text.find("\ndata: <6 bytes>\n"), std::string::npos) << cut.text;
}

TEST(CdrPrinter, CameraInfoFixedArraysAndNestedStruct) {
  sensor_msgs::msg::CameraInfo info;
  info.header().stamp().sec(1);
  info.header().frame_id("mav1/camera");
  info.height(480);
  info.width(640);
  info.distortion_model("plumb_bob");
  info.d() = {-0.1, 0.01, 0.0, 0.0, 1e-7};
  info.k() = {500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0};
  info.r() = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.p() = {500.0, 0.0, 320.0, 0.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0};
  info.binning_x(2);
  info.roi().width(100);
  info.roi().do_rectify(true);
  const Printed p = Print("sensor_msgs::msg::dds_::CameraInfo_", Serialize(info));
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, R"(header:
  stamp:
    sec: 1
    nanosec: 0
  frame_id: "mav1/camera"
height: 480
width: 640
distortion_model: "plumb_bob"
d: [-0.1, 0.01, 0.0, 0.0, 1e-07]
k: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
p: [500.0, 0.0, 320.0, 0.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 2
binning_y: 0
roi:
  x_offset: 0
  y_offset: 0
  height: 0
  width: 100
  do_rectify: true
)");
}

magpie_msgs::msg::PositionReference MakeReference(int points) {
  magpie_msgs::msg::PositionReference ref;
  ref.header().stamp().sec(3);
  ref.header().frame_id("world");
  ref.position().x(1.0);
  ref.position().y(2.0);
  ref.position().z(3.0);
  ref.yaw(0.5);
  ref.max_speed(2.0);
  for (int i = 0; i < points; ++i) {
    magpie_msgs::msg::PositionReferencePoint pt;
    pt.time_from_start(0.25 * i);
    pt.position().x(1.0 + i);
    pt.position().z(3.0);
    pt.velocity().x(4.0);
    pt.yaw(0.5);
    ref.trajectory().push_back(pt);
  }
  return ref;
}

TEST(CdrPrinter, PositionReferenceBoundedSequenceOfStructs) {
  auto ref = MakeReference(2);
  const Printed p = Print("magpie_msgs::msg::dds_::PositionReference_", Serialize(ref));
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.text, R"(header:
  stamp:
    sec: 3
    nanosec: 0
  frame_id: "world"
position:
  x: 1.0
  y: 2.0
  z: 3.0
velocity:
  x: 0.0
  y: 0.0
  z: 0.0
yaw: 0.5
max_speed: 2.0
trajectory:
- time_from_start: 0.0
  position:
    x: 1.0
    y: 0.0
    z: 3.0
  velocity:
    x: 4.0
    y: 0.0
    z: 0.0
  yaw: 0.5
- time_from_start: 0.25
  position:
    x: 2.0
    y: 0.0
    z: 3.0
  velocity:
    x: 4.0
    y: 0.0
    z: 0.0
  yaw: 0.5
)");

  // The trajectory count is the last 4 bytes of a sample without points.
  auto empty = MakeReference(0);
  Bytes bytes = Serialize(empty);
  ASSERT_GE(bytes.size(), 8u);
  const size_t at = bytes.size() - 4;
  ASSERT_EQ(bytes[at] | bytes[at + 1] | bytes[at + 2] | bytes[at + 3], 0);
  bytes[at] = 101;
  Printed over = Print("magpie_msgs::msg::dds_::PositionReference_", bytes);
  EXPECT_FALSE(over.ok);
  EXPECT_EQ(over.error, "field trajectory has 101 elements, more than its bound 100 (byte " +
                            std::to_string(at) + ")");
  bytes[at] = 2;
  Printed missing = Print("magpie_msgs::msg::dds_::PositionReference_", bytes);
  EXPECT_FALSE(missing.ok);
  EXPECT_EQ(missing.error, "sample ends at byte " + std::to_string(bytes.size()) +
                               " inside field trajectory (2 elements of at least 64 bytes from "
                               "byte " + std::to_string(bytes.size()) + ")");
}

TEST(CdrPrinter, FieldSelectionPrintsOnlyThatField) {
  auto odom = MakeOdometry();
  const Bytes odom_bytes = Serialize(odom);
  const std::string odom_type = "nav_msgs::msg::dds_::Odometry_";
  struct Case {
    const char* field;
    const char* text;
  };
  const Case odom_cases[] = {
      {"header.frame_id", "\"world\"\n"},
      {"child_frame_id", "\"mav1/base_link\"\n"},
      {"header.stamp", "sec: 1234\nnanosec: 500000000\n"},
      {"pose.pose.position", "x: 12.5\ny: -3.25\nz: 8.0\n"},
      {"pose.pose.orientation.w", "0.70710678\n"},
      {"pose.covariance[3]", "1.5\n"},
      {"twist.covariance[35]", "1e-300\n"},
      {"twist.twist", "linear:\n  x: 0.30000000000000004\n  y: 0.0\n  z: 0.0\n"
                      "angular:\n  x: 0.0\n  y: 0.0\n  z: -0.25\n"},
  };
  for (const Case& c : odom_cases) {
    const Printed p = Print(odom_type, odom_bytes, Field(c.field));
    ASSERT_TRUE(p.ok) << c.field << ": " << p.error;
    EXPECT_EQ(p.text, c.text) << c.field;
  }

  auto tracks = MakeTracks(3);
  const Bytes track_bytes = Serialize(tracks);
  const std::string tracks_type = "magpie_msgs::msg::dds_::ObjectTracks_";
  const Case track_cases[] = {
      {"tracks[1].color", "\"yellow\"\n"},
      {"tracks[2].position_covariance[8]", "0.03\n"},
      {"tracks[0].position_covariance", "[0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01]\n"},
      {"tracks[1].position", "x: 2.0\ny: 3.0\nz: 0.0\n"},
      {"tracks[2]", "id: 12\ncolor: \"red\"\nconfirmed: false\nposition:\n  x: 3.0\n  y: 4.0\n"
                    "  z: 0.0\nvelocity:\n  x: 0.56\n  y: 0.0\n  z: 0.0\n"
                    "position_covariance: [0.03, 0.0, 0.0, 0.0, 0.03, 0.0, 0.0, 0.0, 0.03]\n"
                    "hits: 5\ntime_since_update: 0.2\n"},
  };
  for (const Case& c : track_cases) {
    const Printed p = Print(tracks_type, track_bytes, Field(c.field));
    ASSERT_TRUE(p.ok) << c.field << ": " << p.error;
    EXPECT_EQ(p.text, c.text) << c.field;
  }
  PrintOptions two = Field("tracks");
  two.max_array_items = 2;
  const Printed list = Print(tracks_type, track_bytes, two);
  ASSERT_TRUE(list.ok) << list.error;
  EXPECT_EQ(list.text.rfind("- id: 10\n  color: \"red\"\n", 0), 0u) << list.text;
  EXPECT_NE(list.text.find("\n- id: 11\n"), std::string::npos) << list.text;
  EXPECT_EQ(list.text.substr(list.text.size() - 15), "- ... (1 more)\n");
}

TEST(CdrPrinter, BadFieldSelectionsAreErrors) {
  auto tracks = MakeTracks(2);
  const Bytes bytes = Serialize(tracks);
  const std::string type = "magpie_msgs::msg::dds_::ObjectTracks_";
  struct Case {
    const char* field;
    const char* error;
  };
  const Case cases[] = {
      {"header.nope", "field 'header.nope': no field 'nope' in header (std_msgs::msg::Header: "
                      "stamp, frame_id)"},
      {"nope", "field 'nope': no field 'nope' in magpie_msgs::msg::ObjectTracks "
               "(magpie_msgs::msg::ObjectTracks: header, tracks)"},
      {"tracks.color", "field 'tracks.color': tracks is a sequence<magpie_msgs::msg::ObjectTrack, "
                       "64>, it has no field 'color' (select an element first: tracks[0].color)"},
      {"header[0]", "field 'header[0]': header is a std_msgs::msg::Header, not an array or "
                    "sequence"},
      {"header.frame_id.x", "field 'header.frame_id.x': header.frame_id is a string, it has no "
                            "field 'x'"},
      {"tracks[0].position_covariance[9]", "field 'tracks[0].position_covariance[9]': index 9 out "
                                           "of range, tracks[0].position_covariance has 9 "
                                           "elements"},
      {"tracks[2].id", "field 'tracks[2].id': index 2 out of range, tracks has 2 elements"},
      {"header..stamp", "field 'header..stamp': expected a field name at character 8"},
      {"header.", "field 'header.': expected a field name at character 8"},
      {"tracks[x]", "field 'tracks[x]': expected an index and ']' at character 8"},
      {"tracks]", "field 'tracks]': expected '.' or '[' at character 7"},
  };
  for (const Case& c : cases) {
    const Printed p = Print(type, bytes, Field(c.field));
    EXPECT_FALSE(p.ok) << c.field;
    EXPECT_EQ(p.error, c.error) << c.field;
  }
}

TEST(CdrPrinter, TruncatedSamplesAreErrorsAtEveryLength) {
  auto odom = MakeOdometry();
  const Bytes odom_bytes = Serialize(odom);
  ExpectEveryTruncationFails("nav_msgs::msg::dds_::Odometry_", odom_bytes);
  auto tracks = MakeTracks(3);
  ExpectEveryTruncationFails("magpie_msgs::msg::dds_::ObjectTracks_", Serialize(tracks));
  auto ref = MakeReference(2);
  ExpectEveryTruncationFails("magpie_msgs::msg::dds_::PositionReference_", Serialize(ref));

  const auto error_at = [&](size_t len) {
    return Print("nav_msgs::msg::dds_::Odometry_",
                 Bytes(odom_bytes.begin(), odom_bytes.begin() + static_cast<std::ptrdiff_t>(len)))
        .error;
  };
  EXPECT_EQ(error_at(2), "sample ends at byte 2 inside the encapsulation header (4 bytes)");
  EXPECT_EQ(error_at(4), "sample ends at byte 4 inside field header.stamp.sec (needs 4 bytes at "
                         "byte 4)");
  EXPECT_EQ(error_at(14), "sample ends at byte 14 inside field header.frame_id (needs 4 bytes at "
                          "byte 12)");
  EXPECT_EQ(error_at(18), "sample ends at byte 18 inside field header.frame_id (string of 6 "
                          "bytes at byte 16)");
  // child_frame_id "mav1/base_link" ends at byte 43; position.x is aligned to byte 44.
  EXPECT_EQ(error_at(43), "sample ends at byte 43 inside field pose.pose.position.x (needs 8 "
                          "bytes at byte 44)");
  EXPECT_EQ(error_at(100), "sample ends at byte 100 inside field pose.covariance (36 elements of "
                           "at least 8 bytes from byte 100)");
}

TEST(CdrPrinter, EveryTypeDefaultSamplePrintsAndEveryTruncationFails) {
  ASSERT_GE(magpie::msgs::AllSchemas().size(), 30u);
  for (const auto& schema : magpie::msgs::AllSchemas()) {
    auto type = magpie::msgs::CreateTypeSupport(schema.dds_type);
    ASSERT_NE(type, nullptr) << schema.dds_type;
    void* data = type->createData();
    eprosima::fastrtps::rtps::SerializedPayload_t payload(type->getSerializedSizeProvider(data)());
    ASSERT_TRUE(type->serialize(data, &payload)) << schema.dds_type;
    type->deleteData(data);
    const Bytes bytes(payload.data, payload.data + payload.length);
    const Printed p = Print(schema.dds_type, bytes);
    EXPECT_TRUE(p.ok) << schema.dds_type << ": " << p.error;
    EXPECT_FALSE(p.text.empty()) << schema.dds_type;
    ExpectEveryTruncationFails(schema.dds_type, bytes);
  }
}

TEST(CdrPrinter, MutatedAndRandomSamplesNeverCrash) {
  auto odom = MakeOdometry();
  auto tracks = MakeTracks(3);
  auto ref = MakeReference(3);
  sensor_msgs::msg::CameraInfo info;
  info.d() = {1, 2, 3, 4, 5};
  magpie_msgs::msg::AgentState state;
  state.agent_id("mav1");
  state.claim_color("red");
  const std::vector<std::pair<std::string, Bytes>> samples = {
      {"nav_msgs::msg::dds_::Odometry_", Serialize(odom)},
      {"magpie_msgs::msg::dds_::ObjectTracks_", Serialize(tracks)},
      {"magpie_msgs::msg::dds_::PositionReference_", Serialize(ref)},
      {"sensor_msgs::msg::dds_::CameraInfo_", Serialize(info)},
      {"magpie_msgs::msg::dds_::AgentState_", Serialize(state)},
  };
  std::mt19937 rng(42);
  int failures = 0;
  int successes = 0;
  for (const auto& [type_name, good] : samples) {
    const auto* schema = magpie::msgs::FindSchema(type_name);
    ASSERT_NE(schema, nullptr);
    IdlTypes types;
    std::string error;
    ASSERT_TRUE(types.Parse(schema->ros2idl, &error)) << error;
    for (int iteration = 0; iteration < 3000; ++iteration) {
      Bytes bytes = good;
      if (iteration % 10 == 0) {  // random bytes after a valid header
        bytes.resize(4 + rng() % 200);
        for (size_t i = 4; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(rng());
      } else {  // a few bytes of a valid sample changed (lengths, counts, booleans, values)
        const int changes = 1 + static_cast<int>(rng() % 4);
        for (int c = 0; c < changes; ++c) {
          bytes[4 + rng() % (bytes.size() - 4)] =
              static_cast<uint8_t>(rng() % 3 == 0 ? 0xff : rng());
        }
      }
      const Bytes copy(bytes);  // exactly sized
      std::string text;
      error.clear();
      PrintOptions options;
      if (iteration % 7 == 0) options.max_array_items = 0;
      if (PrintCdr(types, schema->name, copy.data(), copy.size(), options, &text, &error)) {
        ++successes;
      } else {
        ++failures;
        EXPECT_FALSE(error.empty());
      }
    }
  }
  EXPECT_GT(failures, 0);
  EXPECT_GT(successes, 0);
}

// What rosidl writes (verbatim comments, typedef'd arrays, constants modules), and the rest of
// the subset: enum, bounds from constants, bounded strings, nested arrays and sequences.
const char* const kHandWrittenIdl = R"(================================================================================
IDL: t/msg/S
#include "t/msg/Other.idl"
module t {
  module msg {
    module S_Constants {
      const uint32 N = 3;
      const string NAME = "x;y";
      const double PI = 3.14;
      const int8 LOW = -1;
    };
    typedef double double__3[3];
    enum Color { RED, GREEN, BLUE };
    @verbatim (language="comment", text=
      "A test struct; with \"quotes\" and (parentheses.")
    struct S {
      @key int16 id;
      double__3 v;
      Color c;
      string<8> name;
      sequence<int64, S_Constants::N> xs;
      char ch;
      boolean flags[2];
      int8 m[2][2];
      sequence<string> words;
      sequence<sequence<int16> > nested;
      octet blob[3];
      float f;
      unsigned long long big;
      long neg;
      Color c2;
      t::msg::Other other;
      sequence<Other, 2> others;
      unsigned short us, us2;
    };
  };
};
================================================================================
IDL: t/msg/Other
module t { module msg {
  /* a block
     comment */
  struct Other { @default (value=0) uint8 a; };
}; };
)";

Bytes HandWrittenSample(bool little) {
  CdrWriter w(little);
  w.Put<int16_t>(-7);
  w.Put<double>(1.5).Put<double>(-0.0).Put<double>(1e300);
  w.Put<uint32_t>(2);
  w.String("abc");
  w.Put<uint32_t>(2).Put<int64_t>(-1).Put<int64_t>(9007199254740993);
  w.Put<char>('x');
  w.Put<uint8_t>(1).Put<uint8_t>(0);
  w.Put<int8_t>(1).Put<int8_t>(-2).Put<int8_t>(3).Put<int8_t>(-128);
  w.Put<uint32_t>(2).String("hi").String("");
  w.Put<uint32_t>(2).Put<uint32_t>(2).Put<int16_t>(7).Put<int16_t>(-8).Put<uint32_t>(0);
  w.Put<uint8_t>(0).Put<uint8_t>(171).Put<uint8_t>(255);
  w.Put<float>(0.1f);
  w.Put<uint64_t>(18446744073709551615u);
  w.Put<int32_t>(-2147483647 - 1);
  w.Put<uint32_t>(7);  // no such enumerator
  w.Put<uint8_t>(9);
  w.Put<uint32_t>(1).Put<uint8_t>(10);
  w.Put<uint16_t>(65535).Put<uint16_t>(1);
  return w.bytes();
}

const char* const kHandWrittenText = R"(id: -7
v: [1.5, -0.0, 1e+300]
c: BLUE
name: "abc"
xs: [-1, 9007199254740993]
ch: 'x'
flags: [true, false]
m: [[1, -2], [3, -128]]
words: ["hi", ""]
nested: [[7, -8], []]
blob: [0, 171, 255]
f: 0.1
big: 18446744073709551615
neg: -2147483648
c2: 7
other:
  a: 9
others:
- a: 10
us: 65535
us2: 1
)";

TEST(CdrPrinter, HandWrittenIdlLittleAndBigEndian) {
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse(kHandWrittenIdl, &error)) << error;
  const Struct* s = types.Find("t/msg/S");
  ASSERT_NE(s, nullptr);
  ASSERT_EQ(s->fields.size(), 19u);
  EXPECT_TRUE(s->fields[0].key);
  EXPECT_FALSE(s->fields[1].key);
  EXPECT_EQ(TypeToString(*s->fields[1].type), "double[3]");
  EXPECT_EQ(TypeToString(*s->fields[2].type), "t::msg::Color");
  EXPECT_EQ(TypeToString(*s->fields[3].type), "string<8>");
  EXPECT_EQ(TypeToString(*s->fields[4].type), "sequence<int64, 3>");
  EXPECT_EQ(TypeToString(*s->fields[7].type), "int8[2][2]");
  EXPECT_EQ(TypeToString(*s->fields[9].type), "sequence<sequence<int16>>");
  EXPECT_EQ(TypeToString(*s->fields[16].type), "sequence<t::msg::Other, 2>");
  EXPECT_EQ(TypeToString(*s->fields[17].type), "uint16");

  for (bool little : {true, false}) {
    const Bytes bytes = HandWrittenSample(little);
    std::string text;
    ASSERT_TRUE(PrintCdr(types, "t::msg::S", bytes.data(), bytes.size(), {}, &text, &error))
        << little << ": " << error;
    EXPECT_EQ(text, kHandWrittenText) << (little ? "little" : "big") << " endian";
    for (size_t len = 0; len < bytes.size(); ++len) {
      const Bytes cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(len));
      EXPECT_FALSE(PrintCdr(types, "t::msg::S", cut.data(), cut.size(), {}, &text, &error)) << len;
    }
  }
  const Bytes bytes = HandWrittenSample(true);
  struct Case {
    const char* field;
    const char* text;
  };
  const Case cases[] = {{"m[1][0]", "3\n"},        {"m[1]", "[3, -128]\n"},
                        {"v[2]", "1e+300\n"},      {"nested[0]", "[7, -8]\n"},
                        {"words[0]", "\"hi\"\n"},  {"nested[1]", "[]\n"},
                        {"others[0].a", "10\n"},   {"others", "- a: 10\n"},
                        {"other", "a: 9\n"},       {"c", "BLUE\n"}};
  for (const Case& c : cases) {
    PrintOptions options;
    options.field = c.field;
    std::string text;
    ASSERT_TRUE(PrintCdr(types, "t::msg::S", bytes.data(), bytes.size(), options, &text, &error))
        << c.field << ": " << error;
    EXPECT_EQ(text, c.text) << c.field;
  }
  PrintOptions two;
  two.max_array_items = 2;
  std::string text;
  ASSERT_TRUE(PrintCdr(types, "t::msg::S", bytes.data(), bytes.size(), two, &text, &error));
  EXPECT_NE(text.find("\nv: [1.5, -0.0, ... (1 more)]\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nblob: <3 bytes>\n"), std::string::npos) << text;

  // Mutations of both byte orders: nested counts, string lengths, enums, booleans.
  std::mt19937 rng(7);
  for (int iteration = 0; iteration < 4000; ++iteration) {
    Bytes mutated = HandWrittenSample(iteration % 2 == 0);
    for (int c = 0; c < 1 + iteration % 3; ++c) {
      mutated[4 + rng() % (mutated.size() - 4)] = static_cast<uint8_t>(rng());
    }
    const Bytes copy(mutated);
    error.clear();
    if (!PrintCdr(types, "t::msg::S", copy.data(), copy.size(), {}, &text, &error)) {
      EXPECT_FALSE(error.empty());
    }
  }
}

TEST(CdrPrinter, MalformedValuesAndEncapsulations) {
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse("module a { struct B { uint8 x; boolean b; sequence<boolean> bs; }; };",
                          &error))
      << error;
  const auto print = [&](const Bytes& bytes, const std::string& field = "") {
    std::string text;
    PrintOptions options;
    options.field = field;
    error.clear();
    return PrintCdr(types, "a::B", bytes.data(), bytes.size(), options, &text, &error);
  };
  EXPECT_TRUE(print({0, 1, 0, 0, 5, 1, 0, 0, 2, 0, 0, 0, 1, 0})) << error;
  EXPECT_FALSE(print({0, 1, 0, 0, 5, 7, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(error, "invalid boolean 7 at byte 5 in field b");
  // Also when the boolean is not printed.
  EXPECT_FALSE(print({0, 1, 0, 0, 5, 1, 0, 0, 2, 0, 0, 0, 1, 2}, "x"));
  EXPECT_EQ(error, "invalid boolean 2 at byte 13 in field bs");
  EXPECT_FALSE(print({0, 1, 0, 0, 5, 1, 0, 0, 0, 0, 0, 1}));
  EXPECT_EQ(error, "sample ends at byte 12 inside field bs (16777216 elements of at least 1 "
                   "bytes from byte 12)");
  EXPECT_FALSE(print({0, 7, 0, 0, 5, 1, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(error, "unsupported encapsulation 0x0007 (CDR2_LE): only classic CDR is read "
                   "(CDR_LE 0x0001, CDR_BE 0x0000)");
  EXPECT_FALSE(print({0x12, 0x34, 0, 0}));
  EXPECT_EQ(error, "unsupported encapsulation 0x1234: only classic CDR is read (CDR_LE 0x0001, "
                   "CDR_BE 0x0000)");
  EXPECT_FALSE(print({}));
  EXPECT_EQ(error, "sample ends at byte 0 inside the encapsulation header (4 bytes)");
  std::string text;
  EXPECT_FALSE(PrintCdr(types, "a::B", nullptr, 0, {}, &text, &error));
  // Trailing bytes (padding) are ignored; big endian read as such.
  EXPECT_TRUE(print({0, 0, 0, 0, 5, 1, 0, 0, 0, 0, 0, 2, 1, 0, 0, 0})) << error;
}

TEST(CdrPrinter, SchemaErrorsNameTheLine) {
  struct Case {
    const char* idl;
    const char* error;
  };
  const Case cases[] = {
      {"hello world", "schema line 1: expected a definition (module, struct, const, typedef, "
                      "enum), got 'hello'"},
      {"", "the schema defines no struct"},
      {"// only a comment\nmodule a { };\n", "the schema defines no struct"},
      {"module a { struct B { int32 x; };", "schema line 1: expected '}' closing module a, got "
                                           "the end of the schema"},
      {"struct A {\n  int32 x\n};", "schema line 3: expected ';' after field x, got '}'"},
      {"struct A { foo::Bar x; };", "unknown type 'foo::Bar' of field A.x"},
      {"module m { struct A { Missing x; }; };", "unknown type 'Missing' of field m::A.x"},
      {"struct A { sequence<int32, 0> x; };", "schema line 1: expected a positive integer, got "
                                             "'0'"},
      {"struct A { int32 x[N]; };", "schema line 1: unknown integer constant 'N'"},
      {"union U switch (long) { case 1: long a; };", "schema line 1: unsupported IDL construct "
                                                    "'union'"},
      {"struct A { wstring s; };", "schema line 1: unsupported type 'wstring'"},
      {"struct A { long double d; };", "schema line 1: unsupported type 'long double'"},
      {"struct A { A a; };", "struct A contains itself (field A.a); only a sequence may refer "
                             "back to it"},
      {"struct A { B b[2]; }; struct B { A a; };", "struct A contains itself (field B.a); only a "
                                                   "sequence may refer back to it"},
      {"struct A { int32 x; int32 x; };", "schema line 1: field x defined twice in struct A"},
      {"struct A { int32 x; }; /* unterminated", "schema line 1: unterminated /* comment"},
      {"struct A { string s; };\n\x01\x02\xff", "schema line 2: unexpected character 0x01"},
      {"struct A { int32 struct; };", "schema line 1: expected a field name, got 'struct'"},
      {"struct A : B { int32 x; };", "schema line 1: struct inheritance (struct A : ...) is not "
                                     "supported"},
      {"@verbatim (text=\"x\" struct A { int32 x; };", "schema line 1: unclosed '(' of annotation "
                                                      "@verbatim"},
      {"const string S = \"a;b;\nstruct A { int32 x; };", "schema line 1: unterminated string "
                                                          "literal"},
      {"================================================================================\n"
       "IDL: a/msg/A\nmodule a { module msg { struct A { a::msg::B b; }; }; };\n"
       "================================================================================\n"
       "IDL: a/msg/B\nmodule a { module msg {\n  struct B { int32 x; } };\n}; };\n",
       "schema line 7 (a/msg/B): expected ';' after struct a::msg::B, got '}'"},
  };
  for (const Case& c : cases) {
    IdlTypes types;
    std::string error;
    EXPECT_FALSE(types.Parse(c.idl, &error)) << c.idl;
    EXPECT_EQ(error, c.error) << c.idl;
    EXPECT_TRUE(types.Structs().empty()) << c.idl;
  }
  // A failed parse leaves the types as they were; a later text may use earlier types.
  IdlTypes types;
  std::string error;
  ASSERT_TRUE(types.Parse("module a { struct B { int32 x; }; };", &error)) << error;
  EXPECT_FALSE(types.Parse("module a { struct C { B b; }; struct D { Nope n; }; };", &error));
  EXPECT_EQ(types.Find("a::C"), nullptr);
  EXPECT_EQ(types.Structs().size(), 1u);
  ASSERT_TRUE(types.Parse("module a { struct C { B b; }; struct B { double other; }; };", &error))
      << error;
  const Struct* c = types.Find("a::C");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->fields[0].type->struct_def, types.Find("a::B"));
  EXPECT_EQ(types.Find("a::B")->fields[0].name, "x");  // the first definition wins
}

TEST(CdrPrinter, DeepNestingIsAnErrorNotAStackOverflow) {
  std::string deep = "struct A { ";
  for (int i = 0; i < 5000; ++i) deep += "sequence<";
  deep += "int32";
  for (int i = 0; i < 5000; ++i) deep += ">";
  deep += " x; };";
  IdlTypes types;
  std::string error;
  EXPECT_FALSE(types.Parse(deep, &error));
  EXPECT_EQ(error, "schema line 1: types nested too deeply");
  std::string modules;
  for (int i = 0; i < 5000; ++i) modules += "module m { ";
  EXPECT_FALSE(types.Parse(modules, &error));
  EXPECT_EQ(error, "schema line 1: modules nested too deeply");

  // A struct may hold a sequence of itself; a sample nesting it deeper than 100 is refused.
  ASSERT_TRUE(types.Parse("struct Tree { uint8 v; sequence<Tree> children; };", &error)) << error;
  CdrWriter w(true);
  for (int i = 0; i < 1000; ++i) w.Put<uint8_t>(1).Put<uint32_t>(1);
  std::string text;
  EXPECT_FALSE(PrintCdr(types, "Tree", w.bytes().data(), w.bytes().size(), {}, &text, &error));
  EXPECT_EQ(error.rfind("nesting deeper than 100 levels at field children[0].children[0].", 0), 0u)
      << error;
  CdrWriter leaf(true);
  leaf.Put<uint8_t>(1).Put<uint32_t>(1).Put<uint8_t>(2).Put<uint32_t>(0);
  ASSERT_TRUE(PrintCdr(types, "Tree", leaf.bytes().data(), leaf.bytes().size(), {}, &text,
                       &error))
      << error;
  EXPECT_EQ(text, "v: 1\nchildren:\n- v: 2\n  children: []\n");
}

TEST(CdrPrinter, MutatedSchemasNeverCrash) {
  std::mt19937 rng(3);
  const std::string alphabet = "{}<>[];,:@=()/*\"' \nabsequence0123456789";
  int parsed = 0;
  for (const auto& schema : magpie::msgs::AllSchemas()) {
    for (int iteration = 0; iteration < 100; ++iteration) {
      std::string idl = schema.ros2idl;
      for (int c = 0; c < 1 + iteration % 3; ++c) {
        const size_t at = rng() % idl.size();
        const char ch = alphabet[rng() % alphabet.size()];
        switch (rng() % 3) {
          case 0: idl[at] = ch; break;
          case 1: idl.erase(at, 1 + rng() % 8); break;
          default: idl.insert(at, 1, ch); break;
        }
      }
      IdlTypes types;
      std::string error;
      if (types.Parse(idl, &error)) {
        ++parsed;
        const Bytes sample = {0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 'a', 0, 0, 0, 1, 0, 0, 0};
        std::string text;
        for (const Struct* s : types.Structs()) {
          PrintCdr(types, s->name, sample.data(), sample.size(), {}, &text, &error);
        }
      } else {
        EXPECT_FALSE(error.empty());
      }
    }
  }
  EXPECT_GT(parsed, 0);
}

TEST(CdrPrinter, EverySchemaParsesWithItsRootFirst) {
  for (const auto& schema : magpie::msgs::AllSchemas()) {
    IdlTypes types;
    std::string error;
    ASSERT_TRUE(types.Parse(schema.ros2idl, &error)) << schema.name << ": " << error;
    ASSERT_FALSE(types.Structs().empty());
    EXPECT_EQ(types.Find(schema.name), types.Structs().front()) << schema.name;
    EXPECT_EQ(types.Find(schema.dds_type), types.Structs().front()) << schema.name;
  }
}

}  // namespace
}  // namespace magpie::cdr
