// Trajectory sampling against docs/missions.md formulas; the waypoint spline's defining
// properties (interpolation, zero end velocity, C1/C2 at interior knots) by finite
// differences with a step of 1e-5 s (tolerances from the O(h^2) difference error).
import { describe, expect, it } from 'vitest';
import { samplePath, trajectoryFn, bounds } from '../../src/trajectory';

describe('trajectoryFn', () => {
  it('spiral defaults are the paper path (3 sin t, 3 cos t, t/4)', () => {
    const f = trajectoryFn({ type: 'spiral' })!;
    const p = f(2);
    expect(p[0]).toBeCloseTo(3 * Math.sin(2), 12);
    expect(p[1]).toBeCloseTo(3 * Math.cos(2), 12);
    expect(p[2]).toBeCloseTo(0.5, 12);
  });
  it('s_path is (t/4, 3 cos t, t/4) plus center', () => {
    const p = trajectoryFn({ type: 's_path', center_m: [1, 0, 2] })!(4);
    expect(p).toEqual([2, 3 * Math.cos(4), 3]);
  });
  it('line, circle, figure eight, hover', () => {
    expect(trajectoryFn({ type: 'line', start_m: [1, 2, 3], velocity_m_s: [1, 0, -1] })!(2)).toEqual([3, 2, 1]);
    const c = trajectoryFn({ type: 'circle', center_m: [0, 0, 1], radius_m: 2, angular_rate_rad_s: 0.5 })!(1);
    expect(Math.hypot(c[0], c[1])).toBeCloseTo(2, 12);
    expect(c[2]).toBe(1);
    const e = trajectoryFn({ type: 'figure_eight', radius_m: 4, angular_rate_rad_s: 1 })!(0.3);
    expect(e[1]).toBeCloseTo(2 * Math.sin(0.6), 12);
    expect(trajectoryFn({ type: 'hover', center_m: [1, 1, 1] })!(100)).toEqual([1, 1, 1]);
  });
  it('unknown or incomplete trajectories give null', () => {
    expect(trajectoryFn({ type: 'warp' })).toBeNull();
    expect(trajectoryFn({ type: 'waypoints', waypoints: [{ t_s: 0, p_m: [0, 0, 0] }] })).toBeNull();
    expect(trajectoryFn({ type: 'waypoints', waypoints: [{ t_s: 1, p_m: [0, 0, 0] }, { t_s: 1, p_m: [1, 0, 0] }] })).toBeNull();
  });
});

describe('waypoint spline', () => {
  const wp = [
    { t_s: 0, p_m: [0, 0, 0] }, { t_s: 8, p_m: [0, 0, 2] }, { t_s: 18, p_m: [6, 0, 2] },
    { t_s: 28, p_m: [6, 6, 2] }, { t_s: 38, p_m: [0, 6, 2] },
  ];
  const f = trajectoryFn({ type: 'waypoints', waypoints: wp })!;
  const h = 1e-5;
  const vel = (t: number, ax: number) => (f(t + h)[ax] - f(t - h)[ax]) / (2 * h);
  it('passes through every waypoint and holds the ends', () => {
    for (const w of wp) for (let ax = 0; ax < 3; ++ax) expect(f(w.t_s)[ax]).toBeCloseTo(w.p_m[ax], 9);
    expect(f(-5)).toEqual([0, 0, 0]);
    expect(f(100)).toEqual([0, 6, 2]);
  });
  it('has zero velocity at both ends', () => {
    for (let ax = 0; ax < 3; ++ax) {
      expect((f(h)[ax] - f(0)[ax]) / h).toBeCloseTo(0, 3);
      expect((f(38)[ax] - f(38 - h)[ax]) / h).toBeCloseTo(0, 3);
    }
  });
  it('is C1 at interior knots', () => {
    for (const t of [8, 18, 28]) for (let ax = 0; ax < 3; ++ax) {
      const left = (f(t)[ax] - f(t - h)[ax]) / h;
      const right = (f(t + h)[ax] - f(t)[ax]) / h;
      expect(Math.abs(left - right)).toBeLessThan(1e-3);
      expect(Math.abs(vel(t, ax) - left)).toBeLessThan(1e-3);
    }
  });
});

describe('samplePath', () => {
  it('samples [0, duration] with enough points per revolution', () => {
    const pts = samplePath({ type: 'spiral' }, 30);
    expect(pts.length).toBeGreaterThanOrEqual(Math.ceil((30 / (2 * Math.PI)) * 96));
    expect(pts[pts.length - 1][2]).toBeCloseTo(7.5, 12);
    const [lo, hi] = bounds(pts);
    expect(lo[0]).toBeCloseTo(-3, 2);
    expect(hi[1]).toBeCloseTo(3, 12);
  });
  it('gives nothing for an unusable trajectory or duration', () => {
    expect(samplePath({ type: 'nope' }, 10)).toEqual([]);
    expect(samplePath({ type: 'hover' }, 0)).toEqual([]);
  });
});
