// Telemetry: the SSE wire format (docs/api.md), a streaming SSE parser for fetch bodies,
// and a columnar store the plots read from. Pure logic, no DOM.

import type { Vec3 } from './mission';

export interface AgentTelemetry {
  id: number;
  role: string; // "leader" | "follower" | "idle"
  status: string;
  p_m: Vec3;
  v_m_s?: Vec3;
  euler_rad?: Vec3;
  u?: [number, number, number, number];
  p_ref_m?: Vec3;
  /** Error vector, when the server sends one. */
  error_m?: Vec3;
  /** |error| [m]: the server's telemetry sends the norm (leader: |p - p_ref|, follower: |p - p_slot|). */
  error_norm_m?: number | null;
  rotor_saturated?: boolean;
  u_saturated?: boolean;
  /** Its safety filter changed its command at this sample (docs/MATH.md §11); false in logs
   *  from before collision avoidance. */
  safety_active?: boolean;
  /** A geofence face held it at this sample; false in older logs. */
  geofence_limited?: boolean;
  surfaces?: number[];
  leader_id?: number;
}

export interface Frame {
  t_s: number;
  mission_id?: number | string;
  /** When the server built the batch (CLOCK_REALTIME, ns; precise to ~0.3 us as a double). */
  built_ns?: number;
  agents: AgentTelemetry[];
}

export interface SseEvent {
  event: string;
  data: string;
  id?: string;
}

/**
 * Incremental text/event-stream parser (WHATWG "server-sent events" rules: lines end in
 * LF, CR or CRLF, a blank line dispatches, "data" lines join with LF, ":" is a comment).
 */
export class SseParser {
  private buf = '';
  private event = '';
  private data: string[] = [];
  private id: string | undefined;
  private lastCr = false;

  /** Feeds a chunk; returns the events completed by it. */
  push(chunk: string): SseEvent[] {
    const out: SseEvent[] = [];
    let s = chunk;
    if (this.lastCr && s.startsWith('\n')) s = s.slice(1);
    this.lastCr = false;
    this.buf += s;
    for (;;) {
      const m = /\r\n|\r|\n/.exec(this.buf);
      if (!m) break;
      if (m[0] === '\r' && m.index === this.buf.length - 1) {
        // A lone CR at the end may be the first half of CRLF split across chunks.
        this.lastCr = true;
      }
      const line = this.buf.slice(0, m.index);
      this.buf = this.buf.slice(m.index + m[0].length);
      this.line(line, out);
    }
    return out;
  }

  private line(line: string, out: SseEvent[]): void {
    if (line === '') {
      if (this.data.length) out.push({ event: this.event || 'message', data: this.data.join('\n'), id: this.id });
      this.event = '';
      this.data = [];
      return;
    }
    if (line.startsWith(':')) return;
    const colon = line.indexOf(':');
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? '' : line.slice(colon + 1);
    if (value.startsWith(' ')) value = value.slice(1);
    if (field === 'data') this.data.push(value);
    else if (field === 'event') this.event = value;
    else if (field === 'id') this.id = value;
  }
}

function vec(v: unknown): Vec3 | undefined {
  return Array.isArray(v) && v.length >= 3 ? [Number(v[0]), Number(v[1]), Number(v[2])] : undefined;
}

// eslint-disable-next-line @typescript-eslint/no-explicit-any
function agentOf(a: any): AgentTelemetry | null {
  if (!a || typeof a !== 'object') return null;
  const p = vec(a.p_m);
  if (typeof a.id !== 'number' || !p) return null;
  const u = Array.isArray(a.u) && a.u.length >= 4 ? (a.u.slice(0, 4).map(Number) as [number, number, number, number]) : undefined;
  return {
    id: a.id,
    role: String(a.role ?? ''),
    status: String(a.status ?? ''),
    p_m: p,
    v_m_s: vec(a.v_m_s),
    euler_rad: vec(a.euler_rad),
    u,
    p_ref_m: vec(a.p_ref_m),
    error_m: vec(a.error_m),
    error_norm_m:
      typeof a.error_m === 'number' ? a.error_m : a.error_m === null ? null : typeof a.error_norm_m === 'number' ? a.error_norm_m : undefined,
    rotor_saturated: !!a.rotor_saturated,
    u_saturated: !!(a.u_saturated ?? a.command_saturated),
    safety_active: a.safety_active === true,
    geofence_limited: a.geofence_limited === true,
    surfaces: Array.isArray(a.surfaces) ? a.surfaces.map(Number) : undefined,
    leader_id: typeof a.leader_id === 'number' ? a.leader_id : undefined,
  };
}

/**
 * The frames in one `telemetry` event's data: a single frame {t_s, agents}, an array of
 * frames, or {frames: [...]} (a batch). Malformed frames are dropped.
 */
export function parseTelemetry(data: string | unknown): Frame[] {
  let v: unknown = data;
  if (typeof data === 'string') {
    try {
      v = JSON.parse(data);
    } catch {
      return [];
    }
  }
  // eslint-disable-next-line @typescript-eslint/no-explicit-any
  const list: any[] = Array.isArray(v) ? v : v && typeof v === 'object' && Array.isArray((v as any).frames) ? (v as any).frames : [v];
  const out: Frame[] = [];
  for (const f of list) {
    if (!f || typeof f !== 'object' || typeof f.t_s !== 'number' || !Array.isArray(f.agents)) continue;
    const agents = f.agents.map(agentOf).filter((a: AgentTelemetry | null): a is AgentTelemetry => a !== null);
    out.push({ t_s: f.t_s, mission_id: f.mission_id, built_ns: typeof f.built_ns === 'number' ? f.built_ns : undefined, agents });
  }
  return out;
}

export function norm3(v: Vec3 | undefined): number | null {
  return v ? Math.hypot(v[0], v[1], v[2]) : null;
}

/** An agent's error norm [m] from whichever form the frame carries. */
export function errorNorm(a: AgentTelemetry): number | null {
  if (a.error_norm_m !== undefined) return a.error_norm_m;
  return norm3(a.error_m);
}

type Col = (number | null)[];

/** Per time index: the max, median and min of the non-null values of `cols`. */
export function envelope(cols: (number | null)[][], n: number): [(number | null)[], (number | null)[], (number | null)[]] {
  const hi: (number | null)[] = new Array(n).fill(null);
  const med: (number | null)[] = new Array(n).fill(null);
  const lo: (number | null)[] = new Array(n).fill(null);
  const buf = new Float64Array(cols.length);
  for (let i = 0; i < n; ++i) {
    let k = 0;
    for (const c of cols) {
      const v = c[i];
      if (v !== null && v !== undefined) buf[k++] = v;
    }
    if (!k) continue;
    const s = buf.subarray(0, k).sort();
    lo[i] = s[0];
    hi[i] = s[k - 1];
    med[i] = k % 2 ? s[(k - 1) / 2] : (s[k / 2 - 1] + s[k / 2]) / 2;
  }
  return [hi, med, lo];
}


/**
 * Column store for the plots: one shared time axis, per agent the error norm, the four
 * control inputs and the saturation flag. Bounded: past `maxPoints` samples it keeps every
 * other sample and halves its intake rate, so a long mission costs constant memory and
 * the plots constant time.
 */
export class TelemetryStore {
  t: number[] = [];
  readonly ids: number[] = [];
  readonly roles = new Map<number, string>();
  readonly err = new Map<number, Col>();
  readonly u = new Map<number, [Col, Col, Col, Col]>();
  readonly sat = new Map<number, Col>();
  latest: Frame | null = null;
  frames = 0;
  private stride = 1;
  private skip = 0;
  version = 0;

  constructor(readonly maxPoints = 3000) {}

  clear(): void {
    this.t = [];
    this.ids.length = 0;
    this.roles.clear();
    this.err.clear();
    this.u.clear();
    this.sat.clear();
    this.latest = null;
    this.frames = 0;
    this.stride = 1;
    this.skip = 0;
    this.version++;
  }

  private ensure(id: number): void {
    if (this.err.has(id)) return;
    const pad = () => new Array<number | null>(this.t.length).fill(null);
    this.ids.push(id);
    this.ids.sort((a, b) => a - b);
    this.err.set(id, pad());
    this.u.set(id, [pad(), pad(), pad(), pad()]);
    this.sat.set(id, pad());
  }

  add(f: Frame): void {
    this.frames++;
    this.latest = f;
    for (const a of f.agents) if (a.role) this.roles.set(a.id, a.role);
    if (this.t.length && f.t_s < this.t[this.t.length - 1]) return; // out of order: scene only
    if (this.skip > 0) {
      this.skip--;
      return;
    }
    this.skip = this.stride - 1;
    for (const a of f.agents) this.ensure(a.id);
    const seen = new Set<number>();
    this.t.push(f.t_s);
    for (const a of f.agents) {
      seen.add(a.id);
      this.err.get(a.id)!.push(errorNorm(a));
      const u = this.u.get(a.id)!;
      for (let i = 0; i < 4; ++i) u[i].push(a.u ? a.u[i] : null);
      this.sat.get(a.id)!.push(a.rotor_saturated || a.u_saturated ? 1 : 0);
    }
    for (const id of this.ids) {
      if (seen.has(id)) continue;
      this.err.get(id)!.push(null);
      for (const c of this.u.get(id)!) c.push(null);
      this.sat.get(id)!.push(null);
    }
    if (this.t.length > this.maxPoints) this.decimate();
    this.version++;
  }

  private decimate(): void {
    const half = <T>(c: T[]) => c.filter((_, i) => i % 2 === 0);
    this.t = half(this.t);
    for (const id of this.ids) {
      this.err.set(id, half(this.err.get(id)!));
      this.u.set(id, this.u.get(id)!.map(half) as [Col, Col, Col, Col]);
      this.sat.set(id, half(this.sat.get(id)!));
    }
    this.stride *= 2;
    this.skip = this.stride - 1;
  }

  followers(): number[] {
    return this.ids.filter((id) => this.roles.get(id) !== 'leader');
  }

  leaders(): number[] {
    return this.ids.filter((id) => this.roles.get(id) === 'leader');
  }

  /** Count of non-null error samples of an agent (what a plot would draw). */
  points(id: number): number {
    return (this.err.get(id) ?? []).reduce<number>((k, v) => k + (v === null ? 0 : 1), 0);
  }

  /** Time intervals [t0, t1] where an agent's rotors or commands were saturated. */
  saturatedIntervals(id: number): [number, number][] {
    const s = this.sat.get(id);
    if (!s) return [];
    const out: [number, number][] = [];
    let start = -1;
    for (let i = 0; i < s.length; ++i) {
      if (s[i] === 1 && start < 0) start = i;
      if (s[i] !== 1 && start >= 0) {
        out.push([this.t[start], this.t[i - 1]]);
        start = -1;
      }
    }
    if (start >= 0) out.push([this.t[start], this.t[s.length - 1]]);
    return out;
  }
}
