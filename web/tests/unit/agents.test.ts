// The agents panel's reading of GET /api/v1/agents: age and rejected-sample counts from the
// server's shape (docs/api.md), tolerant of missing fields.
import { describe, expect, it } from 'vitest';
import { ageSeconds, clockText, rejectedCounts } from '../../src/agents';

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

describe('clockText', () => {
  it('shows the offset to the issuer with its error bound', () => {
    expect(clockText({ id: 1, health: { clock_state: 'synced', clock_offset_ms: 49.87, clock_error_ms: 0.21 } } as never)).toEqual({
      text: '+49.9 ms (±0.2)',
      warn: false,
    });
    expect(clockText({ id: 1, health: { clock_state: 'synced', clock_offset_ms: -250.04, clock_error_ms: 0.1 } } as never).text).toBe(
      '-250.0 ms (±0.1)',
    );
  });
  it('warns when the agent refuses or waits for its mission for its clock', () => {
    expect(clockText({ id: 1, health: { clock_state: 'refused', clock_offset_ms: 2000.1, clock_error_ms: 0.3 } } as never)).toEqual({
      text: 'refused: +2000.1 ms (±0.3)',
      warn: true,
    });
    expect(clockText({ id: 1, health: { clock_state: 'waiting', clock_offset_ms: null, clock_error_ms: null } } as never)).toEqual({
      text: 'waiting for an estimate',
      warn: true,
    });
  });
  it('is a dash without an estimate or a health block', () => {
    expect(clockText({ id: 1 })).toEqual({ text: '–', warn: false });
  });
});
