// Reads an MCAP file with independent readers and decodes every message against its schema:
//   node tests/mcap/check.mjs FILE [--messages]
// - @mcap/core's McapIndexedReader (as Foxglove opens a file: summary, chunk indexes, message
//   indexes, the chunk and summary CRCs) and its McapStreamReader (every record in file order,
//   through to the footer and the closing magic), and the data section's CRC, which neither
//   checks, with @foxglove/crc;
// - @foxglove/rosmsg parses each ros2msg schema, @foxglove/rosmsg2-serialization decodes each
//   CDR message with it (values the tests compare with what was published);
// - the Statistics record against the file, and log times in file order.
// Prints one JSON object: per topic its schema, message count and (with --messages) the decoded
// messages, 64-bit integers as strings. Exits non-zero, naming the fault, on anything wrong.
import { open, readFile } from "node:fs/promises";
import { crc32 } from "@foxglove/crc";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const [file, flag] = process.argv.slice(2);
if (!file) throw new Error("usage: check.mjs FILE [--messages]");
const fail = (what) => {
  throw new Error(`${file}: ${what}`);
};

const fh = await open(file, "r");
const size = BigInt((await fh.stat()).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const b = Buffer.alloc(Number(length));
    const { bytesRead } = await fh.read(b, 0, b.length, Number(offset));
    if (bytesRead !== b.length) fail(`short read at ${offset}`);
    return new Uint8Array(b.buffer, b.byteOffset, b.length);
  },
};
const reader = await McapIndexedReader.Initialize({ readable });
if (reader.header.profile !== "ros2") fail(`profile "${reader.header.profile}", not ros2`);
if (!reader.statistics) fail("no Statistics record (PlotJuggler needs one)");

const topics = {};
const decoders = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (!schema) fail(`channel ${ch.topic} has no schema`);
  if (schema.encoding !== "ros2msg") fail(`${schema.name}: encoding ${schema.encoding}`);
  if (ch.messageEncoding !== "cdr") fail(`${ch.topic}: message encoding ${ch.messageEncoding}`);
  const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
  const fields = definitions[0].definitions.filter((f) => !f.isConstant).map((f) => f.name);
  decoders.set(id, { reader: new MessageReader(definitions) });
  topics[ch.topic] = { schema: schema.name, fields: fields.length, count: 0, messages: [] };
}

const plain = (v) => (typeof v === "bigint" ? v.toString() : v);
let previous = 0n;
let first = undefined;
for await (const m of reader.readMessages()) {
  const ch = reader.channelsById.get(m.channelId);
  const { reader: decode } = decoders.get(m.channelId);
  if (m.data[0] !== 0x00 || m.data[1] !== 0x01)
    fail(`${ch.topic}: encapsulation ${m.data[0]} ${m.data[1]}, not plain little-endian CDR`);
  if (m.publishTime === 0n) fail(`${ch.topic}: publish time 0`);
  previous = m.logTime > previous ? m.logTime : previous;
  first ??= m.logTime;
  const msg = decode.readMessage(m.data);
  const t = topics[ch.topic];
  t.count += 1;
  if (flag === "--messages")
    t.messages.push(Object.fromEntries(Object.entries(msg).map(([k, v]) => [k, plain(v)])));
}
for (const [id, n] of reader.statistics.channelMessageCounts) {
  const ch = reader.channelsById.get(id);
  if (BigInt(topics[ch.topic].count) !== n)
    fail(`${ch.topic}: Statistics counts ${n}, the chunks hold ${topics[ch.topic].count}`);
}

const stats = reader.statistics;
const indexed = Object.values(topics).reduce((a, t) => a + t.count, 0);
const expect = (what, got, want) => {
  if (got !== want) fail(`Statistics: ${what} ${got}, the file has ${want}`);
};
expect("message count", stats.messageCount, BigInt(indexed));
expect("chunk count", stats.chunkCount, reader.chunkIndexes.length);
expect("channel count", stats.channelCount, reader.channelsById.size);
expect("schema count", stats.schemaCount, reader.schemasById.size);
expect("start time", stats.messageStartTime, first ?? 0n);
expect("end time", stats.messageEndTime, indexed ? previous : 0n);

const bytes = await readFile(file);
const dataCrc = crc32(bytes.subarray(0, Number(reader.dataEndOffset)));
if (reader.dataSectionCrc !== dataCrc)
  fail(`data section CRC ${reader.dataSectionCrc}, the bytes give ${dataCrc}`);

// The same file in order, as a reader that cannot seek sees it.
const stream = new McapStreamReader();
stream.append(bytes);
let streamed = 0;
let last = 0n;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type !== "Message") continue;
  streamed += 1;
  // The recorders write in the order they took: log times never go back in the file.
  if (r.logTime < last) fail(`log time ${r.logTime} after ${last} in file order`);
  last = r.logTime;
}
if (!stream.done()) fail("the stream reader did not reach the footer and closing magic");
if (streamed !== indexed) fail(`the stream reader found ${streamed} messages, the index ${indexed}`);

if (flag !== "--messages") for (const t of Object.values(topics)) delete t.messages;
console.log(JSON.stringify({ messages: indexed, chunks: reader.chunkIndexes.length, topics }));
