// The separation pairs of the live view (the server's `separation` SSE events) and the
// closest approach from a mission's metrics; the formation plot's envelope above 24 followers.
import { describe, expect, it } from 'vitest';
import { SeparationPairs, closestApproach, pairText } from '../../src/separation';
import { envelope } from '../../src/telemetry';

describe('SeparationPairs', () => {
  const ev = (o: object) => JSON.stringify({ mission_id: 'm-000001', distance_m: 0.42, limit_m: 0.5, t_s: 12.3, ...o });
  it('opens a pair, keyed without order, and clears it', () => {
    const p = new SeparationPairs();
    expect(p.apply(ev({ a: 2, b: 1 }), 'm-000001')).toBe(true);
    expect(p.list()).toEqual([{ a: 1, b: 2, distance_m: 0.42, limit_m: 0.5, t_s: 12.3 }]);
    expect(p.apply(ev({ a: 1, b: 2, distance_m: 0.3 }), 'm-000001')).toBe(true);
    expect(p.size).toBe(1);
    expect(p.list()[0].distance_m).toBe(0.3);
    expect(p.apply(ev({ a: 1, b: 2, cleared: true }), 'm-000001')).toBe(true);
    expect(p.size).toBe(0);
    expect(p.apply(ev({ a: 1, b: 2, cleared: true }), 'm-000001')).toBe(false);
  });
  it('ignores other missions and malformed data', () => {
    const p = new SeparationPairs();
    expect(p.apply(ev({ a: 1, b: 2, mission_id: 'm-000002' }), 'm-000001')).toBe(false);
    expect(p.apply('{not json', 'm-000001')).toBe(false);
    expect(p.apply(JSON.stringify({ a: 1 }), 'm-000001')).toBe(false);
    expect(p.size).toBe(0);
  });
  it('lists the closest pair first and formats it', () => {
    const p = new SeparationPairs();
    p.apply(ev({ a: 3, b: 4, distance_m: 0.45 }), null);
    p.apply(ev({ a: 1, b: 2, distance_m: 0.42 }), null);
    expect(p.list().map(pairText)).toEqual(['1–2: 0.420 m (limit 0.50 m) at 12.3 s', '3–4: 0.450 m (limit 0.50 m) at 12.3 s']);
  });
});

describe('closestApproach', () => {
  it('summarizes metrics.separation', () => {
    const m = { separation: { min_separation_m: 0.4213, pair: [3, 7], at_s: 12.34, below_min_s: 0.8, limit_m: 0.5, per_agent: {} } };
    expect(closestApproach(m)).toBe('closest approach 0.421 m between 3 and 7 at 12.3 s (minimum 0.50 m, 0.8 s below it)');
  });
  it('is null without it', () => {
    expect(closestApproach({ agents: [] })).toBeNull();
    expect(closestApproach(undefined)).toBeNull();
  });
});

describe('envelope', () => {
  it('max, median and min of the non-null values per time index', () => {
    const [hi, med, lo] = envelope([[1, null, 3], [2, null, null], [4, null, 5], [3, null, 1]], 3);
    expect(hi).toEqual([4, null, 5]);
    expect(med).toEqual([2.5, null, 3]);
    expect(lo).toEqual([1, null, 1]);
  });
});
