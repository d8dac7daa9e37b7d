// Subscribes to a Foxglove WebSocket server with @foxglove/ws-protocol's FoxgloveClient and
// decodes every message with the schema its channel advertises (ros2msg, CDR): one JSON line
// per decoded message on stdout, {"topic", "timestamp" (ns), "message"}, then {"done": why}
// when the server closes the connection or SECONDS have passed.
// usage: node client.mjs ws://127.0.0.1:8765 SECONDS TOPIC [TOPIC ...]
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = serialization;

const [url, seconds, ...topics] = process.argv.slice(2);
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const readers = new Map();      // subscription id -> [topic, MessageReader]
const out = (obj) => process.stdout.write(JSON.stringify(obj, (_k, v) =>
  typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? Array.from(v) : v) + "\n");

client.on("serverInfo", (info) => out({ serverInfo: info.name, protocol: ws.protocol }));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    if (!topics.includes(ch.topic)) continue;
    if (ch.encoding !== "cdr" || ch.schemaEncoding !== "ros2msg") {
      out({ error: `unexpected encoding of ${ch.topic}: ${ch.encoding} / ${ch.schemaEncoding}` });
      continue;
    }
    const reader = new MessageReader(parse(ch.schema, { ros2: true }));
    const id = client.subscribe(ch.id);
    readers.set(id, [ch.topic, ch.schemaName, reader]);
    out({ subscribed: ch.topic, schemaName: ch.schemaName });
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const entry = readers.get(subscriptionId);
  if (!entry) return;
  const [topic, schemaName, reader] = entry;
  out({ topic, schemaName, timestamp: timestamp.toString(), message: reader.readMessage(data) });
});
client.on("error", (err) => out({ error: String(err) }));
// The server ends with the run (the live view's linger after the hardware finished). No
// process.exit(): stdout to a pipe is written asynchronously, and exit would drop what is
// still queued; with the socket closed and the timer cleared, node ends once it is written.
let why = null;
const timer = setTimeout(() => { why = "timeout"; client.close(); }, Number(seconds) * 1000);
client.on("close", () => { clearTimeout(timer); out({ done: why || "closed" }); });
