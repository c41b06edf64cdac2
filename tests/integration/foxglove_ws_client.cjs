// Foxglove's reference client (@foxglove/ws-protocol's FoxgloveClient over the `ws` package) as a
// test tool: connects to URL offering SUBPROTOCOL (default: the client's own, foxglove.websocket.v1),
// subscribes to TOPICS once they are advertised, and prints one JSON line once each has sent
// MIN_MESSAGES messages (exit 0), the connection fails (exit 1) or TIMEOUT_MS passes (exit 2):
//   {"protocol", "serverInfo", "topics": {topic: {"schemaName", "encoding", "messages", "bytes"}}, "error"}
// Usage: node foxglove_ws_client.cjs URL TOPIC[,TOPIC...] MIN_MESSAGES TIMEOUT_MS [SUBPROTOCOL]
// The modules come from NODE_PATH (the test installs them in a cache directory).
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { WebSocket } = require("ws");

const CLOSE_MS = 2000; // how long a clean close may take before the client just exits
const [url, topicList, minMessagesArg, timeoutArg, subprotocolArg] = process.argv.slice(2);
const wanted = topicList.split(",");
const minMessages = Number(minMessagesArg);
const subprotocol = subprotocolArg || FoxgloveClient.SUPPORTED_SUBPROTOCOL;

const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const report = { offered: subprotocol, protocol: null, serverInfo: null, topics: {}, error: null };
const bySubscription = new Map(); // subscription id -> topic
let done = false;

function finish(code, error) {
  if (done) return;
  done = true;
  clearTimeout(timer);
  report.protocol = ws.protocol || null;
  report.error = error ? String(error.message || error) : null;
  process.stdout.write(JSON.stringify(report) + "\n", () => {
    // A clean close (the server logs a reset otherwise), cut short after CLOSE_MS: the test has what it needs.
    ws.once("close", () => process.exit(code));
    setTimeout(() => process.exit(code), CLOSE_MS).unref();
    if (ws.readyState === WebSocket.OPEN) ws.close(); else process.exit(code);
  });
}

const timer = setTimeout(() => finish(2, new Error(`timed out after ${timeoutArg} ms`)), Number(timeoutArg));

client.on("error", (error) => finish(1, error));
client.on("close", (event) => finish(1, new Error(`closed by the server: ${event.code} ${event.reason}`)));
client.on("serverInfo", (info) => { report.serverInfo = { name: info.name, capabilities: info.capabilities }; });
client.on("advertise", (channels) => {
  for (const channel of channels) {
    if (!wanted.includes(channel.topic) || channel.topic in report.topics) continue;
    report.topics[channel.topic] = { schemaName: channel.schemaName, encoding: channel.encoding, messages: 0, bytes: 0 };
    bySubscription.set(client.subscribe(channel.id), channel.topic);
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const entry = report.topics[bySubscription.get(subscriptionId)];
  if (entry === undefined) return;
  entry.messages += 1;
  entry.bytes += data.byteLength;
  if (wanted.every((t) => report.topics[t] && report.topics[t].messages >= minMessages)) finish(0, null);
});
