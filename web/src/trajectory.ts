// Reference paths for previews and the 3-D scene: the same formulas as
// core/src/trajectory.cpp (docs/missions.md "trajectory"), including the clamped cubic
// spline of a waypoints trajectory (zero velocity at both ends, C2 inside).

import type { JsonObject, Vec3 } from './mission';

export type PathFn = (t_s: number) => Vec3;

function n(v: unknown, d: number): number {
  return typeof v === 'number' && Number.isFinite(v) ? v : d;
}

function v3(v: unknown, d: Vec3): Vec3 {
  return Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number') ? [v[0], v[1], v[2]] : d;
}

interface Segment {
  t0: number;
  a: Vec3;
  b: Vec3;
  c: Vec3;
  d: Vec3;
}

interface Waypoint {
  t_s: number;
  p_m: Vec3;
}

/** Clamped cubic spline segments through the waypoints (Thomas algorithm, as in core). */
export function clampedSpline(w: Waypoint[]): Segment[] {
  const nseg = w.length - 1;
  if (nseg < 1) return [];
  const h: number[] = [];
  for (let i = 0; i < nseg; ++i) h.push(w[i + 1].t_s - w[i].t_s);
  const seg: Segment[] = [];
  const M: Vec3[] = [];
  for (let i = 0; i <= nseg; ++i) M.push([0, 0, 0]);
  for (let ax = 0; ax < 3; ++ax) {
    const lower = new Array<number>(nseg + 1).fill(0);
    const diag = new Array<number>(nseg + 1).fill(0);
    const upper = new Array<number>(nseg + 1).fill(0);
    const rhs = new Array<number>(nseg + 1).fill(0);
    const p = (i: number) => w[i].p_m[ax];
    diag[0] = 2 * h[0];
    upper[0] = h[0];
    rhs[0] = 6 * ((p(1) - p(0)) / h[0]);
    for (let i = 1; i < nseg; ++i) {
      lower[i] = h[i - 1];
      diag[i] = 2 * (h[i - 1] + h[i]);
      upper[i] = h[i];
      rhs[i] = 6 * ((p(i + 1) - p(i)) / h[i] - (p(i) - p(i - 1)) / h[i - 1]);
    }
    lower[nseg] = h[nseg - 1];
    diag[nseg] = 2 * h[nseg - 1];
    rhs[nseg] = -6 * ((p(nseg) - p(nseg - 1)) / h[nseg - 1]);
    for (let i = 1; i <= nseg; ++i) {
      const m = lower[i] / diag[i - 1];
      diag[i] -= m * upper[i - 1];
      rhs[i] -= m * rhs[i - 1];
    }
    M[nseg][ax] = rhs[nseg] / diag[nseg];
    for (let i = nseg - 1; i >= 0; --i) M[i][ax] = (rhs[i] - upper[i] * M[i + 1][ax]) / diag[i];
  }
  for (let i = 0; i < nseg; ++i) {
    const a = [...w[i].p_m] as Vec3;
    const b = [0, 1, 2].map(
      (ax) => (w[i + 1].p_m[ax] - w[i].p_m[ax]) / h[i] - (h[i] * (2 * M[i][ax] + M[i + 1][ax])) / 6,
    ) as Vec3;
    const c = [0, 1, 2].map((ax) => M[i][ax] / 2) as Vec3;
    const d = [0, 1, 2].map((ax) => (M[i + 1][ax] - M[i][ax]) / (6 * h[i])) as Vec3;
    seg.push({ t0: w[i].t_s, a, b, c, d });
  }
  return seg;
}

function parseWaypoints(v: unknown): Waypoint[] {
  if (!Array.isArray(v)) return [];
  const out: Waypoint[] = [];
  for (const w of v) {
    if (typeof w !== 'object' || w === null) return [];
    const t = (w as JsonObject).t_s;
    const p = (w as JsonObject).p_m;
    if (typeof t !== 'number' || !Array.isArray(p) || p.length !== 3) return [];
    if (out.length && !(t > out[out.length - 1].t_s)) return [];
    out.push({ t_s: t, p_m: [n(p[0], 0), n(p[1], 0), n(p[2], 0)] });
  }
  return out;
}

/** The reference position p(t) of a trajectory object; null if it cannot be evaluated. */
export function trajectoryFn(tr: unknown): PathFn | null {
  if (typeof tr !== 'object' || tr === null) return null;
  const s = tr as JsonObject;
  const c = v3(s.center_m, [0, 0, 0]);
  const r = n(s.radius_m, 3);
  const w = n(s.angular_rate_rad_s, 1);
  const climb = n(s.climb_rate_m_s, 0.25);
  const fwd = n(s.forward_rate_m_s, 0.25);
  switch (s.type) {
    case 'spiral':
      return (t) => [c[0] + r * Math.sin(w * t), c[1] + r * Math.cos(w * t), c[2] + climb * t];
    case 's_path':
      return (t) => [c[0] + fwd * t, c[1] + r * Math.cos(w * t), c[2] + climb * t];
    case 'line': {
      const p0 = v3(s.start_m, [0, 0, 0]);
      const v = v3(s.velocity_m_s, [0, 0, 0]);
      return (t) => [p0[0] + v[0] * t, p0[1] + v[1] * t, p0[2] + v[2] * t];
    }
    case 'circle':
      return (t) => [c[0] + r * Math.sin(w * t), c[1] + r * Math.cos(w * t), c[2]];
    case 'figure_eight':
      return (t) => [c[0] + r * Math.sin(w * t), c[1] + 0.5 * r * Math.sin(2 * w * t), c[2]];
    case 'hover':
      return () => [c[0], c[1], c[2]];
    case 'waypoints': {
      const wp = parseWaypoints(s.waypoints);
      if (wp.length < 2) return null;
      const seg = clampedSpline(wp);
      return (t) => {
        if (t < wp[0].t_s) return [...wp[0].p_m] as Vec3;
        if (t > wp[wp.length - 1].t_s) return [...wp[wp.length - 1].p_m] as Vec3;
        let lo = 0;
        let hi = seg.length - 1;
        while (lo < hi) {
          const mid = (lo + hi + 1) >> 1;
          if (seg[mid].t0 <= t) lo = mid;
          else hi = mid - 1;
        }
        const g = seg[lo];
        const dt = t - g.t0;
        return [0, 1, 2].map((ax) => g.a[ax] + dt * (g.b[ax] + dt * (g.c[ax] + dt * g.d[ax]))) as Vec3;
      };
    }
    default:
      return null;
  }
}

/**
 * Samples p(t) at `count` evenly spaced times over [0, duration]. Enough samples to follow
 * the fastest turn: at least 24 per revolution for periodic paths.
 */
export function samplePath(tr: unknown, duration_s: number, count?: number): Vec3[] {
  const f = trajectoryFn(tr);
  if (!f || !(duration_s > 0)) return [];
  const s = tr as JsonObject;
  let nPts = count ?? 0;
  if (!nPts) {
    const w = Math.abs(n(s.angular_rate_rad_s, 1));
    const revs = ['spiral', 's_path', 'circle', 'figure_eight'].includes(s.type) ? (w * duration_s) / (2 * Math.PI) : 0;
    nPts = Math.min(20000, Math.max(200, Math.ceil(revs * 96)));
  }
  const out: Vec3[] = [];
  for (let i = 0; i < nPts; ++i) out.push(f((duration_s * i) / (nPts - 1)));
  return out;
}

/** Axis-aligned bounds of a set of points: [min, max]. */
export function bounds(pts: Vec3[]): [Vec3, Vec3] {
  const lo: Vec3 = [Infinity, Infinity, Infinity];
  const hi: Vec3 = [-Infinity, -Infinity, -Infinity];
  for (const p of pts)
    for (let i = 0; i < 3; ++i) {
      if (p[i] < lo[i]) lo[i] = p[i];
      if (p[i] > hi[i]) hi[i] = p[i];
    }
  return [lo, hi];
}
