// The agents panel's reading of GET /api/v1/agents: age and rejected-sample counts from the
// server's shape (docs/api.md), tolerant of missing fields.
import { describe, expect, it } from 'vitest';
import { ageSeconds, rejectedCounts } from '../../src/agents';

describe('ageSeconds', () => {
  it('prefers the server-computed age', () => {
    expect(ageSeconds({ id: 1, last_seen_age_s: 0.4, last_seen: '2000-01-01T00:00:00Z' })).toBe(0.4);
  });
  it('falls back to the timestamp', () => {
    const now = Date.parse('2026-01-01T00:00:10Z');
    expect(ageSeconds({ id: 1, last_seen: '2026-01-01T00:00:08Z' }, now)).toBeCloseTo(2, 9);
    expect(ageSeconds({ id: 1, last_seen: now - 3000 }, now)).toBeCloseTo(3, 9);
    expect(ageSeconds({ id: 1 })).toBeNull();
  });
});

describe('rejectedCounts', () => {
  it('reads the leader-sample rejections from the health block', () => {
    const r = rejectedCounts({
      id: 2,
      health: { leader_non_finite: 1, leader_out_of_order: 2, leader_implausible: 0, leader_wrong_sender: 4 },
    } as never);
    expect(r).toEqual({ non_finite: 1, out_of_order: 2, implausible: 0, wrong_sender: 4, total: 7 });
  });
  it('is zero without a health block', () => {
    expect(rejectedCounts({ id: 0 })).toEqual({ total: 0 });
  });
});
