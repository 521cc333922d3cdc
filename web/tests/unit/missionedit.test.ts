// The minimum separation of the geometry hints (docs/missions.md "Geometry checks",
// "safety") and the editor's form round trip: the document edits of missionedit.ts and the
// JSON text (json.ts) keep a mission's `safety` and `events` (docs/missions.md "events").
import { describe, expect, it } from 'vitest';
import formationChange from '../../../missions/formation_change.json';
import { setAt } from '../../src/errorpath';
import { prettyJson } from '../../src/json';
import { DEFAULT_MIN_SEPARATION_M, deepCopy, eventCount, formationSlots, geometryWarnings, minSeparation, presetMission, type JsonObject } from '../../src/mission';
import {
  addSlot, addWaypoint, formationShape, parseMissionText, setFollowerIds, setFormationShape, setSlotForm, setTrajectoryType,
} from '../../src/missionedit';
import { eventsSummary } from '../../src/missionform';

const twoSlots = (gap: number, safety?: JsonObject): JsonObject => ({
  formation: { slots: [{ id: 1, offset_m: [2, 0] }, { id: 2, offset_m: [2 + gap, 0] }] },
  ...(safety ? { safety } : {}),
});

describe('geometry warnings: the minimum separation', () => {
  it('defaults to 0.5 m, as in core, and names it', () => {
    expect(DEFAULT_MIN_SEPARATION_M).toBe(0.5);
    expect(minSeparation({})).toBe(0.5);
    expect(minSeparation({ safety: {} })).toBe(0.5);
    expect(geometryWarnings(twoSlots(0.4))).toEqual(['slots of agents 1 and 2 are closer than 0.5 m']);
    expect(geometryWarnings(twoSlots(0.6))).toEqual([]);
    // 0.4 m was fine under the old fixed 0.3 m.
    expect(geometryWarnings(twoSlots(0.35))).toHaveLength(1);
  });
  it('comes from safety.min_separation_m', () => {
    expect(minSeparation({ safety: { min_separation_m: 1.2 } })).toBe(1.2);
    expect(geometryWarnings(twoSlots(1, { min_separation_m: 1.2 }))).toEqual(['slots of agents 1 and 2 are closer than 1.2 m']);
    expect(geometryWarnings(twoSlots(0.4, { min_separation_m: 0.3 }))).toEqual([]);
    expect(geometryWarnings(twoSlots(0.2, { min_separation_m: 0.3 }))).toEqual(['slots of agents 1 and 2 are closer than 0.3 m']);
    const nearLeader = { formation: { slots: [{ id: 1, distance_m: 0.9, angle_rad: 0 }] }, safety: { min_separation_m: 1 } };
    expect(geometryWarnings(nearLeader)).toEqual(['slot of agent 1 is closer than 1 m to the leader']);
    expect(geometryWarnings({ ...nearLeader, safety: undefined })).toEqual([]);
  });
  it('falls back to the default for a value the server would reject', () => {
    for (const v of [0, -1, 101, '1', null]) expect(minSeparation({ safety: { min_separation_m: v } })).toBe(0.5);
  });
  it('keeps the shipped missions free of hints at their separations', () => {
    for (const k of ['paper1', 'paper2', 'paper3', 'waypoints', 'ring', 'grid200']) expect(geometryWarnings(presetMission(k))).toEqual([]);
    expect(geometryWarnings(formationChange)).toEqual([]);
  });
});

describe("the editor's form round trip keeps safety and events", () => {
  const mission = (): JsonObject => {
    const m = deepCopy(formationChange) as JsonObject;
    delete m.$schema;
    m.safety = { min_separation_m: 0.8 };
    m.events.push({ at_s: 30, formation: { slots: [{ id: 1, offset_m: [-2, 2] }, { id: 2, offset_m: [-2, -2] }, { id: 3, offset_m: [-4, 2] }, { id: 4, offset_m: [-4, -2] }] }, assign: 'ids' });
    return m;
  };
  const keeps = (m: JsonObject) => {
    const want = mission();
    expect(m.safety).toEqual(want.safety);
    expect(m.events).toEqual(want.events);
  };
  const roundTrip = (m: JsonObject): JsonObject => {
    const r = parseMissionText(prettyJson(m));
    if ('error' in r) throw new Error(r.error);
    return r.doc;
  };

  it('JSON text -> document -> JSON text is the identity', () => {
    const m = mission();
    const back = roundTrip(m);
    expect(back).toEqual(m);
    expect(prettyJson(back)).toBe(prettyJson(m));
    keeps(back);
  });
  it('every form edit changes only its part', () => {
    const m = roundTrip(mission());
    setAt(m, '/name', 'edited');
    setAt(m, '/duration_s', 45);
    setAt(m, '/controller/gain_scale', 1.5);
    setAt(m, '/wind/gusts/stddev_m_s', 0.3);
    setTrajectoryType(m, 'waypoints');
    addWaypoint(m);
    setFollowerIds(m, '1, 2, 3, 4');
    setFormationShape(m, 'ring');
    setFormationShape(m, 'custom');
    expect(formationShape(m)).toBe('custom');
    setSlotForm(m.formation.slots[0], 'offset');
    addSlot(m);
    m.formation.slots.pop();
    setFormationShape(m, 'line');
    keeps(m);
    keeps(roundTrip(m));
    expect(m.name).toBe('edited');
    expect(m.trajectory.waypoints).toHaveLength(4);
    expect(m.formation.preset).toBe('line');
    expect(formationSlots(m).map((s) => s.id)).toEqual([1, 2, 3, 4]);
  });
  it('the safety field edits only /safety/min_separation_m, and an empty field means the default', () => {
    const m = roundTrip(mission());
    setAt(m, '/safety/min_separation_m', 0.6);
    expect(roundTrip(m).safety).toEqual({ min_separation_m: 0.6 });
    expect(roundTrip(m).events).toEqual(mission().events);
    setAt(m, '/safety/min_separation_m', undefined);
    expect(minSeparation(roundTrip(m))).toBe(0.5);
    const fresh = presetMission('paper1');
    setAt(fresh, '/safety/min_separation_m', 0.7);
    expect(fresh.safety).toEqual({ min_separation_m: 0.7 });
  });
  it('a formation removed by the shape picker leaves the events to the server to judge', () => {
    const m = roundTrip(mission());
    setFormationShape(m, 'none');
    expect(m.formation).toBeUndefined();
    keeps(m);
  });
  it('the summary counts the formation events', () => {
    expect(eventCount(mission())).toBe(2);
    expect(eventCount(presetMission('paper1'))).toBe(0);
    expect(eventsSummary(mission())).toMatch(/^2 formation events at t = 15, 30 s/);
    expect(eventsSummary(formationChange)).toMatch(/^1 formation event at t = 15 s/);
    expect(eventsSummary({})).toMatch(/^No formation events/);
    const many = { events: Array.from({ length: 7 }, (_, i) => ({ at_s: i })) };
    expect(eventsSummary(many)).toMatch(/^7 formation events at t = 0, 1, 2, 3, 4, … s/);
  });
  it('JSON that is not a mission object is reported, not loaded', () => {
    expect(parseMissionText('{"events": [')).toMatchObject({ syntax: true });
    expect(parseMissionText('[1]')).toEqual({ error: 'A mission is a JSON object.', syntax: false });
  });
});
