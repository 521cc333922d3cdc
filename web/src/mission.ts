// Mission documents (docs/missions.md, format version 1): the pieces of the format the UI
// needs to preview a mission before the server sees it: ids, slot geometry (presets
// expanded exactly as core/src/mission_sections.cpp PresetOffset does), start positions, the
// minimum separation (`safety`), the number of `events`, and the paper presets. Pure
// functions, no DOM.

import mission1 from '../../missions/paper_mission1.json';
import mission2 from '../../missions/paper_mission2.json';
import mission3 from '../../missions/paper_mission3.json';
import exampleWaypoints from '../../missions/example_waypoints.json';
import exampleRing from '../../missions/example_ring_figure8.json';
import grid200 from '../../missions/grid_200.json';

export type Vec2 = [number, number];
export type Vec3 = [number, number, number];
// eslint-disable-next-line @typescript-eslint/no-explicit-any
export type JsonObject = Record<string, any>;

export const PRESET_NAMES = ['triangle', 'line', 'v', 'ring', 'grid', 'rings'] as const;
export type PresetName = (typeof PRESET_NAMES)[number];

export const TRAJECTORY_TYPES = ['spiral', 's_path', 'line', 'circle', 'figure_eight', 'hover', 'waypoints'] as const;
export type TrajectoryType = (typeof TRAJECTORY_TYPES)[number];

export const CONTROLLERS = ['ntstsmc', 'stsmc', 'ntsmc', 'smc'] as const;
export const SWITCHINGS = ['sat', 'sign', 'tanh'] as const;
export const GAIN_SETS = ['tuned', 'paper'] as const;
export const WIND_MODELS = ['drag', 'velocity', 'accel', 'none'] as const;
export const LEADER_LOSS = ['hover', 'land', 'promote'] as const;
export const LAWS = ['ismc', 'slot'] as const;

/** Default start offset of a follower from its slot, docs/missions.md "Start positions". */
export const START_OFFSET_M: Vec3 = [-1, -1, 0];
/**
 * Default of `safety.min_separation_m`, the minimum distance between slots and between start
 * points (slots_too_close, starts_too_close); core's default too (docs/missions.md "safety").
 */
export const DEFAULT_MIN_SEPARATION_M = 0.5;
/** Defaults of `safety.avoidance` (docs/missions.md "safety"; core's AvoidanceSpec). */
export const AVOIDANCE_DEFAULTS = { enabled: false, radius_m: 3, max_neighbors: 12 } as const;
/**
 * With avoidance on, slots keep the filter's keep-out distance: min_separation_m plus this
 * margin, vertical offsets counted 1 / DOWNWASH_E (core's SafetyFilterParams, SlotSpacingOf).
 */
export const AVOIDANCE_MARGIN_M = 0.3;
export const AVOIDANCE_DOWNWASH_E = 2;
/** At most this many agents per mission (leader + followers), core's kMaxAgents. */
export const MAX_AGENTS = 1024;

/** One follower's slot: offset in the leader's yaw frame (x forward, y left) and height. */
export interface Slot {
  id: number;
  offset: Vec2;
  dz: number;
  start: Vec3;
  /** JSON pointer of the slot in the document (the preset formation for a preset). */
  path: string;
}

function isObject(v: unknown): v is JsonObject {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

function num(v: unknown, fallback: number): number {
  return typeof v === 'number' && Number.isFinite(v) ? v : fallback;
}

function vec3(v: unknown, fallback: Vec3): Vec3 {
  if (Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number')) return [v[0], v[1], v[2]];
  return [...fallback] as Vec3;
}

export function deepCopy<T>(v: T): T {
  return JSON.parse(JSON.stringify(v)) as T;
}

/** Default column count of a grid of n followers: ceil(sqrt(n)); core's GridDefaultColumns. */
export function gridDefaultColumns(n: number): number {
  let c = 1;
  while (c * c < n) ++c;
  return c;
}

/** Followers ring q (1-based) of the rings preset holds: floor(2πq); core's RingCapacity. */
export function ringCapacity(q: number): number {
  return Math.floor(2 * Math.PI * q);
}

/**
 * Offset of follower k (1-based) of n in a preset; core/src/mission_sections.cpp PresetOffset
 * and, for grid and rings, core/src/formation_presets.cpp (MATH.md §7 "Presets for large
 * formations"). `columns` is the grid's (default ceil(sqrt(n))).
 */
export function presetOffset(preset: PresetName, k: number, n: number, spacing: number, angle: number, columns?: number): Vec2 {
  const row = Math.ceil(k / 2);
  switch (preset) {
    case 'line':
      return [k * spacing * Math.cos(angle), k * spacing * Math.sin(angle)];
    case 'triangle': {
      const a = k % 2 === 1 ? Math.PI / 3 : (2 * Math.PI) / 3;
      return [row * spacing * Math.cos(a), row * spacing * Math.sin(a)];
    }
    case 'v': {
      const side = k % 2 === 1 ? 1 : -1;
      return [-row * spacing * Math.cos(angle), side * row * spacing * Math.sin(angle)];
    }
    case 'ring': {
      const a = (2 * Math.PI * (k - 1)) / n;
      return [spacing * Math.cos(a), spacing * Math.sin(a)];
    }
    case 'grid': {
      const c = columns !== undefined && columns >= 1 ? Math.floor(columns) : gridDefaultColumns(n);
      const i = k - 1;
      const r = Math.floor(i / c);
      const inRow = Math.min(c, n - r * c);
      return [-(r + 1) * spacing, ((inRow - 1) / 2 - (i % c)) * spacing];
    }
    case 'rings': {
      let q = 1;
      let first = 0; // followers on the rings inside ring q
      while (first + ringCapacity(q) < k) first += ringCapacity(q++);
      const m = Math.min(ringCapacity(q), n - first);
      const a = (2 * Math.PI * (k - 1 - first)) / m;
      return [q * spacing * Math.cos(a), q * spacing * Math.sin(a)];
    }
  }
}

/** Default half-angle / direction of a preset (π/3 for line, π/6 for v). */
export function presetDefaultAngle(preset: PresetName): number {
  return preset === 'v' ? Math.PI / 6 : Math.PI / 3;
}

export function presetTakesAngle(preset: string): boolean {
  return preset === 'line' || preset === 'v';
}

export function leaderId(m: JsonObject): number {
  return isObject(m.leader) ? num(m.leader.id, 0) : 0;
}

export function leaderStart(m: JsonObject): Vec3 {
  return isObject(m.leader) ? vec3(m.leader.start_m, [0, 0, 0]) : [0, 0, 0];
}

/**
 * The follower slots of a mission in rank order, presets expanded, start positions
 * resolved. Best effort for previews: malformed parts are skipped, never thrown; the
 * server's validation is authoritative.
 */
export function formationSlots(m: JsonObject): Slot[] {
  const f = m.formation;
  if (!isObject(f)) return [];
  const lead = leaderId(m);
  const ls = leaderStart(m);
  const out: Slot[] = [];
  const withStart = (id: number, offset: Vec2, dz: number, path: string, start?: unknown): Slot => ({
    id,
    offset,
    dz,
    path,
    start: Array.isArray(start)
      ? vec3(start, [0, 0, 0])
      : [ls[0] + offset[0] + START_OFFSET_M[0], ls[1] + offset[1] + START_OFFSET_M[1], ls[2] + dz + START_OFFSET_M[2]],
  });
  if (typeof f.preset === 'string' && (PRESET_NAMES as readonly string[]).includes(f.preset)) {
    const preset = f.preset as PresetName;
    const spacing = num(f.spacing_m, 2);
    const angle = presetTakesAngle(preset) ? num(f.angle_rad, presetDefaultAngle(preset)) : 0;
    const columns = preset === 'grid' && typeof f.columns === 'number' && f.columns >= 1 ? f.columns : undefined;
    let ids: number[] = [];
    if (Array.isArray(f.follower_ids)) ids = f.follower_ids.filter((x: unknown) => typeof x === 'number');
    else if (typeof f.count === 'number' && f.count >= 1) {
      const n = Math.min(Math.floor(f.count), MAX_AGENTS - 1);
      for (let k = 1; k <= n; ++k) ids.push(lead + k);
    }
    const n = ids.length;
    ids.forEach((id, i) => out.push(withStart(id, presetOffset(preset, i + 1, n, spacing, angle, columns), 0, '/formation')));
    return out;
  }
  if (!Array.isArray(f.slots)) return out;
  f.slots.forEach((s: unknown, i: number) => {
    if (!isObject(s)) return;
    let offset: Vec2 | undefined;
    let dz = num(s.dz_m, 0);
    if (typeof s.distance_m === 'number' && typeof s.angle_rad === 'number') {
      offset = [s.distance_m * Math.cos(s.angle_rad), s.distance_m * Math.sin(s.angle_rad)];
    } else if (Array.isArray(s.offset_m) && (s.offset_m.length === 2 || s.offset_m.length === 3)) {
      offset = [num(s.offset_m[0], 0), num(s.offset_m[1], 0)];
      if (s.offset_m.length === 3) dz = num(s.offset_m[2], 0);
    }
    if (!offset) return;
    out.push(withStart(num(s.id, -1), offset, dz, `/formation/slots/${i}`, s.start_m));
  });
  return out;
}

/** Leader id first, then every follower id in slot order. */
export function agentIds(m: JsonObject): number[] {
  return [leaderId(m), ...formationSlots(m).map((s) => s.id)];
}

/** Slot position in the world for a leader at p with yaw psi (MATH.md §7, (7.2)). */
export function slotWorld(p: Vec3, psi: number, s: Pick<Slot, 'offset' | 'dz'>): Vec3 {
  const c = Math.cos(psi);
  const sn = Math.sin(psi);
  return [p[0] + c * s.offset[0] - sn * s.offset[1], p[1] + sn * s.offset[0] + c * s.offset[1], p[2] + s.dz];
}

/**
 * The mission's minimum separation [m]: `safety.min_separation_m`, or the default 0.5 when it
 * is absent or not in (0, 100] (the server rejects the latter; the hint uses the default).
 */
export function minSeparation(m: JsonObject): number {
  const v = isObject(m.safety) ? m.safety.min_separation_m : undefined;
  return typeof v === 'number' && Number.isFinite(v) && v > 0 && v <= 100 ? v : DEFAULT_MIN_SEPARATION_M;
}

/**
 * Geometry problems the server would reject (slots_too_close), for an early hint: slots
 * closer than the mission's minimum separation to each other or to the leader (with
 * avoidance on: the filter's keep-out distance, vertical offsets scaled as core scales them).
 */
export function geometryWarnings(m: JsonObject): string[] {
  const slots = formationSlots(m);
  const avoid = avoidanceOn(m);
  const min = +(minSeparation(m) + (avoid ? AVOIDANCE_MARGIN_M : 0)).toFixed(6);
  const zs = avoid ? 1 / AVOIDANCE_DOWNWASH_E : 1;
  const w: string[] = [];
  const d3 = (a: number[], b: number[]) => Math.hypot(a[0] - b[0], a[1] - b[1], zs * (a[2] - b[2]));
  slots.forEach((s, i) => {
    const o = [s.offset[0], s.offset[1], s.dz];
    if (d3(o, [0, 0, 0]) < min) w.push(`slot of agent ${s.id} is closer than ${min} m to the leader`);
    for (let k = 0; k < i; ++k) {
      const q = slots[k];
      if (d3(o, [q.offset[0], q.offset[1], q.dz]) < min) w.push(`slots of agents ${q.id} and ${s.id} are closer than ${min} m`);
    }
  });
  return w;
}

/** Whether the mission turns the collision avoidance filter on (`safety.avoidance.enabled`). */
export function avoidanceOn(m: JsonObject): boolean {
  return isObject(m.safety) && isObject(m.safety.avoidance) && m.safety.avoidance.enabled === true;
}

/** The number of timed formation changes (`events`) of a mission. */
export function eventCount(m: JsonObject): number {
  return Array.isArray(m.events) ? m.events.length : 0;
}

export function missionDuration(m: JsonObject): number {
  return num(m.duration_s, 30);
}

function clean(m: JsonObject): JsonObject {
  const c = deepCopy(m);
  delete c.$schema; // a relative path that means nothing to the server; ignored anyway
  return c;
}

export interface MissionPreset {
  key: string;
  label: string;
  mission: JsonObject;
}

/** The paper's three missions and three examples, as shipped in missions/. */
export const MISSION_PRESETS: MissionPreset[] = [
  { key: 'paper1', label: 'Paper mission 1 (triangle, spiral)', mission: clean(mission1) },
  { key: 'paper2', label: 'Paper mission 2 (line of 3, S path)', mission: clean(mission2) },
  { key: 'paper3', label: 'Paper mission 3 (line of 5, S path)', mission: clean(mission3) },
  { key: 'waypoints', label: 'Example: V on waypoints', mission: clean(exampleWaypoints) },
  { key: 'ring', label: 'Example: ring on a figure eight', mission: clean(exampleRing) },
  { key: 'grid200', label: 'Example: 200 in a grid on the spiral', mission: clean(grid200) },
];

export function presetMission(key: string): JsonObject {
  const p = MISSION_PRESETS.find((x) => x.key === key);
  if (!p) throw new Error(`unknown mission preset ${key}`);
  return deepCopy(p.mission);
}

/** Default parameters of each trajectory type (docs/missions.md "trajectory"). */
export function defaultTrajectory(type: TrajectoryType): JsonObject {
  switch (type) {
    case 'spiral':
      return { type, center_m: [0, 0, 0], radius_m: 3, angular_rate_rad_s: 1, climb_rate_m_s: 0.25 };
    case 's_path':
      return { type, center_m: [0, 0, 0], forward_rate_m_s: 0.25, radius_m: 3, angular_rate_rad_s: 1, climb_rate_m_s: 0.25 };
    case 'line':
      return { type, start_m: [0, 0, 1], velocity_m_s: [0.5, 0, 0] };
    case 'circle':
      return { type, center_m: [0, 0, 1], radius_m: 3, angular_rate_rad_s: 0.5 };
    case 'figure_eight':
      return { type, center_m: [0, 0, 1], radius_m: 4, angular_rate_rad_s: 0.3 };
    case 'hover':
      return { type, center_m: [0, 0, 1] };
    case 'waypoints':
      return {
        type,
        waypoints: [
          { t_s: 0, p_m: [0, 0, 0] },
          { t_s: 8, p_m: [0, 0, 2] },
          { t_s: 18, p_m: [6, 0, 2] },
        ],
      };
  }
}

/** A preset formation object for the shape picker (keeps law and gains). */
export function presetFormation(preset: PresetName, prev: JsonObject | undefined, count = 2): JsonObject {
  const f: JsonObject = {};
  if (prev?.law) f.law = prev.law;
  if (prev?.gains) f.gains = prev.gains;
  if (prev?.frame) f.frame = prev.frame;
  f.preset = preset;
  f.spacing_m = typeof prev?.spacing_m === 'number' ? prev.spacing_m : 2;
  if (Array.isArray(prev?.follower_ids)) f.follower_ids = prev!.follower_ids;
  else f.count = typeof prev?.count === 'number' ? prev.count : count;
  if (presetTakesAngle(preset)) f.angle_rad = presetDefaultAngle(preset);
  if (preset === 'grid' && prev?.preset === 'grid' && typeof prev.columns === 'number') f.columns = prev.columns;
  return f;
}

/**
 * Explicit slots equal to the mission's current formation (expanded preset), in the
 * given form, for switching the picker to "custom".
 */
export function explicitSlots(m: JsonObject, form: 'polar' | 'offset'): JsonObject[] {
  return formationSlots(m).map((s) => {
    const o: JsonObject = { id: s.id };
    if (form === 'polar') {
      o.distance_m = tidy(Math.hypot(s.offset[0], s.offset[1]));
      o.angle_rad = tidy(Math.atan2(s.offset[1], s.offset[0]));
    } else {
      o.offset_m = [tidy(s.offset[0]), tidy(s.offset[1])];
    }
    if (s.dz !== 0) o.dz_m = s.dz;
    return o;
  });
}

/**
 * The shortest decimal within a few ulps of x: 1.9999999999999998 -> 2, but π/3 stays
 * 1.0471975511965976 (no precision is given away for looks).
 */
export function tidy(x: number): number {
  const tol = 4 * Number.EPSILON * Math.max(1, Math.abs(x));
  for (let k = 0; k <= 15; ++k) {
    const r = round(x, k);
    if (Math.abs(r - x) <= tol) return r;
  }
  return x;
}

export function round(x: number, digits: number): number {
  const f = 10 ** digits;
  return Math.round(x * f) / f;
}
