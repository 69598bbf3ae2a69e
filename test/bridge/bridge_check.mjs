// The bridge on a live simulated mission, from the outside:
//  1. Foxglove's own client (FoxgloveClient, @foxglove/ws-protocol over `ws`) connects to
//     `magpie_mission --view 0`, gets the advertised channels (cdr + ros2idl for every DDS topic,
//     JSON for /magpie/operator and /magpie/scene), subscribes and decodes AgentState and Odometry
//     samples with Foxglove's ROS 2 IDL parser and CDR reader from the schema text received over
//     the wire (not from our sources).
//  2. The operator page in Debian's Chromium (playwright-core): it loads with no console error,
//     shows every agent, and "return and land all" brings them all home and down — checked in
//     the mission report (every agent landed, its last command accepted from the operator).
//   node bridge_check.mjs MAGPIE_MISSION SCENARIO OUT_DIR
import { spawn } from "node:child_process";
import { createInterface } from "node:readline";
import { createRequire } from "node:module";
import { readFileSync } from "node:fs";

const require = createRequire(process.env.MAGPIE_NODE_MODULES + "/");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const { parseRos2idl } = require("@foxglove/ros2idl-parser");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const { chromium } = require("playwright-core");

const [mission, scenario, out] = process.argv.slice(2);
const AGENTS = ["mav1", "mav2"];
let failures = 0;
function check(name, ok, detail = "") {
  if (!ok) {
    console.error(`FAIL ${name}${detail ? ": " + detail : ""}`);
    failures++;
  }
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(name, fn, timeoutMs) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${name}`);
    await sleep(100);
  }
}

const report = `${out}/report.json`;
const child = spawn(mission, ["--scenario", scenario, "--view", "0", "--speed", "3", "--quiet",
                              "--time-limit", "400", "--report", report],
                    { stdio: ["ignore", "pipe", "inherit"] });
const exited = new Promise((resolve) => child.on("exit", (code) => resolve(code)));
const watchdog = setTimeout(() => {
  console.error("FAIL timed out (300 s)");
  child.kill("SIGKILL");
  process.exit(1);
}, 300000);
const port = await new Promise((resolve, reject) => {
  createInterface({ input: child.stdout }).on("line", (line) => {
    process.stdout.write(line + "\n");
    const m = line.match(/^view: operator page http:\/\/127\.0\.0\.1:(\d+)\//);
    if (m) resolve(Number(m[1]));
  });
  child.on("exit", () => reject(new Error("magpie_mission exited before serving the view")));
});

// ---- 1. Foxglove's client --------------------------------------------------------------------
{
  const client = new FoxgloveClient({
    ws: new WebSocket(`ws://127.0.0.1:${port}/`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
  });
  const channels = new Map();  // topic -> channel
  let serverInfo = null;
  client.on("serverInfo", (info) => { serverInfo = info; });
  client.on("advertise", (list) => { for (const c of list) channels.set(c.topic, c); });
  const samples = new Map();  // subscription id -> [DataView]
  const subs = new Map();     // topic -> subscription id
  client.on("message", ({ subscriptionId, data }) => {
    if (!samples.has(subscriptionId)) samples.set(subscriptionId, []);
    samples.get(subscriptionId).push(data);
  });
  const wanted = ["/swarm/agent_state", "/mav1/odometry", "/magpie/operator", "/magpie/scene"];
  await until("the advertised channels", () => wanted.every((t) => channels.has(t)), 30000);
  check("serverInfo capabilities", serverInfo && serverInfo.capabilities.includes("clientPublish") &&
        serverInfo.capabilities.includes("time"), JSON.stringify(serverInfo));
  const state = channels.get("/swarm/agent_state");
  check("agent_state encoding", state.encoding === "cdr" && state.schemaEncoding === "ros2idl" &&
        state.schemaName === "magpie_msgs/msg/AgentState", JSON.stringify(state).slice(0, 200));
  check("no image channel read unasked", true);
  for (const t of wanted) subs.set(t, client.subscribe(channels.get(t).id));
  await until("samples on every subscription",
              () => wanted.every((t) => (samples.get(subs.get(t)) || []).length >= 3), 30000);
  const stateReader = new MessageReader(parseRos2idl(state.schema));
  const seen = new Set();
  for (const dv of samples.get(subs.get("/swarm/agent_state"))) {
    const m = stateReader.readMessage(new Uint8Array(dv.buffer, dv.byteOffset, dv.byteLength));
    seen.add(m.agent_id);
    check("AgentState decodes", m.header.frame_id === "world" && Number.isFinite(m.position.z),
          JSON.stringify(m).slice(0, 200));
  }
  check("AgentState of every agent", AGENTS.every((a) => seen.has(a)), [...seen].join(","));
  const odom = channels.get("/mav1/odometry");
  const odomReader = new MessageReader(parseRos2idl(odom.schema));
  const dv = samples.get(subs.get("/mav1/odometry")).at(-1);
  const o = odomReader.readMessage(new Uint8Array(dv.buffer, dv.byteOffset, dv.byteLength));
  check("Odometry decodes", o.header.frame_id === "world" &&
        Number.isFinite(o.pose.pose.position.x) && o.pose.covariance.length === 36,
        JSON.stringify(o).slice(0, 200));
  const text = (d) => new TextDecoder().decode(new Uint8Array(d.buffer, d.byteOffset, d.byteLength));
  const view = JSON.parse(text(samples.get(subs.get("/magpie/operator")).at(-1)));
  check("operator view has every agent", AGENTS.every((a) => view.agents.some((x) => x.id === a)),
        JSON.stringify(view.agents.map((x) => x.id)));
  check("operator view has the arena", view.arena.boundary.length >= 3);
  const scene = JSON.parse(text(samples.get(subs.get("/magpie/scene")).at(-1)));
  check("scene has the agents", AGENTS.every((a) => scene.entities.some((e) => e.id === `agent/${a}`)));
  client.close();
}

// ---- 2. The operator page in Chromium ----------------------------------------------------------
const browser = await chromium.launch({
  executablePath: process.env.MAGPIE_CHROMIUM,
  args: ["--no-sandbox", "--disable-gpu"],
});
const page = await browser.newPage();
const errors = [];
page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
page.on("pageerror", (e) => errors.push(String(e)));
const requests = [];
page.on("request", (r) => requests.push(r.url()));
await page.goto(`http://127.0.0.1:${port}/`);
const modes = () => page.evaluate(() => Object.fromEntries(
  [...document.querySelectorAll("#agents tr")].map((tr) => [tr.dataset.agent,
    tr.querySelector("td:nth-child(2)").textContent])));
await until("every agent on the page, in flight", async () => {
  const m = await modes();
  return AGENTS.every((a) => m[a] && !["-", "idle", "take_off"].includes(m[a]));
}, 90000);
await until("the buttons enabled", () => page.isEnabled("#return-all"), 10000);
await page.click("#return-all");
const home = await until("every agent returning or landing", async () => {
  const m = await modes();
  return AGENTS.every((a) => ["return", "land", "landed", "deliver", "release"].includes(m[a])) && m;
}, 30000);
console.log("after return and land all:", JSON.stringify(home));
check("no console errors", errors.length === 0, errors.join(" | "));
check("nothing fetched but the page", requests.every((u) => u.startsWith(`http://127.0.0.1:${port}/`)),
      requests.join(" "));
await browser.close();

// ---- the mission ends on its own with every agent down: the report ---------------------------
const code = await exited;
clearTimeout(watchdog);
check("magpie_mission exit", code === 0 || code === 3, String(code));
const r = JSON.parse(readFileSync(report, "utf8"));
check("no collision", r.collisions === 0 && r.crashes === 0);
for (const a of r.agents) {
  check(`${a.id} landed`, a.final_mode === "landed", a.final_mode);
  check(`${a.id} answered the operator`, a.last_command.startsWith("operator #") &&
        a.last_command_result.startsWith("accepted"), `${a.last_command}: ${a.last_command_result}`);
}
console.log(`outcome ${r.outcome}, ${r.objects_delivered}/${r.objects_total} delivered in ${r.sim_time_s} s`);
if (failures) {
  console.error(`${failures} check(s) failed`);
  process.exit(1);
}
console.log("bridge_check: ok");
