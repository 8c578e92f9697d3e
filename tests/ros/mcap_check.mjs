// The independent check of an MCAP file serdp wrote: the published MCAP reader (@mcap/core,
// CRCs validated, zstd/lz4 through @mcap/support) read twice, as a stream and through the
// summary's indexes, and the first image, camera_info, sonar image, point cloud and TF
// message decoded with @foxglove/cdr. Prints one line per fact; the C++ test (export_test.cpp) compares them
// with the recording. Usage: SERDP_NPM_DIR=/abs/build/ci/npm node mcap_check.mjs FILE.mcap OUTDIR
import { readFile, writeFile, open } from "node:fs/promises";
import { createRequire } from "node:module";

const require = createRequire(process.env.SERDP_NPM_DIR + "/");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const cdr = require("@foxglove/cdr");
const { CdrReader } = cdr;

const file = process.argv[2];
const outdir = process.argv[3];
const decompressHandlers = await loadDecompressHandlers();

function header(r) {
  const sec = r.int32(), nanosec = r.uint32();
  return { stamp_ns: (BigInt(sec) * 1000000000n + BigInt(nanosec)).toString(), frame_id: r.string() };
}
const decoders = {
  "sensor_msgs/msg/Image": (r) => {
    const h = header(r);
    const height = r.uint32(), width = r.uint32(), encoding = r.string(), is_bigendian = r.uint8(), step = r.uint32();
    const data = r.uint8Array();
    return { header: h, height, width, encoding, is_bigendian, step, data: Buffer.from(data).toString("base64") };
  },
  "sensor_msgs/msg/CompressedImage": (r) => {
    const h = header(r);
    const format = r.string();
    return { header: h, format, data: Buffer.from(r.uint8Array()).toString("base64") };
  },
  "sensor_msgs/msg/CameraInfo": (r) => {
    const h = header(r);
    const height = r.uint32(), width = r.uint32(), distortion_model = r.string();
    const d = Array.from(r.float64Array()), k = Array.from(r.float64Array(9)), rr = Array.from(r.float64Array(9));
    const p = Array.from(r.float64Array(12));
    const binning_x = r.uint32(), binning_y = r.uint32();
    const roi = [r.uint32(), r.uint32(), r.uint32(), r.uint32(), r.uint8()];
    return { header: h, height, width, distortion_model, d, k, r: rr, p, binning_x, binning_y, roi };
  },
  "marine_acoustic_msgs/msg/ProjectedSonarImage": (r) => {
    const h = header(r);
    const frequency = r.float32(), sound_speed = r.float32();
    const tx = Array.from(r.float32Array()), rx = Array.from(r.float32Array());
    const n = r.sequenceLength();
    const bearings = [];
    for (let i = 0; i < n; ++i) {
      const x = r.float64(), y = r.float64(), z = r.float64();
      bearings.push(Math.atan2(y, x));
      if (Math.abs(Math.hypot(x, y, z) - 1) > 1e-9) throw new Error("beam direction not a unit vector");
    }
    const ranges = Array.from(r.float32Array());
    const is_bigendian = r.uint8(), dtype = r.uint32(), beam_count = r.uint32();
    const data = r.uint8Array();
    return { header: h, frequency, sound_speed, tx_beamwidths: tx.length, rx_beamwidths: rx.length, bearings, ranges,
             is_bigendian, dtype, beam_count, data: Buffer.from(data).toString("base64") };
  },
  "serdp_msgs/msg/OculusPing": (r) => ({ header: header(r), bytes: r.uint8Array().length }),
  "sensor_msgs/msg/PointCloud2": (r) => {
    const h = header(r);
    const height = r.uint32(), width = r.uint32();
    const n = r.sequenceLength();
    const fields = [];
    for (let i = 0; i < n; ++i) fields.push(`${r.string()}:${r.uint32()}:${r.uint8()}:${r.uint32()}`);
    const is_bigendian = r.uint8(), point_step = r.uint32(), row_step = r.uint32();
    const data = r.uint8Array();
    const is_dense = r.uint8();
    return { header: h, height, width, fields, is_bigendian, point_step, row_step, is_dense,
             data: Buffer.from(data).toString("base64") };
  },
  "tf2_msgs/msg/TFMessage": (r) => {
    const n = r.sequenceLength();
    const transforms = [];
    for (let i = 0; i < n; ++i) {
      const h = header(r);
      const child = r.string();
      const t = [r.float64(), r.float64(), r.float64()], q = [r.float64(), r.float64(), r.float64(), r.float64()];
      transforms.push({ header: h, child_frame_id: child, translation: t, rotation: q });
    }
    return { transforms };
  },
};

// 1. Stream: every record in file order, chunk CRCs validated.
const bytes = await readFile(file);
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const streamCounts = {};
let streamMessages = 0, profile = null, sawFooter = false, sawDataEnd = false;
const streamChannels = new Map();
for (let rec; (rec = stream.nextRecord()); ) {
  if (rec.type === "Header") profile = rec.profile;
  if (rec.type === "Channel") streamChannels.set(rec.id, rec.topic);
  if (rec.type === "Footer") sawFooter = true;
  if (rec.type === "DataEnd") sawDataEnd = true;
  if (rec.type === "Message") {
    ++streamMessages;
    const t = streamChannels.get(rec.channelId);
    streamCounts[t] = (streamCounts[t] ?? 0) + 1;
  }
}
if (!stream.done()) throw new Error("stream reader not done at the end of the file");

// 2. Indexed: summary, statistics, chunk indexes, message indexes.
const fh = await open(file, "r");
const readable = {
  size: async () => BigInt((await fh.stat()).size),
  read: async (offset, size) => {
    const buf = Buffer.alloc(Number(size));
    await fh.read(buf, 0, Number(size), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const channels = [];
for (const [id, c] of reader.channelsById) {
  const s = reader.schemasById.get(c.schemaId);
  channels.push({ id, topic: c.topic, schema: s?.name, schema_encoding: s?.encoding, message_encoding: c.messageEncoding,
                  schema_text: s ? new TextDecoder().decode(s.data) : "",
                  stat_count: Number(reader.statistics?.channelMessageCounts.get(id) ?? -1n) });
}
const first = {};
const indexedCounts = {};
let indexedMessages = 0, lastLogTime = -1n, ordered = true;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  ++indexedMessages;
  if (m.logTime < lastLogTime) ordered = false;
  lastLogTime = m.logTime;
  const c = reader.channelsById.get(m.channelId);
  indexedCounts[c.topic] = (indexedCounts[c.topic] ?? 0) + 1;
  const schema = reader.schemasById.get(c.schemaId).name;
  if (!(c.topic in first) && decoders[schema]) {
    const r = new CdrReader(m.data);
    first[c.topic] = { log_time: m.logTime.toString(), publish_time: m.publishTime.toString(), ...decoders[schema](r),
                       cdr_bytes_left: r.byteLength - r.offset };
  }
}
const metadata = {};
for await (const md of reader.readMetadata()) metadata[md.name] = Object.fromEntries(md.metadata);
await fh.close();

// Line-oriented report ("key values..."), easy to read back in C++; image data to OUTDIR.
const out = [];
out.push(`profile ${profile}`);
out.push(`data_end ${sawDataEnd ? 1 : 0} footer ${sawFooter ? 1 : 0} ordered ${ordered ? 1 : 0}`);
out.push(`stream_messages ${streamMessages}`);
out.push(`indexed_messages ${indexedMessages}`);
out.push(`statistics ${Number(reader.statistics.messageCount)} ${reader.statistics.chunkCount} ` +
         `${reader.statistics.channelCount} ${reader.statistics.schemaCount} ${reader.chunkIndexes.length}`);
out.push(`compression ${[...new Set(reader.chunkIndexes.map((c) => c.compression || "none"))].join(",")}`);
for (const c of channels) {
  const complete = c.schema_text.includes("================================================================================");
  out.push(`channel ${c.topic} ${c.schema} ${c.schema_encoding} ${c.message_encoding} ${streamCounts[c.topic] ?? 0} ` +
           `${indexedCounts[c.topic] ?? 0} ${c.stat_count} ${complete ? 1 : 0}`);
}
for (const [topic, m] of Object.entries(first)) {
  const name = topic.replaceAll("/", "_");
  if (m.data !== undefined) await writeFile(`${outdir}/${name}.bin`, Buffer.from(m.data, "base64"));
  out.push(`first ${topic} stamp ${m.header?.stamp_ns ?? "-"} log ${m.log_time} frame ${m.header?.frame_id ?? "-"} ` +
           `left ${m.cdr_bytes_left}`);
  if (m.fields !== undefined)
    out.push(`cloud ${topic} ${m.width} ${m.height} ${m.point_step} ${m.row_step} ${m.is_bigendian} ${m.is_dense} ` +
             `${m.fields.join(",")} ${outdir}/${name}.bin`);
  if (m.encoding !== undefined) out.push(`image ${topic} ${m.width} ${m.height} ${m.encoding} ${m.step} ${outdir}/${name}.bin`);
  if (m.format !== undefined) out.push(`compressed ${topic} ${m.format} ${outdir}/${name}.bin`);
  if (m.distortion_model !== undefined)
    out.push(`camera_info ${topic} ${m.width} ${m.height} ${m.distortion_model} k ${m.k.join(" ")} d ${m.d.join(" ")} ` +
             `p ${m.p.join(" ")}`);
  if (m.bearings !== undefined) {
    out.push(`sonar ${topic} ${m.frequency} ${m.sound_speed} ${m.dtype} ${m.beam_count} ${m.is_bigendian} ` +
             `${m.tx_beamwidths} ${m.rx_beamwidths} ${outdir}/${name}.bin`);
    out.push(`ranges ${m.ranges.join(" ")}`);
    out.push(`bearings ${m.bearings.join(" ")}`);
  }
  if (m.transforms !== undefined)
    for (const t of m.transforms)
      out.push(`tf ${t.header.frame_id} ${t.child_frame_id} ${t.translation.join(" ")} ${t.rotation.join(" ")}`);
}
for (const [name, md] of Object.entries(metadata)) out.push(`metadata ${name} ${Object.keys(md).sort().join(",")}`);
console.log(out.join("\n"));
