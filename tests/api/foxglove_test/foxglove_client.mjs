// Drives the real `ltnav serve` with the Foxglove client library
// (@foxglove/ws-protocol, as Foxglove Studio uses it): start the server
// with auth required, get a ticket, connect to /api/v1/foxglove, subscribe
// to telemetry, status, the truth pose, the transforms and the panorama,
// check the payloads, unsubscribe,
// then SIGTERM the server and expect the channels to be unadvertised.
// usage: node foxglove_client.mjs LTNAV_BINARY DATA_DIR
import { spawn } from "node:child_process";
import { existsSync } from "node:fs";
import { createInterface } from "node:readline";
import { createRequire } from "node:module";

const require = createRequire(process.env.LTNAV_NODE_MODULES + "/");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [binary, dataDir] = process.argv.slice(2);
const TOKEN = "foxglove-test-token-0123456789";
let server = null;
// Fails at once, taking the server down too (it shares our stderr, so a
// server left running would hold the test open until ctest's timeout).
const fail = (why) => {
  console.error("FAIL: " + why);
  if (server) server.kill("SIGKILL");
  process.exit(1);
};
setTimeout(() => fail("timed out"), 30000).unref();

// Through setpriv (when there) the server gets SIGKILL if this script dies
// without killing it (a timeout's signal, a crash).
const setpriv = ["/usr/bin/setpriv", "/bin/setpriv"].find((p) => existsSync(p));
const serve = [binary, "serve", "--port", "0", "--data", dataDir,
  "--auth-required=true", "--auth-token", TOKEN];
server = setpriv
  ? spawn(setpriv, ["--pdeathsig", "KILL", ...serve], { stdio: ["ignore", "pipe", "inherit"] })
  : spawn(serve[0], serve.slice(1), { stdio: ["ignore", "pipe", "inherit"] });
server.on("exit", (code, signal) => console.log(`server exited code=${code} signal=${signal}`));
const lines = createInterface({ input: server.stdout });
const port = await new Promise((resolve) => lines.once("line", (line) => {
  const m = line.match(/listening on http:\/\/[^:]+:(\d+)/);
  if (!m) fail("unexpected first line " + line);
  resolve(Number(m[1]));
}));

const base = `http://127.0.0.1:${port}`;
// Without a ticket the handshake is refused.
await new Promise((resolve) => {
  const bare = new WebSocket(`ws://127.0.0.1:${port}/api/v1/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  bare.on("unexpected-response", (_req, res) => {
    if (res.statusCode !== 401) fail("no-ticket handshake answered " + res.statusCode);
    resolve();
  });
  bare.on("open", () => fail("a handshake without a ticket was accepted"));
  bare.on("error", () => {});
});
const ticketRes = await fetch(base + "/api/v1/auth/ticket",
  { method: "POST", headers: { Authorization: "Bearer " + TOKEN } });
if (ticketRes.status !== 200) fail("ticket status " + ticketRes.status);
const { ticket } = await ticketRes.json();

const client = new FoxgloveClient({
  ws: new WebSocket(`ws://127.0.0.1:${port}/api/v1/foxglove?ticket=${ticket}`,
                    [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
let serverInfo = null;
const byTopic = new Map();   // topic -> channel
const subs = new Map();      // subscription id -> topic
const received = new Map();  // topic -> [payload objects]
const decoder = new TextDecoder();
client.on("error", (e) => fail("client error " + e));
client.on("serverInfo", (info) => { serverInfo = info; });
client.on("status", (s) => console.log("status:", JSON.stringify(s)));
const wanted = ["/ltnav/telemetry", "/ltnav/status", "/ltnav/pose/truth", "/tf",
  "/ltnav/camera/panorama"];
const allReceived = new Promise((resolve) => {
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const topic = subs.get(subscriptionId);
    if (topic === undefined) fail("message for unknown subscription " + subscriptionId);
    if (typeof timestamp !== "bigint" || timestamp <= 0n) fail("bad timestamp " + timestamp);
    const payload = JSON.parse(decoder.decode(data));
    if (!received.has(topic)) received.set(topic, []);
    received.get(topic).push(payload);
    if (wanted.every((t) => (received.get(t) || []).length >= 2)) resolve();
  });
});
client.on("advertise", (channels) => {
  for (const c of channels) {
    if (c.encoding !== "json") fail("channel encoding " + c.encoding);
    JSON.parse(c.schema);  // a JSON Schema as text
    byTopic.set(c.topic, c);
  }
  for (const topic of wanted) {
    const channel = byTopic.get(topic);
    if (!channel) fail("not advertised: " + topic);
    subs.set(client.subscribe(channel.id), topic);
  }
});
await allReceived;
// The name is "<robot_name> (ltnav <version>)".
if (!serverInfo || !/\(ltnav [0-9][^)]*\)$/.test(serverInfo.name)) {
  fail("no serverInfo naming ltnav: " + JSON.stringify(serverInfo && serverInfo.name));
}
const telemetry = received.get("/ltnav/telemetry")[0];
if (telemetry.type !== "telemetry" || typeof telemetry.frames !== "number") fail("telemetry " + JSON.stringify(telemetry));
const status = received.get("/ltnav/status")[0];
if (typeof status.mode !== "string") fail("status " + JSON.stringify(status));
const pose = received.get("/ltnav/pose/truth")[0];
if (pose.frame_id !== "world" || typeof pose.pose.position.x !== "number" ||
    typeof pose.pose.orientation.w !== "number" || typeof pose.timestamp.sec !== "number") {
  fail("pose " + JSON.stringify(pose));
}
// /tf chains world -> odom -> base_link (the simulator knows the world).
const links = new Set(received.get("/tf").flatMap((m) => m.transforms)
  .map((t) => t.parent_frame_id + "->" + t.child_frame_id));
for (const link of ["odom->base_link", "world->odom"]) {
  if (!links.has(link)) fail("no transform " + link + " in " + JSON.stringify([...links]));
}
if (byTopic.get("/tf").schemaName !== "foxglove.FrameTransforms") fail("/tf schema name");
const image = received.get("/ltnav/camera/panorama")[0];
const jpeg = Buffer.from(image.data, "base64");
if (image.format !== "jpeg" || jpeg[0] !== 0xff || jpeg[1] !== 0xd8 || jpeg.length < 1000) {
  fail("panorama " + JSON.stringify({format: image.format, bytes: jpeg.length}));
}
if (byTopic.get("/ltnav/camera/panorama").schemaName !== "foxglove.CompressedImage") fail("image schema name");
if (byTopic.get("/ltnav/route").schemaName !== "foxglove.SceneUpdate") fail("route schema name");
console.log(`received telemetry=${received.get("/ltnav/telemetry").length} ` +
            `status=${received.get("/ltnav/status").length} pose=${received.get("/ltnav/pose/truth").length}`);

// Unsubscribed channels go quiet.
for (const id of subs.keys()) client.unsubscribe(id);
await new Promise((r) => setTimeout(r, 300));  // in-flight frames drain
const counted = [...received.values()].reduce((n, v) => n + v.length, 0);
await new Promise((r) => setTimeout(r, 1200));  // > one status period and several frames
const after = [...received.values()].reduce((n, v) => n + v.length, 0);
if (after !== counted) fail(`${after - counted} messages after unsubscribing`);

// Shutdown unadvertises every channel before the connection closes.
const unadvertised = new Promise((resolve) => client.on("unadvertise", (ids) => resolve(ids)));
server.kill("SIGTERM");
const ids = await unadvertised;
if (ids.length !== byTopic.size) fail("unadvertised " + JSON.stringify(ids));
console.log("PASS foxglove client: advertise, subscribe, messageData, unsubscribe, unadvertise");
process.exit(0);
