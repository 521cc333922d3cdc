// The edits the mission form makes to the document beyond writing one value at one pointer:
// switching the formation shape or the trajectory type, follower ids typed as text, a slot
// switched between distance + angle and an offset, a new waypoint or slot; and the JSON text
// to document step. Pure functions on plain objects (no DOM), so they are unit-tested
// (tests/unit/missionedit.test.ts). Every edit changes only the part it names: the rest of
// the mission (`safety`, `events`, fields the form has no control for) is kept as it is.

import {
  defaultTrajectory, explicitSlots, formationSlots, presetFormation, tidy,
  type JsonObject, type PresetName, type TrajectoryType,
} from './mission';

function isObj(v: unknown): v is JsonObject {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

/** The shape the picker shows: 'none', a preset name, or 'custom'. */
export function formationShape(doc: JsonObject): string {
  const f = isObj(doc.formation) ? doc.formation : undefined;
  return !f ? 'none' : typeof f.preset === 'string' ? f.preset : 'custom';
}

/**
 * Sets the formation to a shape of the picker: 'none' removes it, 'custom' writes explicit
 * slots with the current geometry, a preset name keeps spacing, count or ids, law, gains
 * and frame.
 */
export function setFormationShape(doc: JsonObject, shape: string): void {
  const prev = isObj(doc.formation) ? doc.formation : undefined;
  if (shape === 'none') delete doc.formation;
  else if (shape === 'custom') {
    const slots = prev ? explicitSlots(doc, 'polar') : explicitSlots({ formation: { preset: 'triangle', count: 2 } }, 'polar');
    const f: JsonObject = {};
    if (prev?.law) f.law = prev.law;
    if (prev?.gains) f.gains = prev.gains;
    if (prev?.frame) f.frame = prev.frame;
    f.slots = slots;
    doc.formation = f;
  } else {
    const count = prev ? formationSlots(doc).length || 2 : 2;
    const base = prev && typeof prev.preset === 'string' ? prev : { law: prev?.law, gains: prev?.gains, frame: prev?.frame, count };
    const f = presetFormation(shape as PresetName, base);
    if (!f.law) delete f.law;
    if (!f.gains) delete f.gains;
    if (!f.frame) delete f.frame;
    doc.formation = f;
  }
}

/** A new trajectory of the type with its defaults; the previous center is kept. */
export function setTrajectoryType(doc: JsonObject, type: TrajectoryType): void {
  const prev = isObj(doc.trajectory) ? doc.trajectory : {};
  const next = defaultTrajectory(type);
  if (Array.isArray(prev.center_m) && 'center_m' in next) next.center_m = prev.center_m;
  doc.trajectory = next;
}

/**
 * Follower ids typed as text ("11, 12 13"): they replace the preset's count; an empty text
 * goes back to a count of as many followers.
 */
export function setFollowerIds(doc: JsonObject, text: string): void {
  const f = doc.formation;
  const s = text.trim();
  if (s === '') {
    const n = Array.isArray(f.follower_ids) ? f.follower_ids.length : 2;
    delete f.follower_ids;
    f.count = n || 2;
  } else {
    f.follower_ids = s.split(/[\s,;]+/).filter(Boolean).map((x) => (/^-?\d+(\.\d+)?$/.test(x) ? Number(x) : x));
    delete f.count;
  }
}

/** Whether a slot is given as distance + angle (else as an offset). */
export function slotIsPolar(s: JsonObject): boolean {
  return !Array.isArray(s.offset_m) && ('distance_m' in s || 'angle_rad' in s || !('offset_m' in s));
}

/** Rewrites a slot (in place) as distance + angle or as an x, y offset, same position. */
export function setSlotForm(s: JsonObject, form: 'polar' | 'offset'): void {
  const geo = formationSlots({ formation: { slots: [s] } })[0];
  const [x, y] = geo ? geo.offset : [2, 0];
  const three = Array.isArray(s.offset_m) && s.offset_m.length === 3;
  delete s.distance_m;
  delete s.angle_rad;
  delete s.offset_m;
  if (three && geo && geo.dz !== 0) s.dz_m = geo.dz;
  if (form === 'polar') {
    s.distance_m = tidy(Math.hypot(x, y));
    s.angle_rad = tidy(Math.atan2(y, x));
  } else s.offset_m = [tidy(x), tidy(y)];
}

/** Appends a waypoint 5 s after the last one, at its position. */
export function addWaypoint(doc: JsonObject): void {
  const wps: JsonObject[] = Array.isArray(doc.trajectory.waypoints) ? doc.trajectory.waypoints : [];
  const last = wps[wps.length - 1];
  const t = last && typeof last.t_s === 'number' ? last.t_s + 5 : 0;
  const p = last && Array.isArray(last.p_m) ? [...last.p_m] : [0, 0, 1];
  if (!Array.isArray(doc.trajectory.waypoints)) doc.trajectory.waypoints = [];
  doc.trajectory.waypoints.push({ t_s: t, p_m: p });
}

/** Appends a slot with the next free id, on rings of six around the leader. */
export function addSlot(doc: JsonObject): void {
  const slots: JsonObject[] = Array.isArray(doc.formation.slots) ? doc.formation.slots : [];
  const ids = [Number(doc.leader?.id ?? 0), ...slots.map((s) => Number(s.id))].filter(Number.isFinite);
  const id = Math.max(...ids) + 1;
  const k = slots.length;
  if (!Array.isArray(doc.formation.slots)) doc.formation.slots = [];
  doc.formation.slots.push({ id, distance_m: 2 * (1 + Math.floor(k / 6)), angle_rad: ((k % 6) * Math.PI) / 3 + Math.PI / 3 });
}

/** The editor's JSON text as a document, or why it is not one. */
export function parseMissionText(text: string): { doc: JsonObject } | { error: string; syntax: boolean } {
  let v: unknown;
  try {
    v = JSON.parse(text);
  } catch (e) {
    return { error: `JSON syntax: ${(e as Error).message}`, syntax: true };
  }
  return isObj(v) ? { doc: v } : { error: 'A mission is a JSON object.', syntax: false };
}
