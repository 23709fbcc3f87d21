#!/usr/bin/env node
// Reads hoopsim recordings with the official TypeScript MCAP reader (@mcap/core's
// McapIndexedReader, the reader Foxglove itself uses) and decodes EVERY message with the
// schema of its channel, the way Foxglove does:
// - protobuf channels: the schema record's FileDescriptorSet turned into protobufjs types
//   (protobufjs/ext/descriptor, Root.fromDescriptor), the message decoded with the type
//   the schema names; it must re-encode to the very same bytes (so no unknown field and
//   nothing protobufjs skipped);
// - the Foxglove topics (foxglove.SceneUpdate, foxglove.PointCloud, foxglove.Log) are
//   decoded a second time with Foxglove's published schemas (@foxglove/schemas'
//   generateProto, parsed by protobufjs) and must give the same message;
// - json channels: JSON.parse of the payload, an object;
// - every message: log_time == publish_time, non-decreasing per channel, and equal to the
//   message's own time (`t` in s, or the foxglove timestamp) rounded to ns;
// - the message count per channel equals the summary's statistics.
// Prints the counts per topic; exits 1 on the first failure (naming the file, topic and
// message), 2 on bad usage.
//
// Usage: node tools/mcap-ts/check_mcap.mjs RUN.mcap [RUN2.mcap ...] [--expect-topic T ...]
// Install: (cd tools/mcap-ts && npm ci)

import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { decompress as zstdDecompress } from "fzstd";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import schemas from "@foxglove/schemas/internal.js";

const { FileDescriptorSet } = descriptor;

/** A random-access reader of a local file for McapIndexedReader. */
async function fileReadable(path) {
  const handle = await open(path, "r");
  const { size } = await handle.stat();
  return {
    handle,
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buffer = new Uint8Array(Number(length));
      const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
      if (bytesRead !== buffer.length) {
        throw new Error(`short read at ${offset}: ${bytesRead} of ${length} bytes`);
      }
      return buffer;
    },
  };
}

/** Foxglove's published protobuf schemas (as their SDK generates the .proto files). */
function publishedRoot() {
  const root = new protobuf.Root();
  for (const file of ["google/protobuf/timestamp.proto", "google/protobuf/duration.proto"]) {
    root.addJSON(protobuf.common.get(file).nested);
  }
  const enums = Object.values(schemas.foxgloveEnumSchemas);
  for (const schema of Object.values(schemas.foxgloveMessageSchemas)) {
    if (schema.protoEquivalent != undefined) continue;
    const nested = enums.filter((e) => e.parentSchemaName === schema.name);
    protobuf.parse(schemas.generateProto(schema, nested), root, { keepCase: true });
  }
  root.resolveAll();
  return root;
}

const PUBLISHED = publishedRoot();
const FOXGLOVE_TOPICS = {
  "/scene": "foxglove.SceneUpdate",
  "/net/positions": "foxglove.PointCloud",
  "/log": "foxglove.Log",
};

/** protobufjs type of a schema record (its FileDescriptorSet). */
function protobufType(schema) {
  const set = FileDescriptorSet.decode(schema.data);
  const root = protobuf.Root.fromDescriptor(set);
  root.resolveAll();
  return root.lookupType(schema.name);
}

function stampNs(ts) {
  return BigInt(ts?.seconds ?? 0) * 1000000000n + BigInt(ts?.nanos ?? 0);
}

/** The message's own time [ns], as hoopsim stamps it. */
function messageTimeNs(topic, message) {
  if (topic === "/scene") {
    const stamps = new Set(message.entities.map((e) => stampNs(e.timestamp)));
    if (stamps.size !== 1) throw new Error(`entities disagree on the time: ${[...stamps]}`);
    return [...stamps][0];
  }
  if (topic === "/log" || topic === "/net/positions") return stampNs(message.timestamp);
  const t = message.t ?? 0;
  return t <= 0 ? 0n : BigInt(Math.round(t * 1e9));
}

function sameBytes(a, b) {
  return a.length === b.length && a.every((x, i) => x === b[i]);
}

async function check(path, expectTopics) {
  const readable = await fileReadable(path);
  try {
    const reader = await McapIndexedReader.Initialize({
      readable,
      decompressHandlers: {
        zstd: (buffer, size) => zstdDecompress(buffer, new Uint8Array(Number(size))),
      },
    });
    if (reader.statistics == undefined) throw new Error("no statistics (file not finished)");
    const decoders = new Map();
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      if (channel.messageEncoding === "protobuf") {
        if (schema?.encoding !== "protobuf") {
          throw new Error(`${channel.topic}: protobuf channel without a protobuf schema`);
        }
        const type = protobufType(schema);
        const published =
          FOXGLOVE_TOPICS[channel.topic] === undefined
            ? undefined
            : PUBLISHED.lookupType(FOXGLOVE_TOPICS[channel.topic]);
        if (published !== undefined && schema.name !== FOXGLOVE_TOPICS[channel.topic]) {
          throw new Error(`${channel.topic}: schema ${schema.name}, expected ${FOXGLOVE_TOPICS[channel.topic]}`);
        }
        decoders.set(id, (data) => {
          const message = type.decode(data);
          const again = type.encode(message).finish();
          if (!sameBytes(again, data)) {
            throw new Error(`re-encodes to ${again.length} bytes, not the ${data.length} read`);
          }
          const object = type.toObject(message, { longs: Number, defaults: true });
          if (published !== undefined) {
            const theirs = published.toObject(published.decode(data), {
              longs: Number,
              defaults: true,
            });
            if (JSON.stringify(theirs) !== JSON.stringify(object)) {
              throw new Error(`decodes differently with Foxglove's published ${published}`);
            }
          }
          return object;
        });
      } else if (channel.messageEncoding === "json") {
        decoders.set(id, (data) => {
          const value = JSON.parse(new TextDecoder("utf-8", { fatal: true }).decode(data));
          if (typeof value !== "object" || value === null) throw new Error("not a JSON object");
          return value;
        });
      } else {
        throw new Error(`${channel.topic}: unexpected message encoding ${channel.messageEncoding}`);
      }
    }
    const counts = new Map();
    const last = new Map();
    for await (const record of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(record.channelId);
      const where = () => `${channel.topic} message ${record.sequence} at ${record.logTime} ns`;
      let message;
      try {
        message = decoders.get(record.channelId)(record.data);
        if (record.logTime !== record.publishTime) throw new Error("log_time != publish_time");
        if ((last.get(record.channelId) ?? -1n) > record.logTime) throw new Error("time goes back");
        const own = messageTimeNs(channel.topic, message);
        if (own !== record.logTime) throw new Error(`message time ${own} ns != log_time`);
      } catch (e) {
        throw new Error(`${where()}: ${e.message}`);
      }
      last.set(record.channelId, record.logTime);
      counts.set(record.channelId, (counts.get(record.channelId) ?? 0) + 1);
    }
    const stats = reader.statistics;
    let total = 0;
    for (const [id, channel] of reader.channelsById) {
      const expected = Number(stats.channelMessageCounts.get(id) ?? 0n);
      const got = counts.get(id) ?? 0;
      if (got !== expected) throw new Error(`${channel.topic}: ${got} messages, statistics say ${expected}`);
      total += got;
    }
    if (BigInt(total) !== stats.messageCount) {
      throw new Error(`${total} messages, statistics say ${stats.messageCount}`);
    }
    const topics = new Set([...reader.channelsById.values()].map((c) => c.topic));
    for (const topic of expectTopics) {
      if (!topics.has(topic)) throw new Error(`expected topic ${topic} is missing`);
    }
    const rows = [...reader.channelsById]
      .map(([id, c]) => [c.topic, counts.get(id) ?? 0, c.messageEncoding])
      .sort((a, b) => (a[0] < b[0] ? -1 : 1));
    console.log(`${path}: ${total} messages on ${rows.length} channels, every one decoded`);
    for (const [topic, n, encoding] of rows) console.log(`  ${String(n).padStart(8)}  ${topic} (${encoding})`);
  } finally {
    await readable.handle.close();
  }
}

const args = process.argv.slice(2);
const files = [];
const expect = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === "--expect-topic") {
    if (i + 1 >= args.length) {
      console.error("--expect-topic needs a topic");
      process.exit(2);
    }
    expect.push(args[++i]);
  } else if (args[i].startsWith("-")) {
    console.error(`unknown option ${args[i]} (allowed: --expect-topic TOPIC)`);
    process.exit(2);
  } else {
    files.push(args[i]);
  }
}
if (files.length === 0) {
  console.error("usage: check_mcap.mjs RUN.mcap [RUN2.mcap ...] [--expect-topic TOPIC ...]");
  process.exit(2);
}
for (const file of files) {
  try {
    await check(file, expect);
  } catch (e) {
    console.error(`${file}: FAILED: ${e.message}`);
    process.exit(1);
  }
}
