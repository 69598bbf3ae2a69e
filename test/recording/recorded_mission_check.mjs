// Reads a recorded mission as Foxglove would: @mcap/core's indexed reader (summary, channels,
// schemas, messages in log-time order), then each channel's first message decoded from the
// ros2idl schema in the file by Foxglove's ROS 2 IDL parser and CDR reader.
//   node recorded_mission_check.mjs FILE.mcap
import { open } from "node:fs/promises";
import { createRequire } from "node:module";

const require = createRequire(process.env.MAGPIE_NODE_MODULES + "/");
const { McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const zstd = require("@foxglove/wasm-zstd");
const lz4 = require("@foxglove/wasm-lz4");
const { parseRos2idl } = require("@foxglove/ros2idl-parser");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
await zstd.isLoaded;
await lz4.isLoaded;
const decompressHandlers = {
  zstd: (buffer, size) => new Uint8Array(zstd.decompress(buffer, Number(size))),
  lz4: (buffer, size) => new Uint8Array(lz4(buffer, Number(size))),
};

let failures = 0;
function check(name, ok, detail = "") {
  if (!ok) {
    console.error(`FAIL ${name} ${detail}`);
    failures++;
  }
}

const handle = await open(process.argv[2], "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers,
});
check("profile is ros2", reader.header.profile === "ros2", reader.header.profile);
const byTopic = new Map();
for (const ch of reader.channelsById.values()) byTopic.set(ch.topic, ch);
for (const topic of ["/mav1/odometry", "/mav2/imu", "/swarm/agent_state", "/mav1/camera/image_raw",
                     "/mav1/position_reference", "/mav2/mission_status", "/mav1/object_tracks"]) {
  check(`channel ${topic}`, byTopic.has(topic));
}
const firsts = new Map();
let count = 0;
let last = 0n;
for await (const m of reader.readMessages()) {
  check("log-time order", m.logTime >= last);
  last = m.logTime;
  count++;
  if (!firsts.has(m.channelId)) firsts.set(m.channelId, m);
}
check("messages", count > 1000, String(count));
const decoded = {};
for (const [id, m] of firsts) {
  const ch = reader.channelsById.get(id);
  check(`${ch.topic}: cdr`, ch.messageEncoding === "cdr");
  check(`${ch.topic}: offered_qos_profiles`,
        (ch.metadata.get("offered_qos_profiles") ?? "").includes("reliability:"));
  const schema = reader.schemasById.get(ch.schemaId);
  if (!schema) continue;  // a type that is not ours
  check(`${ch.topic}: ros2idl`, schema.encoding === "ros2idl", schema.encoding);
  try {
    const msgReader = new MessageReader(parseRos2idl(new TextDecoder().decode(schema.data)));
    decoded[ch.topic] = msgReader.readMessage(m.data);
  } catch (e) {
    check(`${ch.topic}: decodes with schema ${schema.name}`, false, String(e));
  }
}
const odom = decoded["/mav1/odometry"];
check("odometry frame", odom?.header?.frame_id === "world", JSON.stringify(odom?.header));
const state = decoded["/swarm/agent_state"];
check("agent_state id", state && ["mav1", "mav2"].includes(state.agent_id), state?.agent_id);
const image = decoded["/mav1/camera/image_raw"];
check("image size", image?.width === 160 && image?.height === 120 && image?.data?.length === 160 * 120 * 3,
      `${image?.width}x${image?.height} ${image?.encoding} ${image?.data?.length}`);
await handle.close();
console.log(`recorded_mission_check: ${reader.channelsById.size} channels, ${count} messages, ` +
            `${Object.keys(decoded).length} decoded from their schemas: ${failures ? "FAILED" : "all good"}`);
process.exit(failures ? 1 : 0);
