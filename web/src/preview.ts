// Top-down previews for the editor (2-D canvas): the formation slots in the leader's yaw
// frame, and the leader's path in the world frame with its height profile.

import { formationSlots, leaderId, leaderStart, missionDuration, type JsonObject, type Vec3 } from './mission';
import { bounds, samplePath } from './trajectory';
import { agentColor } from './dom';

const FG = '#c9d1d9';
const GRID = 'rgba(201, 209, 217, 0.10)';
const AXIS = 'rgba(201, 209, 217, 0.35)';

function setup(canvas: HTMLCanvasElement): CanvasRenderingContext2D {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || 320;
  const hgt = canvas.clientHeight || 240;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(hgt * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(hgt * dpr);
  }
  const ctx = canvas.getContext('2d')!;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, hgt);
  return ctx;
}

/** Maps world x right, y up into a canvas box, equal scale, with a margin. */
class View {
  s: number;
  ox: number;
  oy: number;
  constructor(
    lo: [number, number],
    hi: [number, number],
    readonly w: number,
    readonly hgt: number,
    margin = 28,
  ) {
    const dx = Math.max(hi[0] - lo[0], 1);
    const dy = Math.max(hi[1] - lo[1], 1);
    this.s = Math.min((w - 2 * margin) / dx, (hgt - 2 * margin) / dy);
    this.ox = w / 2 - ((lo[0] + hi[0]) / 2) * this.s;
    this.oy = hgt / 2 + ((lo[1] + hi[1]) / 2) * this.s;
  }
  x(x: number): number {
    return this.ox + x * this.s;
  }
  y(y: number): number {
    return this.oy - y * this.s;
  }
}

function niceStep(span: number): number {
  const raw = span / 6;
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (raw <= m * p) return m * p;
  return 10 * p;
}

function grid(ctx: CanvasRenderingContext2D, v: View, unitLabel = 'm'): void {
  const x0 = (0 - v.ox) / v.s;
  const x1 = (v.w - v.ox) / v.s;
  const y1 = (v.oy - 0) / v.s;
  const y0 = (v.oy - v.hgt) / v.s;
  const step = niceStep(Math.min(x1 - x0, y1 - y0));
  ctx.lineWidth = 1;
  ctx.strokeStyle = GRID;
  ctx.beginPath();
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
    ctx.moveTo(v.x(x), 0);
    ctx.lineTo(v.x(x), v.hgt);
  }
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
    ctx.moveTo(0, v.y(y));
    ctx.lineTo(v.w, v.y(y));
  }
  ctx.stroke();
  ctx.fillStyle = AXIS;
  ctx.font = '10px system-ui, sans-serif';
  ctx.fillText(`grid ${step} ${unitLabel}`, v.w - 64, v.hgt - 6);
}

/** More slots than this: the formation preview draws dots only (no ids, no leader lines). */
export const CROWD_SLOTS = 60;

/**
 * The formation seen from above in the leader's yaw frame: x forward (right), y left (up).
 * The leader at the origin, heading arrow; each slot with its id.
 */
export function drawSlots(canvas: HTMLCanvasElement, m: JsonObject): void {
  const ctx = setup(canvas);
  const w = canvas.clientWidth || 320;
  const hgt = canvas.clientHeight || 240;
  const slots = formationSlots(m);
  const xs = [0, ...slots.map((s) => s.offset[0])];
  const ys = [0, ...slots.map((s) => s.offset[1])];
  const pad = 1;
  const v = new View([Math.min(...xs) - pad, Math.min(...ys) - pad], [Math.max(...xs) + pad, Math.max(...ys) + pad], w, hgt);
  grid(ctx, v);
  // Axes of the leader frame.
  ctx.strokeStyle = AXIS;
  ctx.beginPath();
  ctx.moveTo(v.x(0), 0);
  ctx.lineTo(v.x(0), hgt);
  ctx.moveTo(0, v.y(0));
  ctx.lineTo(w, v.y(0));
  ctx.stroke();
  ctx.fillStyle = AXIS;
  ctx.font = '11px system-ui, sans-serif';
  ctx.fillText('x forward →', w - 80, v.y(0) - 6);
  ctx.fillText('↑ y left', v.x(0) + 6, 14);
  // Lines from leader to slots, and ids, unless the formation is a crowd (grid, rings).
  const crowd = slots.length > CROWD_SLOTS;
  ctx.setLineDash([4, 4]);
  ctx.strokeStyle = 'rgba(201,209,217,0.3)';
  for (const s of crowd ? [] : slots) {
    ctx.beginPath();
    ctx.moveTo(v.x(0), v.y(0));
    ctx.lineTo(v.x(s.offset[0]), v.y(s.offset[1]));
    ctx.stroke();
  }
  ctx.setLineDash([]);
  // Leader: a triangle pointing along +x.
  const r = 9;
  ctx.fillStyle = agentColor(0, true);
  ctx.beginPath();
  ctx.moveTo(v.x(0) + r * 1.4, v.y(0));
  ctx.lineTo(v.x(0) - r, v.y(0) - r);
  ctx.lineTo(v.x(0) - r, v.y(0) + r);
  ctx.closePath();
  ctx.fill();
  ctx.fillStyle = FG;
  ctx.fillText(`leader ${leaderId(m)}`, v.x(0) + 10, v.y(0) + 18);
  slots.forEach((s, i) => {
    ctx.fillStyle = agentColor(i, false);
    ctx.beginPath();
    ctx.arc(v.x(s.offset[0]), v.y(s.offset[1]), crowd ? 3 : 7, 0, 2 * Math.PI);
    ctx.fill();
    if (crowd) return;
    ctx.fillStyle = FG;
    const dz = s.dz ? ` dz ${s.dz}` : '';
    ctx.fillText(`${s.id}${dz}`, v.x(s.offset[0]) + 9, v.y(s.offset[1]) - 8);
  });
  canvas.dataset.slots = String(slots.length);
  canvas.dataset.geometry = JSON.stringify(slots.map((s) => ({ id: s.id, x: +s.offset[0].toFixed(6), y: +s.offset[1].toFixed(6), dz: s.dz })));
}

/**
 * The leader's path from above (x right, y up) with its start and end, the leader's start
 * point, and underneath the height z(t) over the mission.
 */
export function drawPath(canvas: HTMLCanvasElement, m: JsonObject): void {
  const ctx = setup(canvas);
  const w = canvas.clientWidth || 320;
  const hgt = canvas.clientHeight || 260;
  const duration = missionDuration(m);
  const pts = samplePath(m.trajectory, duration);
  canvas.dataset.points = String(pts.length);
  if (!pts.length) {
    ctx.fillStyle = FG;
    ctx.font = '12px system-ui, sans-serif';
    ctx.fillText('no path to preview (incomplete trajectory)', 12, 24);
    return;
  }
  const topH = Math.round(hgt * 0.72);
  const ls = leaderStart(m);
  const [lo, hi] = bounds([...pts, ls]);
  const v = new View([lo[0] - 0.5, lo[1] - 0.5], [hi[0] + 0.5, hi[1] + 0.5], w, topH, 22);
  grid(ctx, v);
  ctx.strokeStyle = '#58a6ff';
  ctx.lineWidth = 2;
  ctx.beginPath();
  pts.forEach((p, i) => (i ? ctx.lineTo(v.x(p[0]), v.y(p[1])) : ctx.moveTo(v.x(p[0]), v.y(p[1]))));
  ctx.stroke();
  const dot = (p: Vec3, color: string, label: string) => {
    ctx.fillStyle = color;
    ctx.beginPath();
    ctx.arc(v.x(p[0]), v.y(p[1]), 5, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillStyle = FG;
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillText(label, v.x(p[0]) + 7, v.y(p[1]) + 4);
  };
  dot(pts[0], '#3fb950', 't = 0');
  dot(pts[pts.length - 1], '#f85149', `t = ${duration} s`);
  dot(ls, agentColor(0, true), 'leader start');
  ctx.fillStyle = AXIS;
  ctx.fillText('x →', w - 30, topH - 18);
  ctx.fillText('↑ y', 6, 14);
  // Height profile.
  const y0 = topH + 8;
  const hh = hgt - y0 - 14;
  const zs = pts.map((p) => p[2]);
  const zmin = Math.min(...zs, 0);
  const zmax = Math.max(...zs, zmin + 1);
  ctx.strokeStyle = GRID;
  ctx.strokeRect(22, y0, w - 44, hh);
  ctx.strokeStyle = '#d2a8ff';
  ctx.beginPath();
  pts.forEach((p, i) => {
    const x = 22 + ((w - 44) * i) / (pts.length - 1);
    const y = y0 + hh - ((p[2] - zmin) / (zmax - zmin)) * hh;
    if (i) ctx.lineTo(x, y);
    else ctx.moveTo(x, y);
  });
  ctx.stroke();
  ctx.fillStyle = AXIS;
  ctx.fillText(`z ${zmin.toFixed(1)}…${zmax.toFixed(1)} m over 0…${duration} s`, 26, hgt - 2);
}
