// MCAP cross-check: Foxglove's official TypeScript reader (@mcap/core: the code Foxglove and
// `mcap` tooling in JS use) reads the files magpie's McapWriter wrote (magpie_mcap_write_sample):
// indexed (summary, chunk indexes, messages in log-time order) and streamed (every record, chunk
// CRCs validated); a copy cut in the middle of its last chunk streams up to the chunk before.
// The recorder's magpie_recorder Metadata record is found through the summary's Metadata Index
// and read back.
//   node mcap_check.mjs DIR   (DIR/manifest.json names the files)
import { readFileSync } from "node:fs";
import { open } from "node:fs/promises";
import { join } from "node:path";
import { createRequire } from "node:module";

const require = createRequire(process.env.MAGPIE_NODE_MODULES + "/");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const zstd = require("@foxglove/wasm-zstd");
const lz4 = require("@foxglove/wasm-lz4");

await zstd.isLoaded;
await lz4.isLoaded;
// What @mcap/core calls for a compressed chunk: (bytes, uncompressed size) -> bytes.
const decompressHandlers = {
  zstd: (buffer, size) => new Uint8Array(zstd.decompress(buffer, Number(size))),
  lz4: (buffer, size) => new Uint8Array(lz4(buffer, Number(size))),
};

const dir = process.argv[2];
const manifest = JSON.parse(readFileSync(join(dir, "manifest.json"), "utf8"));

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

// CRC-32 (IEEE, as zlib), written here to recompute DataEnd.data_section_crc.
const crcTable = new Uint32Array(256).map((_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
function crc32(bytes) {
  let c = 0xffffffff;
  for (let i = 0; i < bytes.length; i++) c = crcTable[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

// The messages magpie_mcap_write_sample wrote, from the same formulas (write order).
const topics = { 1: "/mav1/position", 2: "/mav1/status" };
const t0 = BigInt(manifest.t0);
function payload(channel, sequence) {
  const b = new Uint8Array(16 + ((sequence * 13) % 97));
  for (let k = 0; k < b.length; k++) b[k] = (sequence * 31 + k * 7 + channel * 101) & 0xff;
  return b;
}
const expected = [];
{
  const seq = { 1: 0, 2: 0 };
  for (let i = 0; i < manifest.messages; i++) {
    const channelId = i % 3 === 2 ? 2 : 1;
    const logTime = t0 + BigInt(i) * 1000000n - (i % 7 === 3 ? 3000000n : 0n);
    expected.push({ channelId, sequence: seq[channelId]++, logTime, publishTime: logTime - 500n });
  }
}
const byKey = new Map(expected.map((m) => [`${m.channelId}/${m.sequence}`, m]));
const minTime = expected.reduce((a, m) => (m.logTime < a ? m.logTime : a), expected[0].logTime);
const maxTime = expected.reduce((a, m) => (m.logTime > a ? m.logTime : a), expected[0].logTime);
const countOn = (ch) => expected.filter((m) => m.channelId === ch).length;

function samePayload(msg) {
  const want = payload(msg.channelId, msg.sequence);
  if (msg.data.length !== want.length) return false;
  for (let k = 0; k < want.length; k++) if (msg.data[k] !== want[k]) return false;
  return true;
}
// A message as written (channel, sequence, times, payload bytes).
function checkMessage(name, msg) {
  const want = byKey.get(`${msg.channelId}/${msg.sequence}`);
  if (!want) {
    check(`${name}: unexpected message ${msg.channelId}/${msg.sequence}`, false);
    return;
  }
  expect(`${name} ${msg.channelId}/${msg.sequence} logTime`, msg.logTime, want.logTime);
  expect(`${name} ${msg.channelId}/${msg.sequence} publishTime`, msg.publishTime, want.publishTime);
  check(`${name} ${msg.channelId}/${msg.sequence} payload bytes`, samePayload(msg));
}

async function checkIndexed(file, compression) {
  const handle = await open(join(dir, file), "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    expect(`${file} header.profile`, reader.header.profile, "ros2");
    expect(`${file} header.library`, reader.header.library, "magpie");
    const stats = reader.statistics;
    check(`${file} has statistics`, stats !== undefined);
    expect(`${file} statistics.messageCount`, stats.messageCount, BigInt(expected.length));
    expect(`${file} statistics.schemaCount`, stats.schemaCount, 2);
    expect(`${file} statistics.channelCount`, stats.channelCount, 2);
    expect(`${file} statistics.chunkCount`, stats.chunkCount, reader.chunkIndexes.length);
    expect(`${file} statistics.messageStartTime`, stats.messageStartTime, minTime);
    expect(`${file} statistics.messageEndTime`, stats.messageEndTime, maxTime);
    expect(`${file} count on 1`, stats.channelMessageCounts.get(1), BigInt(countOn(1)));
    expect(`${file} count on 2`, stats.channelMessageCounts.get(2), BigInt(countOn(2)));
    check(`${file} several chunks`, reader.chunkIndexes.length >= 3);
    for (const ci of reader.chunkIndexes) {
      expect(`${file} chunk ${ci.chunkStartOffset} compression`, ci.compression, compression);
      check(`${file} chunk ${ci.chunkStartOffset} has message indexes`,
            ci.messageIndexOffsets.size > 0 && ci.messageIndexLength > 0n);
    }
    expect(`${file} statistics.metadataCount`, stats.metadataCount, 1);
    // The recorder's drop counts: a Metadata record the summary indexes.
    expect(`${file} metadata indexes`, reader.metadataIndexes.length, 1);
    expect(`${file} metadata index name`, reader.metadataIndexes[0]?.name, "magpie_recorder");
    let metadataRecords = 0;
    for await (const md of reader.readMetadata({ name: "magpie_recorder" })) {
      metadataRecords++;
      expect(`${file} metadata dropped`, md.metadata.get("dropped"), "2");
      expect(`${file} metadata dropped per topic`,
             md.metadata.get("dropped:/mav1/camera/image_raw"), "2");
      expect(`${file} metadata written`, md.metadata.get("written"), String(expected.length));
      expect(`${file} metadata written per topic`, md.metadata.get("written:/mav1/status"),
             String(countOn(2)));
      expect(`${file} metadata drop policy`, md.metadata.get("drop_policy"),
             "bulk_oldest_first_then_incoming");
    }
    expect(`${file} magpie_recorder metadata records`, metadataRecords, 1);
    for (const op of [0x03, 0x04, 0x08, 0x0b, 0x0d]) {
      check(`${file} summary offset for opcode ${op}`, reader.summaryOffsetsByOpcode.has(op));
    }
    expect(`${file} topic 1`, reader.channelsById.get(1)?.topic, topics[1]);
    expect(`${file} topic 2`, reader.channelsById.get(2)?.topic, topics[2]);
    expect(`${file} encoding`, reader.channelsById.get(1)?.messageEncoding, "cdr");
    check(`${file} qos metadata`,
          reader.channelsById.get(1)?.metadata.get("offered_qos_profiles")?.startsWith("- history"));
    expect(`${file} schema 1`, reader.schemasById.get(1)?.name, "geometry_msgs/msg/Point");
    expect(`${file} schema 1 encoding`, reader.schemasById.get(1)?.encoding, "ros2msg");
    expect(`${file} schema 2`, reader.schemasById.get(2)?.name, "std_msgs/msg/String");
    check(`${file} dataSectionCrc present`, reader.dataSectionCrc !== undefined);
    const bytes = readFileSync(join(dir, file));
    expect(`${file} dataSectionCrc`, reader.dataSectionCrc,
           crc32(bytes.subarray(0, Number(reader.dataEndOffset))));

    // All messages, in log-time order (chunk CRCs validated by default).
    let count = 0;
    let last = -1n;
    const seen = new Set();
    for await (const msg of reader.readMessages()) {
      check(`${file} log-time order at ${count}`, msg.logTime >= last);
      last = msg.logTime;
      checkMessage(file, msg);
      seen.add(`${msg.channelId}/${msg.sequence}`);
      count++;
    }
    expect(`${file} readMessages count`, count, expected.length);
    expect(`${file} distinct messages`, seen.size, expected.length);
    // One topic, then a time window (through the chunk indexes' start/end times), reversed.
    count = 0;
    for await (const msg of reader.readMessages({ topics: [topics[2]] })) {
      expect(`${file} topic filter`, msg.channelId, 2);
      count++;
    }
    expect(`${file} readMessages(${topics[2]}) count`, count, countOn(2));
    const start = t0 + 250000000n;
    const end = t0 + 620000000n;
    count = 0;
    last = end + 1n;
    for await (const msg of reader.readMessages({ startTime: start, endTime: end, reverse: true })) {
      check(`${file} reverse order`, msg.logTime <= last);
      last = msg.logTime;
      count++;
    }
    expect(`${file} window count`, count,
           expected.filter((m) => m.logTime >= start && m.logTime <= end).length);
    return reader.chunkIndexes.length;
  } finally {
    await handle.close();
  }
}

// Streams `bytes` through McapStreamReader in 4 KiB pieces; returns the records read.
function stream(bytes) {
  const reader = new McapStreamReader({ includeChunks: true, decompressHandlers, validateCrcs: true });
  const records = [];
  for (let pos = 0; pos < bytes.length; pos += 4096) {
    reader.append(bytes.subarray(pos, Math.min(pos + 4096, bytes.length)));
    for (let r; (r = reader.nextRecord()); ) records.push(r);
  }
  return { records, done: reader.done(), remaining: reader.bytesRemaining() };
}
const countType = (records, type) => records.filter((r) => r.type === type).length;

function checkStreamed(file, chunks) {
  const { records, done } = stream(readFileSync(join(dir, file)));
  check(`${file} stream reader reached the footer`, done);
  expect(`${file} first record`, records[0]?.type, "Header");
  expect(`${file} last record`, records.at(-1)?.type, "Footer");
  const messages = records.filter((r) => r.type === "Message");
  expect(`${file} streamed messages`, messages.length, expected.length);
  messages.forEach((m, i) => {
    expect(`${file} streamed #${i} channel`, m.channelId, expected[i].channelId);
    expect(`${file} streamed #${i} sequence`, m.sequence, expected[i].sequence);
    checkMessage(`${file} streamed`, m);
  });
  expect(`${file} Chunk records`, countType(records, "Chunk"), chunks);
  expect(`${file} ChunkIndex records`, countType(records, "ChunkIndex"), chunks);
  check(`${file} MessageIndex records`, countType(records, "MessageIndex") >= chunks);
  expect(`${file} DataEnd records`, countType(records, "DataEnd"), 1);
  expect(`${file} Statistics records`, countType(records, "Statistics"), 1);
  expect(`${file} SummaryOffset records`, countType(records, "SummaryOffset"), 5);
  expect(`${file} Metadata records`, countType(records, "Metadata"), 1);
  expect(`${file} MetadataIndex records`, countType(records, "MetadataIndex"), 1);
  expect(`${file} Schema records (data + summary)`, countType(records, "Schema"), 4);
  expect(`${file} Channel records (data + summary)`, countType(records, "Channel"), 4);
  return records.length;
}

async function checkCut(file, chunks) {
  const bytes = readFileSync(join(dir, file));
  let result;
  try {
    result = stream(bytes);
  } catch (error) {
    check(`${file} streams without error (${error.message})`, false);
    return;
  }
  const { records, done, remaining } = result;
  check(`${file} not complete`, !done);
  check(`${file} unread tail is the cut chunk`, remaining > 0);
  expect(`${file} complete chunks`, countType(records, "Chunk"), chunks - 1);
  const messages = records.filter((r) => r.type === "Message");
  expect(`${file} messages up to the last complete chunk`, messages.length,
         manifest.truncated_messages);
  messages.forEach((m, i) => {
    expect(`${file} #${i} sequence`, m.sequence, expected[i].sequence);
    checkMessage(file, m);
  });
  // Without its summary the indexed reader must refuse it (not crash or misread).
  const handle = await open(join(dir, file), "r");
  try {
    await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    check(`${file} indexed reader refuses a cut file`, false);
  } catch {
    // expected
  } finally {
    await handle.close();
  }
  console.log(`${file}: ${messages.length} messages in ${chunks - 1} complete chunks, ` +
              `${remaining} bytes of a cut chunk left unread`);
}

for (const { file, cut, compression } of manifest.files) {
  try {
    const chunks = await checkIndexed(file, compression);
    const n = checkStreamed(file, chunks);
    console.log(`${file}: ${expected.length} messages, ${chunks} ${compression || "uncompressed"} ` +
                `chunks, ${n} records streamed`);
    await checkCut(cut, chunks);
  } catch (error) {
    console.error(`FAIL ${file}: ${error.stack ?? error}`);
    failures++;
  }
}
if (failures > 0) {
  console.error(`${failures} failure(s)`);
  process.exit(1);
}
console.log("mcap_check: OK, the official reader reads every file");
