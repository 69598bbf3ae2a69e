// ROS 2 decoder cross-check: Foxglove's ROS 2 IDL parser and CDR reader (@foxglove/ros2idl-parser,
// @foxglove/rosmsg2-serialization: the code that reads ROS 2 bags and live ROS 2 topics in
// Foxglove) decode the bytes our generated types put on the wire, from our .idl files alone.
//   node ros2_decode.mjs IDL_DIR CDR_DIR
import { readFileSync, readdirSync, statSync } from "node:fs";
import { join } from "node:path";
import { createRequire } from "node:module";

const require = createRequire(process.env.MAGPIE_NODE_MODULES + "/");
const { parseRos2idl } = require("@foxglove/ros2idl-parser");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const [idlDir, cdrDir] = process.argv.slice(2);

// Every .idl under idl/, as one ROS 2 "ros2idl" schema (the format of MCAP's ros2idl schemas):
// the root type first. Preprocessor lines (#include guards) are not IDL the parser reads.
function allIdl(dir, out = []) {
  for (const name of readdirSync(dir)) {
    const p = join(dir, name);
    if (statSync(p).isDirectory()) allIdl(p, out);
    else if (name.endsWith(".idl")) out.push(p);
  }
  return out;
}
const files = allIdl(idlDir);
function schemaFor(root) {  // root like "nav_msgs/msg/Odometry"
  const body = (p) => readFileSync(p, "utf8").split("\n").filter((l) => !l.startsWith("#")).join("\n");
  const rootFile = files.find((p) => p.endsWith(root + ".idl"));
  let text = `================================================================================\nIDL: ${root}\n${body(rootFile)}\n`;
  for (const p of files) {
    if (p === rootFile) continue;
    const rel = p.slice(idlDir.length + 1).replace(/\.idl$/, "");
    text += `================================================================================\nIDL: ${rel}\n${body(p)}\n`;
  }
  return text;
}

// The reader turns builtin_interfaces/Time into its own time type {sec, nsec} (Foxglove's
// convention); the value is what counts.
const nanosec = (stamp) => stamp.nanosec ?? stamp.nsec;
let failures = 0;
function expect(name, actual, expected) {
  const ok = typeof expected === "number" ? Math.abs(actual - expected) < 1e-6 : actual === expected;
  if (!ok) {
    console.error(`FAIL ${name}: got ${JSON.stringify(actual)}, expected ${JSON.stringify(expected)}`);
    failures++;
  }
}
// The schema text magpie itself hands out (recorder, bridge: magpie/msgs/schemas.hpp), written by
// magpie_dump_cdr; it must equal what the parser accepts and decode the same values as the
// text built here from idl/.
function decode(root, file) {
  const generated = readFileSync(join(cdrDir, root.replace("/msg/", "_") + ".ros2idl"), "utf8");
  const fromGenerated = new MessageReader(parseRos2idl(generated)).readMessage(readFileSync(join(cdrDir, file)));
  const reader = new MessageReader(parseRos2idl(schemaFor(root)));
  const fromIdl = reader.readMessage(readFileSync(join(cdrDir, file)));
  const same = JSON.stringify(fromGenerated, (k, v) => (typeof v === "bigint" ? v.toString() : v)) ===
               JSON.stringify(fromIdl, (k, v) => (typeof v === "bigint" ? v.toString() : v));
  if (!same) {
    console.error(`FAIL ${root}: the generated ros2idl schema decodes differently from idl/`);
    failures++;
  }
  return fromIdl;
}

const odom = decode("nav_msgs/msg/Odometry", "nav_msgs_Odometry.cdr");
expect("odom.header.stamp.sec", odom.header.stamp.sec, 1234);
expect("odom.header.stamp.nanosec", nanosec(odom.header.stamp), 500000000);
expect("odom.header.frame_id", odom.header.frame_id, "world");
expect("odom.child_frame_id", odom.child_frame_id, "mav1/base_link");
expect("odom.pose.pose.position.y", odom.pose.pose.position.y, -3.25);
expect("odom.pose.pose.orientation.w", odom.pose.pose.orientation.w, 0.70710678);
expect("odom.pose.covariance[35]", odom.pose.covariance[35], 17.5);
expect("odom.twist.twist.linear.x", odom.twist.twist.linear.x, 1.5);
expect("odom.twist.twist.angular.z", odom.twist.twist.angular.z, -0.25);

const s = decode("magpie_msgs/msg/AgentState", "magpie_msgs_AgentState.cdr");
expect("state.agent_id", s.agent_id, "mav2");
expect("state.header.stamp.nanosec", nanosec(s.header.stamp), 7);
expect("state.position.y", s.position.y, 30.5);
expect("state.velocity.x", s.velocity.x, -2.0);
expect("state.yaw", s.yaw, 1.5);
expect("state.mode", s.mode, 3);
expect("state.estimator_health", s.estimator_health, 1);
expect("state.battery_voltage", s.battery_voltage, 23.5);
expect("state.battery_percentage", s.battery_percentage, 0.75);
expect("state.has_claim", s.has_claim, true);
expect("state.claim_position.x", s.claim_position.x, 47.5);
expect("state.claim_color", s.claim_color, "green");
expect("state.claim_priority", s.claim_priority, 4.25);
expect("state.claim_carrying", s.claim_carrying, false);
expect("state.priority", s.priority, -2);

const t = decode("magpie_msgs/msg/ObjectTracks", "magpie_msgs_ObjectTracks.cdr");
expect("tracks.length", t.tracks.length, 2);
expect("tracks[1].id", t.tracks[1].id, 11);
expect("tracks[1].color", t.tracks[1].color, "yellow");
expect("tracks[0].confirmed", t.tracks[0].confirmed, true);
expect("tracks[1].position.y", t.tracks[1].position.y, 3.0);
expect("tracks[1].velocity.x", t.tracks[1].velocity.x, 0.28);
expect("tracks[1].position_covariance[8]", t.tracks[1].position_covariance[8], 0.02);
expect("tracks[1].hits", t.tracks[1].hits, 4);
expect("tracks[1].time_since_update", t.tracks[1].time_since_update, 0.1);

if (failures) {
  console.error(`ros2_decode: ${failures} mismatches`);
  process.exit(1);
}
console.log("ros2_decode: nav_msgs/Odometry, magpie_msgs/AgentState, magpie_msgs/ObjectTracks decoded by the ROS 2 reader from our IDL: all fields match");
