// The engaged agents of the live view (the server's `avoidance` SSE events and the batches'
// safety_active / geofence_limited) and the geofence box the scene draws.
import { describe, expect, it } from 'vitest';
import { AvoidanceState, avoidanceText, boxEdges, geofenceOf } from '../../src/avoidance';
import type { AgentTelemetry } from '../../src/telemetry';

const M = 'm-000001';
const ev = (o: object) => JSON.stringify({ mission_id: M, fence: false, t_s: 6.1, ...o });
const sample = (id: number, safety_active = false, geofence_limited = false): AgentTelemetry => ({
  id, role: 'follower', status: 'flying', p_m: [0, 0, 2], safety_active, geofence_limited,
});

describe('AvoidanceState', () => {
  it('opens an episode per agent, adds each neighbour once, and releases it', () => {
    const s = new AvoidanceState();
    expect(s.apply(ev({ agent: 3, with: 5 }), M)).toBe(true);
    expect(s.apply(ev({ agent: 3, with: 2, t_s: 6.5 }), M)).toBe(true);
    expect(s.apply(ev({ agent: 3, with: 5 }), M)).toBe(true);
    expect(s.list()).toEqual([{ agent: 3, with: [5, 2], fence: false, since_t_s: 6.1, active: false }]);
    expect(s.links()).toEqual([[3, 5], [3, 2]]);
    expect(s.started).toBe(1);
    expect(s.apply(JSON.stringify({ mission_id: M, agent: 3, t_s: 9.4, released: true, active_s: 3.3 }), M)).toBe(true);
    expect(s.size).toBe(0);
    expect(s.links()).toEqual([]);
    expect(s.apply(JSON.stringify({ mission_id: M, agent: 3, t_s: 9.5, released: true }), M)).toBe(false);
    // A new episode counts again.
    s.apply(ev({ agent: 3, with: 5, t_s: 11 }), M);
    expect(s.started).toBe(2);
  });
  it('keeps the fence apart from the neighbours', () => {
    const s = new AvoidanceState();
    s.apply(ev({ agent: 4, with: null, fence: true }), M);
    expect(s.list()).toEqual([{ agent: 4, with: [], fence: true, since_t_s: 6.1, active: false }]);
    expect(s.links()).toEqual([]);
    s.apply(ev({ agent: 4, with: 1 }), M);
    expect(avoidanceText(s.list()[0])).toBe('agent 4 gives way to 1, held by the fence');
  });
  it('ignores other missions and malformed data', () => {
    const s = new AvoidanceState();
    expect(s.apply(ev({ agent: 1, with: 2, mission_id: 'm-000002' }), M)).toBe(false);
    expect(s.apply('{not json', M)).toBe(false);
    expect(s.apply(JSON.stringify({ with: 2 }), M)).toBe(false);
    expect(s.apply(ev({ agent: 1, with: null }), M)).toBe(false);
    expect(s.size).toBe(0);
    // Without a mission (the all-agents stream) every mission's event counts.
    expect(s.apply(ev({ agent: 1, with: 2, mission_id: 'm-000002' }), null)).toBe(true);
  });
  it('lists agents active at their newest sample, by id, and reports changes only', () => {
    const s = new AvoidanceState();
    expect(s.samples([sample(1), sample(2)])).toBe(false);
    expect(s.samples([sample(2, true), sample(1, false, true)])).toBe(true);
    expect(s.samples([sample(2, true), sample(1, false, true)])).toBe(false);
    expect(s.list()).toEqual([
      { agent: 1, with: [], fence: true, since_t_s: null, active: false },
      { agent: 2, with: [], fence: false, since_t_s: null, active: true },
    ]);
    expect(s.list().map(avoidanceText)).toEqual(['agent 1 held by the fence', 'agent 2 avoiding']);
    s.apply(ev({ agent: 2, with: 0 }), M);
    expect(avoidanceText(s.list()[1])).toBe('agent 2 gives way to 0');
    // An old log's samples have no flags: the agents drop out; the episode stays until released.
    expect(s.samples([{ id: 1, role: 'follower', status: 'flying', p_m: [0, 0, 0] }, sample(2)])).toBe(true);
    expect(s.list().map((e) => [e.agent, e.active])).toEqual([[2, false]]);
    s.clear();
    expect(s.size).toBe(0);
    expect(s.started).toBe(0);
  });
});

describe('avoidanceText', () => {
  it('names one, two or three neighbours', () => {
    const e = { agent: 3, fence: false, since_t_s: 1, active: true };
    expect(avoidanceText({ ...e, with: [5] })).toBe('agent 3 gives way to 5');
    expect(avoidanceText({ ...e, with: [5, 2] })).toBe('agent 3 gives way to 5 and 2');
    expect(avoidanceText({ ...e, with: [5, 2, 0] })).toBe('agent 3 gives way to 5, 2 and 0');
  });
});

describe('geofenceOf and boxEdges', () => {
  it('reads safety.geofence', () => {
    expect(geofenceOf({ safety: { geofence: { min_m: [-4, -4, 0], max_m: [4, 4, 5] } } })).toEqual({ min: [-4, -4, 0], max: [4, 4, 5] });
  });
  it('is null without one or for a malformed one', () => {
    expect(geofenceOf(null)).toBeNull();
    expect(geofenceOf({})).toBeNull();
    expect(geofenceOf({ safety: { min_separation_m: 0.5 } })).toBeNull();
    expect(geofenceOf({ safety: { geofence: { min_m: [-4, -4], max_m: [4, 4, 5] } } })).toBeNull();
    expect(geofenceOf({ safety: { geofence: { min_m: [-4, -4, 6], max_m: [4, 4, 5] } } })).toBeNull();
    expect(geofenceOf({ safety: { geofence: { min_m: [-4, 'a', 0], max_m: [4, 4, 5] } } })).toBeNull();
  });
  it('gives the 12 edges of the box', () => {
    const g = { min: [-4, -3, 0], max: [4, 3, 5] } as const;
    const e = boxEdges({ min: [...g.min], max: [...g.max] });
    expect(e.length).toBe(24 * 3);
    const pts: number[][] = [];
    for (let i = 0; i < e.length; i += 3) pts.push([e[i], e[i + 1], e[i + 2]]);
    // Every point is a corner; every segment is axis-parallel and spans the box along its axis.
    const lengths = new Map<number, number>();
    for (const p of pts) expect(p.every((x, k) => x === g.min[k] || x === g.max[k])).toBe(true);
    for (let i = 0; i < pts.length; i += 2) {
      const d = pts[i].map((x, k) => Math.abs(x - pts[i + 1][k]));
      const axes = d.map((x, k) => (x > 0 ? k : -1)).filter((k) => k >= 0);
      expect(axes.length).toBe(1);
      expect(d[axes[0]]).toBe(g.max[axes[0]] - g.min[axes[0]]);
      lengths.set(axes[0], (lengths.get(axes[0]) ?? 0) + 1);
    }
    expect([...lengths.entries()].sort()).toEqual([[0, 4], [1, 4], [2, 4]]);
    // Twelve distinct edges.
    const key = (i: number) => [pts[i], pts[i + 1]].map((p) => p.join(',')).sort().join('|');
    expect(new Set(Array.from({ length: 12 }, (_, j) => key(2 * j))).size).toBe(12);
  });
});
