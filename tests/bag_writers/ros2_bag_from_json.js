#!/usr/bin/env node
// Writes a ROS2 bag from the JSON description that ros1_bag_from_json.py reads, so that
// the tests read bags lidarloc did not write: messages are serialized to CDR by
// Foxglove's @foxglove/rosmsg2-serialization; a sqlite3 database is made by the sqlite3
// tool, an MCAP file by @mcap/core with chunks compressed by the lz4 or zstd tool
// (SPEC's "compression": lz4, or bz2, which MCAP lacks, as zstd).
//
// Usage: node ros2_bag_from_json.js SPEC.json OUT [sqlite3|mcap]
//   OUT: a .db3 or .mcap file, else a bag folder with metadata.yaml and OUT/<name>_0.<ext>
"use strict";
const fs = require("fs");
const path = require("path");
const { spawnSync } = require("child_process");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const { McapWriter, TempBuffer } = require("@mcap/core");

const SEPARATOR = "\n================================================================================\nMSG: ";
const COMMON = {
  "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
  "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
  "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
  "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w",
  "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
  "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance",
  "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
  "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance",
  "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
  "geometry_msgs/TransformStamped":
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform",
  "sensor_msgs/PointField": "string name\nuint32 offset\nuint8 datatype\nuint32 count",
};
const TYPES = {
  cloud: ["sensor_msgs/msg/PointCloud2",
    "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\n" +
    "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense"],
  odometry: ["nav_msgs/msg/Odometry",
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n" +
    "geometry_msgs/TwistWithCovariance twist"],
  pose: ["geometry_msgs/msg/PoseStamped", "std_msgs/Header header\ngeometry_msgs/Pose pose"],
  tf: ["tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms"],
};
function definition(kind) {
  let text = TYPES[kind][1];
  for (const [name, body] of Object.entries(COMMON)) text += SEPARATOR + name + "\n" + body;
  return text;
}
const writers = {};
function writerFor(kind) {
  if (!writers[kind]) writers[kind] = new MessageWriter(parse(definition(kind), { ros2: true }));
  return writers[kind];
}

const FORMATS = { 1: ["setInt8", 1], 2: ["setUint8", 1], 3: ["setInt16", 2], 4: ["setUint16", 2],
  5: ["setInt32", 4], 6: ["setUint32", 4], 7: ["setFloat32", 4], 8: ["setFloat64", 8] };

function stamp(seconds) {
  const sec = Math.floor(seconds);
  return { sec, nanosec: Math.round((seconds - sec) * 1e9) };
}

function pcdBody(file) {
  const data = fs.readFileSync(file);
  let offset = 0, points = 0;
  for (;;) {
    const end = data.indexOf(10, offset);
    const line = data.subarray(offset, end).toString("ascii").trim().split(/\s+/);
    offset = end + 1;
    if (line[0] === "POINTS") points = Number(line[1]);
    if (line[0] === "DATA") return { body: data.subarray(offset), points };
  }
}

function cloudMessage(m) {
  const pointStep = m.point_step;
  let height, width, rowStep, data;
  if (m.pcd) {
    const { body, points } = pcdBody(m.pcd);
    height = 1; width = points; rowStep = pointStep * points;
    data = body.subarray(0, rowStep);
  } else {
    height = m.height ?? 1;
    width = m.width ?? m.points.length / height;
    rowStep = m.row_step ?? pointStep * width;
    const buffer = new Uint8Array(rowStep * height + 64 * m.points.length + 64);
    const view = new DataView(buffer.buffer);
    m.points.forEach((values, i) => {
      const start = Math.floor(i / width) * rowStep + (i % width) * pointStep;
      m.fields.forEach(([, offset, datatype], f) => {
        const value = values[f] === null ? NaN : values[f];
        view[FORMATS[datatype][0]](start + offset, value, !m.is_bigendian);
      });
    });
    data = buffer.subarray(0, rowStep * height);
  }
  if (m.data_length !== undefined) data = data.subarray(0, m.data_length);
  return {
    header: { stamp: stamp(m.stamp), frame_id: m.frame_id },
    height, width,
    fields: m.fields.map(([name, offset, datatype, count]) => ({ name, offset, datatype, count })),
    is_bigendian: Boolean(m.is_bigendian), point_step: pointStep, row_step: rowStep, data, is_dense: false,
  };
}

function pose(m) {
  const [x, y, z] = m.position;
  const [qx, qy, qz, qw] = m.orientation;
  return { position: { x, y, z }, orientation: { x: qx, y: qy, z: qz, w: qw } };
}

function message(m) {
  const header = { stamp: stamp(m.stamp), frame_id: m.frame_id ?? "" };
  const zeros = new Array(36).fill(0);
  switch (m.type) {
    case "cloud": return cloudMessage(m);
    case "odometry": return { header, child_frame_id: m.child_frame_id, pose: { pose: pose(m), covariance: zeros },
      twist: { twist: { linear: { x: 0, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }, covariance: zeros } };
    case "pose": return { header, pose: pose(m) };
    case "tf": return { transforms: m.transforms.map(([parent, child, t, q]) => ({
      header: { stamp: stamp(m.stamp), frame_id: parent }, child_frame_id: child,
      transform: { translation: { x: t[0], y: t[1], z: t[2] }, rotation: { x: q[0], y: q[1], z: q[2], w: q[3] } } })) };
    default: throw new Error("unknown message type " + m.type);
  }
}

function recordTime(m) {
  return BigInt(Math.round((m.record_time ?? m.stamp) * 1e6)) * 1000n;
}

function writeDb3(spec, file) {
  const topics = new Map();
  const sql = ["BEGIN;",
    "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);",
    "INSERT INTO schema VALUES (3, 'humble');",
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, " +
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);",
    "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, " +
      "data BLOB NOT NULL);"];
  for (const m of spec.messages) {
    if (!topics.has(m.topic)) {
      topics.set(m.topic, topics.size + 1);
      sql.push(`INSERT INTO topics VALUES (${topics.size}, '${m.topic}', '${TYPES[m.type][0]}', ` +
               `'${m.serialization_format ?? "cdr"}', '');`);
    }
    const bytes = writerFor(m.type).writeMessage(message(m));
    sql.push(`INSERT INTO messages (topic_id, timestamp, data) VALUES (${topics.get(m.topic)}, ${recordTime(m)}, ` +
             `X'${Buffer.from(bytes).toString("hex")}');`);
  }
  sql.push("COMMIT;");
  fs.rmSync(file, { force: true });
  const result = spawnSync("sqlite3", [file], { input: sql.join("\n"), encoding: "utf8" });
  if (result.status !== 0) throw new Error("sqlite3 failed: " + (result.stderr || result.error));
}

function compressor(compression) {
  const tool = { lz4: "lz4", bz2: "zstd", zstd: "zstd" }[compression];
  if (!tool) return undefined;
  return (chunk) => {
    const result = spawnSync(tool, ["-c", "-q"], { input: chunk, maxBuffer: 1 << 30 });
    if (result.status !== 0) throw new Error(tool + " failed: " + result.stderr);
    return { compression: tool, compressedData: new Uint8Array(result.stdout) };
  };
}

async function writeMcap(spec, file) {
  const buffer = new TempBuffer();
  const writer = new McapWriter({ writable: buffer, chunkSize: 256 * 1024, compressChunk: compressor(spec.compression) });
  await writer.start({ profile: "ros2", library: "lidarloc tests" });
  const channels = new Map();
  for (const m of spec.messages) {
    if (!channels.has(m.topic)) {
      const schemaId = await writer.registerSchema({ name: TYPES[m.type][0], encoding: "ros2msg",
        data: new TextEncoder().encode(definition(m.type)) });
      channels.set(m.topic, await writer.registerChannel({ topic: m.topic, schemaId,
        messageEncoding: m.serialization_format ?? "cdr", metadata: new Map() }));
    }
    await writer.addMessage({ channelId: channels.get(m.topic), sequence: 0, logTime: recordTime(m),
      publishTime: recordTime(m), data: writerFor(m.type).writeMessage(message(m)) });
  }
  await writer.end();
  fs.writeFileSync(file, buffer.get());
}

async function main() {
  const [specFile, out, storage = out.endsWith(".mcap") ? "mcap" : "sqlite3"] = process.argv.slice(2);
  const spec = JSON.parse(fs.readFileSync(specFile, "utf8"));
  const extension = storage === "mcap" ? ".mcap" : ".db3";
  let file = out;
  if (!out.endsWith(extension)) {
    fs.mkdirSync(out, { recursive: true });
    file = path.join(out, path.basename(out) + "_0" + extension);
    fs.writeFileSync(path.join(out, "metadata.yaml"),
      `rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: ${storage}\n` +
      `  relative_file_paths:\n    - ${path.basename(file)}\n  message_count: ${spec.messages.length}\n`);
  }
  if (storage === "mcap") await writeMcap(spec, file);
  else writeDb3(spec, file);
}

main().catch((error) => {
  console.error(error);
  process.exit(1);
});
