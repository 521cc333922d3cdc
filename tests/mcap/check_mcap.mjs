// Reads an MCAP file the project wrote with readers we did not write: @mcap/core (its indexed
// reader, with its CRC and summary validation, and its stream reader) and protobufjs (every
// message decoded with the FileDescriptorSet embedded in the file), and compares it with the
// flight log's CSV (swarm::flightlog's CSV of agent samples, which reads back bit for bit):
// the messages per agent, their times (start_unix_ns + t_s) and their values. The Foxglove
// schemas in the file must match @foxglove/schemas. Exit 0 when all holds; 1 and a reason.
//
//   node check_mcap.mjs --web DIR --mcap FILE [--csv FILE] [--mission FILE]
//     (without --csv: the file is read and decoded whole, but compared with nothing)
//   node check_mcap.mjs --web DIR --reject-damaged FILE   (cut and corrupted copies fail)
//
// --web is the directory of web/package.json; the npm packages come from its node_modules.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";

function Fail(msg) {
  console.error(`check_mcap: FAIL: ${msg}`);
  process.exit(1);
}

function Args(argv) {
  const a = {};
  for (let i = 0; i < argv.length; i += 2) {
    if (!argv[i].startsWith("--") || i + 1 >= argv.length) Fail(`bad arguments: ${argv.join(" ")}`);
    a[argv[i].slice(2)] = argv[i + 1];
  }
  return a;
}

const args = Args(process.argv.slice(2));
if (!args.web) Fail("--web DIR is required");
const require = createRequire(path.join(path.resolve(args.web), "package.json"));
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const protobuf = require("protobufjs");
require("protobufjs/ext/descriptor");
const { crc32 } = require("@foxglove/crc");
const fox = require("@foxglove/schemas/internal");

/// @mcap/core's IReadable over a buffer.
function Readable(buf) {
  return {
    size: async () => BigInt(buf.length),
    read: async (offset, size) => {
      if (offset + size > BigInt(buf.length)) throw new Error(`read past the end (${offset}+${size})`);
      return buf.subarray(Number(offset), Number(offset + size));
    },
  };
}

function Check(cond, msg) {
  if (!cond) Fail(msg);
}

// ---- the CSV reference -------------------------------------------------------------------

function ReadCsv(file) {
  const lines = fs.readFileSync(file, "utf8").split("\n").filter((l) => l.length > 0);
  const cols = lines[0].split(",");
  const rows = lines.slice(1).map((l) => {
    const cells = l.split(",");
    const r = {};
    cols.forEach((c, i) => (r[c] = cells[i]));
    return r;
  });
  const byAgent = new Map();
  for (const r of rows) {
    const id = Number(r.agent_id);
    if (!byAgent.has(id)) byAgent.set(id, []);
    byAgent.get(id).push(r);
  }
  return byAgent;
}

// ---- the Foxglove schemas ----------------------------------------------------------------

/// Every foxglove.* message type reachable from `type` in our embedded schema must have the
/// fields (name, number, repetition, type) of @foxglove/schemas' protobuf definition.
function CheckFoxgloveType(type, checked) {
  if (checked.has(type.fullName)) return;
  checked.add(type.fullName);
  const name = type.fullName.replace(/^\./, "");
  if (!name.startsWith("foxglove.")) return;
  const short = name.slice("foxglove.".length);
  const schema = fox.foxgloveMessageSchemas[short];
  Check(schema !== undefined, `${name}: no such schema in @foxglove/schemas`);
  const enums = Object.values(fox.foxgloveEnumSchemas).filter((e) => e.parentSchemaName === short);
  const theirs = protobuf.parse(fox.generateProto(schema, enums), { keepCase: true }).root.lookupType(name);
  const last = (t) => t.replace(/^\./, "").split(".").pop();
  const mine = type.fieldsArray.map((f) => `${f.name}=${f.id}:${f.repeated ? "repeated " : ""}${last(f.type)}`);
  const want = theirs.fieldsArray.map((f) => `${f.name}=${f.id}:${f.repeated ? "repeated " : ""}${last(f.type)}`);
  Check(mine.join(";") === want.join(";"), `${name}: fields ${mine.join(", ")}; @foxglove/schemas: ${want.join(", ")}`);
  for (const nested of type.nestedArray) {
    if (nested instanceof protobuf.Enum) {
      const other = theirs.lookupEnum(nested.name);
      Check(JSON.stringify(nested.values) === JSON.stringify(other.values), `${name}.${nested.name}: enum values differ`);
    }
  }
  for (const f of type.fieldsArray) {
    f.resolve();
    if (f.resolvedType instanceof protobuf.Type) CheckFoxgloveType(f.resolvedType, checked);
  }
}

// ---- a whole file ------------------------------------------------------------------------

async function CheckFile(file, csvFile, missionFile) {
  const buf = fs.readFileSync(file);
  const reader = await McapIndexedReader.Initialize({ readable: Readable(buf) });
  Check(reader.statistics !== undefined, "no statistics record in the summary");
  Check(reader.chunkIndexes.length > 0, "no chunk index in the summary");
  Check(reader.channelsById.size > 0 && reader.schemasById.size > 0, "no channels or schemas in the summary");

  // The data section CRC (DataEnd sits just before the summary).
  const dataEnd = Number(reader.footer.summaryStart) - (1 + 8 + 4);
  Check(buf[dataEnd] === 0x0f, `no DataEnd record before the summary (offset ${dataEnd})`);
  Check(buf.readUInt32LE(dataEnd + 9) === crc32(buf.subarray(0, dataEnd)), "DataEnd: data section CRC mismatch");

  // A decoder per channel from the file's own FileDescriptorSet.
  const types = new Map();
  const foxChecked = new Set();
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    Check(ch.messageEncoding === "protobuf" && schema.encoding === "protobuf", `${ch.topic}: not protobuf`);
    const root = protobuf.Root.fromDescriptor(schema.data);
    const type = root.lookupType(schema.name);
    types.set(id, type);
    CheckFoxgloveType(type, foxChecked);
  }
  Check(foxChecked.has(".foxglove.FrameTransform") || foxChecked.has("foxglove.FrameTransform"), "no FrameTransform");

  const meta = new Map();
  for await (const m of reader.readMetadata()) meta.set(m.name, m.metadata);
  Check(meta.has("swarm.flightlog"), "no swarm.flightlog metadata");
  const startNs = BigInt(meta.get("swarm.flightlog").get("start_unix_ns"));

  let attachments = 0;
  for await (const a of reader.readAttachments({ name: "mission.json" })) {
    Check(a.mediaType === "application/json", `mission.json: media type ${a.mediaType}`);
    const mission = JSON.parse(new TextDecoder().decode(a.data));
    if (missionFile) {
      const want = JSON.parse(fs.readFileSync(missionFile, "utf8"));
      Check(JSON.stringify(mission) === JSON.stringify(want), "mission.json attachment differs from the mission");
    }
    ++attachments;
  }
  Check(attachments === 1, `${attachments} mission.json attachments`);

  // Every message through the index (CRCs validated), decoded.
  const byTopic = new Map();
  const counts = new Map();
  let lastTime = -1n;
  for await (const m of reader.readMessages()) {
    Check(m.logTime >= lastTime, "indexed reader: messages out of time order");
    lastTime = m.logTime;
    const ch = reader.channelsById.get(m.channelId);
    const msg = types.get(m.channelId).decode(m.data);
    counts.set(m.channelId, (counts.get(m.channelId) ?? 0n) + 1n);
    if (!byTopic.has(ch.topic)) byTopic.set(ch.topic, []);
    byTopic.get(ch.topic).push({ logTime: m.logTime, msg: types.get(m.channelId).toObject(msg, { enums: String, defaults: true, longs: String }) });
  }
  for (const [id, n] of reader.statistics.channelMessageCounts) {
    Check((counts.get(id) ?? 0n) === n, `channel ${id}: statistics say ${n} messages, read ${counts.get(id) ?? 0n}`);
  }

  // The stream reader sees the same messages, and a complete file.
  const stream = new McapStreamReader();
  stream.append(buf);
  const streamCounts = new Map();
  for (let r; (r = stream.nextRecord()); ) {
    if (r.type === "Message") streamCounts.set(r.channelId, (streamCounts.get(r.channelId) ?? 0n) + 1n);
  }
  Check(stream.done(), "stream reader: the file is not complete");
  for (const [id, n] of counts) Check(streamCounts.get(id) === n, `channel ${id}: stream reader read another count`);

  if (!csvFile) {
    let n = 0n;
    for (const c of counts.values()) n += c;
    console.log(`check_mcap: OK ${file}: ${n} messages decoded (no CSV to compare with)`);
    return;
  }
  // Against the CSV: per agent, every sample in order, its time and its values.
  const csv = ReadCsv(csvFile);
  const role = (r) => `ROLE_${r.toUpperCase()}`;
  const status = (s) => `STATUS_${s.toUpperCase()}`;
  let compared = 0;
  for (const [id, rows] of csv) {
    const states = byTopic.get(`/agent/${id}/state`) ?? [];
    const tfs = byTopic.get(`/agent/${id}/tf`) ?? [];
    Check(states.length === rows.length, `agent ${id}: ${states.length} state messages, ${rows.length} CSV rows`);
    Check(tfs.length === rows.length, `agent ${id}: ${tfs.length} tf messages, ${rows.length} CSV rows`);
    rows.forEach((r, i) => {
      const t = startNs + BigInt(Math.round(Number(r.t_s) * 1e9));
      const s = states[i].msg;
      const tf = tfs[i].msg;
      Check(states[i].logTime === t && tfs[i].logTime === t, `agent ${id} row ${i}: log time ${states[i].logTime} != ${t}`);
      Check(s.tS === Number(r.t_s) || s.t_s === Number(r.t_s), `agent ${id} row ${i}: t_s differs`);
      const p = s.pM ?? s.p_m;
      const v = s.vMS ?? s.v_m_s;
      const e = s.eulerRad ?? s.euler_rad;
      const same = (xs, cols) => cols.every((c, k) => xs[k] === Number(r[c]));
      Check(same(p, ["p_x_m", "p_y_m", "p_z_m"]), `agent ${id} row ${i}: position differs`);
      Check(same(v, ["v_x_m_s", "v_y_m_s", "v_z_m_s"]), `agent ${id} row ${i}: velocity differs`);
      Check(same(e, ["phi_rad", "theta_rad", "psi_rad"]), `agent ${id} row ${i}: attitude differs`);
      Check(s.role === role(r.role) && s.status === status(r.status), `agent ${id} row ${i}: role/status differ`);
      const tr = tf.translation;
      Check(tr.x === p[0] && tr.y === p[1] && tr.z === p[2], `agent ${id} row ${i}: tf translation != position`);
      Check(tf.parentFrameId === "world" || tf.parent_frame_id === "world", `agent ${id}: tf parent is not world`);
      // q = qz(psi) qy(theta) qx(phi) (MATH.md §1: R = Rz Ry Rx), up to the sign of q.
      const [hx, hy, hz] = e.map((a) => a / 2);
      const [cx, sx, cy, sy, cz, sz] = [Math.cos(hx), Math.sin(hx), Math.cos(hy), Math.sin(hy), Math.cos(hz), Math.sin(hz)];
      const q = [sx * cy * cz - cx * sy * sz, cx * sy * cz + sx * cy * sz, cx * cy * sz - sx * sy * cz, cx * cy * cz + sx * sy * sz];
      const got = [tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w];
      const dot = q.reduce((acc, qk, k) => acc + qk * got[k], 0);
      Check(Math.abs(Math.abs(dot) - 1) < 1e-9, `agent ${id} row ${i}: tf rotation is not the attitude (|q.q'| = ${dot})`);
      ++compared;
    });
  }
  Check(compared > 0, "no samples compared");

  const scene = byTopic.get("/scene") ?? [];
  Check(scene.length === 1, `${scene.length} /scene messages`);
  const ents = scene[0].msg.entities;
  for (const id of csv.keys()) Check(ents.some((x) => x.id === `agent/${id}`), `no scene entity for agent ${id}`);
  const path = ents.find((x) => x.id === "leader/reference_path");
  Check(path !== undefined && path.lines[0].points.length > 1, "no leader reference path in the scene");

  const channels = [...byTopic.keys()].sort().join(" ");
  console.log(`check_mcap: OK ${file}: ${compared} samples x (state, tf) equal the CSV; channels ${channels}; ` +
    `${reader.chunkIndexes.length} chunks; Foxglove types checked: ${[...foxChecked].filter((t) => t.includes("foxglove")).length}`);
}

// ---- damaged copies ----------------------------------------------------------------------

async function Rejects(what, buf) {
  try {
    const reader = await McapIndexedReader.Initialize({ readable: Readable(buf) });
    for await (const m of reader.readMessages()) void m;
  } catch (e) {
    console.log(`check_mcap: ${what}: indexed reader rejects it: ${e.message}`);
    return;
  }
  Fail(`${what}: the indexed reader accepted it`);
}

async function CheckDamaged(file) {
  const buf = fs.readFileSync(file);
  await Rejects("cut at 60%", buf.subarray(0, Math.floor(buf.length * 0.6)));
  await Rejects("last byte missing", buf.subarray(0, buf.length - 1));
  const reader = await McapIndexedReader.Initialize({ readable: Readable(buf) });
  const chunk = reader.chunkIndexes[0];
  const flipped = Buffer.from(buf);
  const inside = Number(chunk.chunkStartOffset + chunk.chunkLength) - 10;  // in the records
  flipped[inside] ^= 0xff;
  await Rejects("a byte flipped in a chunk", flipped);
  const stream = new McapStreamReader();
  stream.append(buf.subarray(0, Math.floor(buf.length * 0.6)));
  try {
    while (stream.nextRecord());
  } catch (e) {
    Fail(`stream reader threw on a cut file instead of waiting for more: ${e.message}`);
  }
  Check(!stream.done(), "stream reader: a cut file reads as complete");
  console.log("check_mcap: OK damaged copies of " + file + " are rejected");
}

try {
  if (args["reject-damaged"]) await CheckDamaged(args["reject-damaged"]);
  else if (args.mcap) await CheckFile(args.mcap, args.csv, args.mission);
  else Fail("need --mcap FILE [--csv FILE], or --reject-damaged FILE");
} catch (e) {
  Fail(e.stack ?? String(e));
}
