// Writes sample messages serialized by our generated types (the bytes a DataWriter puts on the
// wire: CDR with its 4-byte encapsulation header) and the values they hold, for the ROS 2
// decoder cross-check (ros2_decode.mjs: Foxglove's ROS 2 CDR reader and IDL parser, the code
// that reads ROS 2 bags, decodes them from our .idl files alone).
// It also writes the ros2idl schema text the recorder puts in MCAP files for every type
// (magpie/msgs/schemas.hpp, generated from idl/), as <pkg>_<Type>.ros2idl: the decoder check
// parses those, so what tools receive from us is what is checked.
//   magpie_dump_cdr OUT_DIR
#include <cstdio>
#include <fstream>
#include <string>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "magpie/msgs/schemas.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "nav_msgs/msg/odometry.hpp"

namespace {

template <class T>
bool Dump(T& msg, const std::string& path) {
  typename magpie::msgs::PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  if (!type.serialize(&msg, &payload)) return false;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(payload.data), payload.length);
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: magpie_dump_cdr OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];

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
  odom.twist().twist().linear().x(1.5);
  odom.twist().twist().angular().z(-0.25);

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
  state.battery_percentage(0.75f);
  state.has_claim(true);
  state.claim_position().x(47.5);
  state.claim_position().y(12.0);
  state.claim_color("green");
  state.claim_priority(4.25);
  state.claim_carrying(false);
  state.priority(-2);

  magpie_msgs::msg::ObjectTracks tracks;
  tracks.header().stamp().sec(5);
  tracks.header().frame_id("world");
  for (int k = 0; k < 2; ++k) {
    magpie_msgs::msg::ObjectTrack t;
    t.id(10 + k);
    t.color(k ? "yellow" : "red");
    t.confirmed(k == 0);
    t.position().x(1.0 + k);
    t.position().y(2.0 + k);
    t.velocity().x(0.28 * k);
    for (int i = 0; i < 9; ++i) t.position_covariance()[i] = (i % 4 == 0) ? 0.01 * (k + 1) : 0.0;
    t.hits(3 + k);
    t.time_since_update(0.1 * k);
    tracks.tracks().push_back(t);
  }

  const bool ok = Dump(odom, dir + "/nav_msgs_Odometry.cdr") &&
                  Dump(state, dir + "/magpie_msgs_AgentState.cdr") &&
                  Dump(tracks, dir + "/magpie_msgs_ObjectTracks.cdr");
  if (!ok) {
    std::fprintf(stderr, "magpie_dump_cdr: cannot serialize or write to %s\n", dir.c_str());
    return 1;
  }
  for (const auto& schema : magpie::msgs::AllSchemas()) {
    std::string file = schema.name;  // "nav_msgs/msg/Odometry" -> "nav_msgs_Odometry"
    file.replace(file.find("/msg/"), 5, "_");
    std::ofstream out(dir + "/" + file + ".ros2idl");
    out << schema.ros2idl;
    if (!out) {
      std::fprintf(stderr, "magpie_dump_cdr: cannot write %s/%s.ros2idl\n", dir.c_str(), file.c_str());
      return 1;
    }
  }
  return 0;
}
