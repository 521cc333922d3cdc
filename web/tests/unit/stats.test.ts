// The live stream's counters (window.__swarmStats): ids in order, gaps, lags.
import { describe, expect, it } from 'vitest';
import { StreamStats } from '../../src/stats';

describe('StreamStats', () => {
  it('counts batches, gaps and out-of-order ids', () => {
    const s = new StreamStats();
    for (const id of ['5', '6', '9', '8', '10', undefined]) s.batch(id, undefined, 0, 0.5);
    const v = s.snapshot();
    expect(v.batches).toBe(6);
    expect(v.firstId).toBe(5);
    expect(v.lastId).toBe(10);
    expect(v.missed).toBe(2); // 7 and 8 were skipped when 9 came; the late 8 does not refill them
    expect(v.outOfOrder).toBe(1);
    expect(v.noId).toBe(1);
    expect(v.handleMs).toBeCloseTo(3, 12);
    expect(v.lagCount).toBe(0);
  });
  it('records the lag of every batch in a bounded ring and resets', () => {
    const s = new StreamStats();
    const built = 1736942403264000000;
    for (let i = 0; i < 5000; ++i) s.batch(String(i + 1), built + i * 40e6, built / 1e6 + i * 40 + (i % 7), 0);
    expect(s.snapshot().lagCount).toBe(5000);
    expect(s.snapshot().missed).toBe(0);
    const all = s.lags();
    expect(all).toHaveLength(4096);
    expect(all[all.length - 1]).toBeCloseTo(4999 % 7, 3);
    expect(s.lags(4998)).toHaveLength(2);
    expect(s.snapshot().lastBuiltMs).toBeCloseTo(built / 1e6 + 4999 * 40, 3);
    s.reset();
    expect(s.snapshot()).toMatchObject({ batches: 0, firstId: -1, lastId: -1, lagCount: 0 });
  });
});
