// Foxglove WebSocket cross-check: Foxglove's own client (FoxgloveClient from
// @foxglove/ws-protocol, over the `ws` websocket) talks to magpie's server
// (magpie_test_foxglove_fixture): serverInfo and the advertised channel arrive; the samples of
// its subscription decode with Foxglove's ROS 2 parser and CDR reader from the schema text that
// came over the wire (not from our sources) and hold the fixture's values; a JSON message the
// client publishes on its own channel reaches the fixture; the page is served on the same port.
//   node ws_check.mjs FIXTURE_BINARY
import { spawn } from "node:child_process";
import { createInterface } from "node:readline";
import { createRequire } from "node:module";

const require = createRequire(process.env.MAGPIE_NODE_MODULES + "/");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const SAMPLES = 5;
let failures = 0;
function expect(name, actual, expected) {
  if (actual !== expected) {
    console.error(`FAIL ${name}: got ${String(actual)}, expected ${String(expected)}`);
    failures++;
  }
}
function check(name, ok) {
  if (!ok) {
    console.error(`FAIL ${name}`);
    failures++;
  }
}

const fixture = spawn(process.argv[2], ["--count", "1", "--samples", String(SAMPLES)], {
  stdio: ["pipe", "pipe", "inherit"],
});
const exited = new Promise((resolve) => fixture.on("exit", (code, signal) => resolve({ code, signal })));
const deadline = setTimeout(() => {
  console.error("FAIL timed out (60 s)");
  fixture.kill();
  process.exit(1);
}, 60000);

// The fixture's stdout, line by line; waitLine(pred) resolves with the first line matching.
const lines = [];
const waiters = [];
createInterface({ input: fixture.stdout }).on("line", (line) => {
  lines.push(line);
  for (const w of waiters.splice(0)) {
    if (w.pred(line)) w.resolve(line);
    else waiters.push(w);
  }
});
function waitLine(pred) {
  const found = lines.find(pred);
  if (found !== undefined) return Promise.resolve(found);
  return new Promise((resolve) => waiters.push({ pred, resolve }));
}

const port = Number((await waitLine((l) => l.startsWith("port "))).split(" ")[1]);
check(`port ${port}`, port > 0);

// The page and the websocket share the port.
const page = await fetch(`http://127.0.0.1:${port}/`);
expect("GET / status", page.status, 200);
expect("GET / content-type", page.headers.get("content-type"), "text/html; charset=utf-8");
check("GET / body", (await page.text()).includes("magpie fixture"));
const missing = await fetch(`http://127.0.0.1:${port}/missing`);
expect("GET /missing status", missing.status, 404);
await missing.text();

const ws = new WebSocket(`ws://127.0.0.1:${port}/`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
client.on("error", (e) => {
  console.error(`FAIL client error: ${e}`);
  failures++;
});
const statuses = [];
client.on("status", (s) => statuses.push(s));
const serverInfo = new Promise((resolve) => client.on("serverInfo", resolve));
const advertised = new Promise((resolve) => client.on("advertise", resolve));

const info = await serverInfo;
expect("serverInfo.name", info.name, "magpie fixture");
check(`serverInfo.capabilities ${JSON.stringify(info.capabilities)}`,
      info.capabilities.includes("clientPublish") && !info.capabilities.includes("time"));
expect("serverInfo.supportedEncodings", JSON.stringify(info.supportedEncodings), '["json"]');
expect("serverInfo.metadata.purpose", info.metadata?.purpose, "ws_check");
expect("serverInfo.sessionId type", typeof info.sessionId, "string");
expect("subprotocol", ws.protocol, "foxglove.websocket.v1");

const channels = await advertised;
const channel = channels.find((c) => c.topic === "/fixture/header");
check(`advertised /fixture/header in ${JSON.stringify(channels.map((c) => c.topic))}`, channel);
expect("channel.encoding", channel.encoding, "cdr");
expect("channel.schemaName", channel.schemaName, "std_msgs/msg/Header");
expect("channel.schemaEncoding", channel.schemaEncoding, "ros2msg");

// Decode with the schema text received over the wire.
const reader = new MessageReader(parse(channel.schema, { ros2: true }));
const received = [];
let subscriptionId;
const allSamples = new Promise((resolve) => {
  client.on("message", ({ subscriptionId: id, timestamp, data }) => {
    if (id !== subscriptionId) {
      console.error(`FAIL message for unknown subscription ${id}`);
      failures++;
      return;
    }
    try {
      received.push({ timestamp, message: reader.readMessage(data), bytes: data.byteLength,
                      read: reader.lastReadByteLength() });
    } catch (e) {
      console.error(`FAIL decoding sample ${received.length}: ${e}`);
      failures++;
      received.push(undefined);
    }
    if (received.length === SAMPLES) resolve();
  });
});
subscriptionId = client.subscribe(channel.id);
await allSamples;
for (let i = 0; i < SAMPLES; i++) {
  const r = received[i];
  if (r === undefined) continue;
  expect(`sample ${i} stamp.sec`, r.message.stamp?.sec, 1700000000 + i);
  expect(`sample ${i} stamp.nanosec`, r.message.stamp?.nanosec, 500000000 + i);
  expect(`sample ${i} frame_id`, r.message.frame_id, `mav${i}/base_link`);
  expect(`sample ${i} log time`, r.timestamp, (1700000000n + BigInt(i)) * 1000000000n + 500000000n + BigInt(i));
  // CDR may pad to 4 bytes at the end; more than that would mean a schema/payload mismatch.
  check(`sample ${i}: read ${r.read} of ${r.bytes} bytes`, r.bytes - r.read < 4);
}

// The client publishes JSON on a channel of its own; the fixture prints what it got.
const command = JSON.stringify({ hello: "magpie", n: 42 });
const clientChannel = client.advertise({
  topic: "/fixture/command", encoding: "json", schemaName: "magpie.FixtureCommand",
});
client.sendMessage(clientChannel, new TextEncoder().encode(command));
expect("fixture received",
       await waitLine((l) => l.startsWith("client_message ")),
       `client_message /fixture/command json magpie.FixtureCommand ${command}`);

const { code, signal } = await exited;  // --count 1: the fixture exits after that message
expect("fixture exit", `${code}/${signal}`, "0/null");
client.close();
const errors = statuses.filter((s) => s.level === 2);
check(`no error status from the server: ${JSON.stringify(errors)}`, errors.length === 0);
clearTimeout(deadline);

if (failures > 0) {
  console.error(`ws_check: ${failures} failure(s)`);
  process.exit(1);
}
console.log(`ws_check: OK (serverInfo, advertise, ${SAMPLES} CDR samples decoded from the ` +
            `advertised ros2msg schema, a client JSON message, HTTP on the same port)`);
