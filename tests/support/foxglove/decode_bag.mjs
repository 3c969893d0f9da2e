// Decode every message of an MCAP bag the way Foxglove does, and print a JSON summary.
//
// Usage: node decode_bag.mjs BAG.mcap
//
// @mcap/core reads the records (zstd chunks through fzstd, CRCs checked), @foxglove/rosmsg parses
// each ros2msg schema and @foxglove/rosmsg2-serialization decodes the CDR messages. The summary
// holds, per topic, the type, the number of messages and the first decoded message (MarkerArray:
// per marker its namespace, type and point/colour counts instead of the points). Exit status 1 on
// any decoding problem, with the reason on stderr.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";

// DDS pads a serialized message to a multiple of 4 bytes; more trailing bytes mean a schema mismatch.
const MAX_PADDING_BYTES = 3;

function summarizeMarkers(msg) {
  return msg.markers.map((m) => ({
    ns: m.ns, id: m.id, type: m.type, action: m.action, frame_id: m.header.frame_id,
    points: m.points.length, colors: m.colors.length, pose: m.pose,
  }));
}

function main(path) {
  const reader = new McapStreamReader({
    validateCrcs: true,
    decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
  });
  reader.append(readFileSync(path));
  const schemas = new Map();
  const channels = new Map();
  const topics = {};
  let header = null;
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Header") {
      header = record;
    } else if (record.type === "Schema") {
      if (record.encoding !== "ros2msg") throw new Error(`schema ${record.name}: encoding ${record.encoding}`);
      const definitions = parse(new TextDecoder().decode(record.data), { ros2: true });
      schemas.set(record.id, { name: record.name, reader: new MessageReader(definitions) });
    } else if (record.type === "Channel") {
      const schema = schemas.get(record.schemaId);
      if (!schema) throw new Error(`channel ${record.topic}: unknown schema ${record.schemaId}`);
      if (record.messageEncoding !== "cdr") throw new Error(`channel ${record.topic}: ${record.messageEncoding}`);
      channels.set(record.id, { topic: record.topic, schema });
      topics[record.topic] ??= { type: schema.name, count: 0, first: null, max_trailing_bytes: 0 };
    } else if (record.type === "Message") {
      const channel = channels.get(record.channelId);
      const entry = topics[channel.topic];
      const msg = channel.schema.reader.readMessage(record.data);
      const trailing = record.data.byteLength - channel.schema.reader.lastReadByteLength();
      entry.max_trailing_bytes = Math.max(entry.max_trailing_bytes, trailing);
      if (trailing > MAX_PADDING_BYTES) {
        throw new Error(`${channel.topic} message ${entry.count}: ${trailing} bytes left after decoding`);
      }
      if (entry.first === null) {
        entry.first = entry.type === "visualization_msgs/msg/MarkerArray" ? summarizeMarkers(msg) : msg;
      }
      if (entry.type === "visualization_msgs/msg/MarkerArray") {
        entry.markers = (entry.markers ?? []).concat([summarizeMarkers(msg)]);
      }
      entry.count += 1;
    }
  }
  if (!reader.done()) throw new Error(`${path}: the file ends inside a record`);
  const replacer = (key, value) => (typeof value === "bigint" ? Number(value) : ArrayBuffer.isView(value) ? Array.from(value) : value);
  process.stdout.write(JSON.stringify({ profile: header?.profile ?? null, topics }, replacer));
}

try {
  main(process.argv[2]);
} catch (err) {
  process.stderr.write(`decode_bag: ${err.message}\n`);
  process.exit(1);
}
