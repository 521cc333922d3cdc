// Collision avoidance and the geofence in the live view (docs/MATH.md §11, docs/ui.md): the
// server's `avoidance` SSE events (docs/api.md, on /telemetry and /missions/{id}/telemetry)
// open an agent's episode, naming the neighbour it gives way to (`with`) or the fence, once
// per episode and neighbour, and the same agent's event with "released": true closes it; each
// telemetry sample's `safety_active` and `geofence_limited` say whether the filter changed the
// agent's command, or a fence face held it, at that sample. And the mission's
// `safety.geofence` box with the edges the scene draws. Pure logic, no DOM.

import { missionEventData } from './json';
import type { JsonObject, Vec3 } from './mission';
import type { AgentTelemetry } from './telemetry';

// eslint-disable-next-line @typescript-eslint/no-explicit-any
type Any = any;

/** One engaged agent: in an episode (events) or active at its newest sample. */
export interface AvoidanceEntry {
  agent: number;
  /** Neighbours it gives way to in this episode, in the order the events named them. */
  with: number[];
  /** The fence held it in this episode (an event), or holds it at its newest sample. */
  fence: boolean;
  /** Mission time of the episode's first event; null when only its samples show it. */
  since_t_s: number | null;
  /** Its newest sample has safety_active. */
  active: boolean;
}

interface Episode {
  with: number[];
  fence: boolean;
  since_t_s: number;
}

export class AvoidanceState {
  private episodes = new Map<number, Episode>();
  private active = new Set<number>();
  private limited = new Set<number>();
  /** Episodes opened since the last clear() (their first event). */
  started = 0;

  clear(): void {
    this.episodes.clear();
    this.active.clear();
    this.limited.clear();
    this.started = 0;
  }

  /**
   * Applies one `avoidance` event's data (a JSON string or object) for mission `missionId`;
   * returns true when the listed agents changed. Malformed data and other missions' events
   * are ignored.
   */
  apply(data: string | Any, missionId: string | null): boolean {
    const d: Any = missionEventData(data, missionId);
    if (!d || typeof d.agent !== 'number') return false;
    if (d.released === true) return this.episodes.delete(d.agent);
    const withId = typeof d.with === 'number' ? d.with : null;
    const fence = d.fence === true;
    if (withId === null && !fence) return false;
    let e = this.episodes.get(d.agent);
    if (!e) {
      e = { with: [], fence: false, since_t_s: Number(d.t_s) };
      this.episodes.set(d.agent, e);
      this.started++;
    }
    if (withId !== null && !e.with.includes(withId)) e.with.push(withId);
    if (fence) e.fence = true;
    return true;
  }

  /** Takes the newest samples' flags; returns true when the set of flagged agents changed. */
  samples(agents: readonly AgentTelemetry[]): boolean {
    let changed = false;
    const set = (s: Set<number>, id: number, on: boolean) => {
      if (on === s.has(id)) return;
      if (on) s.add(id);
      else s.delete(id);
      changed = true;
    };
    for (const a of agents) {
      set(this.active, a.id, a.safety_active === true);
      set(this.limited, a.id, a.geofence_limited === true);
    }
    return changed;
  }

  /** The engaged agents by id: in an episode, or active or held by the fence at their newest sample. */
  list(): AvoidanceEntry[] {
    const ids = new Set<number>([...this.episodes.keys(), ...this.active, ...this.limited]);
    return [...ids]
      .sort((a, b) => a - b)
      .map((agent) => {
        const e = this.episodes.get(agent);
        return {
          agent,
          with: e ? [...e.with] : [],
          fence: (e?.fence ?? false) || this.limited.has(agent),
          since_t_s: e ? e.since_t_s : null,
          active: this.active.has(agent),
        };
      });
  }

  /** [agent, neighbour] of every episode's neighbours: the lines the scene draws. */
  links(): [number, number][] {
    const out: [number, number][] = [];
    for (const [agent, e] of this.episodes) for (const w of e.with) out.push([agent, w]);
    return out;
  }

  get size(): number {
    return this.list().length;
  }
}

/** "agent 3 gives way to 5", "agent 3 gives way to 5 and 2", "agent 4 held by the fence". */
export function avoidanceText(e: AvoidanceEntry): string {
  const parts: string[] = [];
  if (e.with.length) {
    const w = e.with.map(String);
    parts.push(`gives way to ${w.length > 1 ? `${w.slice(0, -1).join(', ')} and ${w[w.length - 1]}` : w[0]}`);
  }
  if (e.fence) parts.push('held by the fence');
  if (!parts.length) parts.push('avoiding');
  return `agent ${e.agent} ${parts.join(', ')}`;
}

export interface Geofence {
  min: Vec3;
  max: Vec3;
}

function vec3(v: unknown): Vec3 | null {
  if (!Array.isArray(v) || v.length !== 3 || !v.every((x) => typeof x === 'number' && Number.isFinite(x))) return null;
  return [v[0], v[1], v[2]];
}

/** The mission's `safety.geofence` box, or null without one (or a malformed one). */
export function geofenceOf(m: JsonObject | null | undefined): Geofence | null {
  const g = m && typeof m === 'object' && m.safety && typeof m.safety === 'object' ? m.safety.geofence : null;
  if (!g || typeof g !== 'object') return null;
  const min = vec3(g.min_m);
  const max = vec3(g.max_m);
  if (!min || !max || min.some((x, i) => !(x < max[i]))) return null;
  return { min, max };
}

/**
 * The box's 12 edges as line-segment endpoints: 24 points, x y z each (a THREE.LineSegments
 * position buffer). The four bottom edges, the four top edges, the four verticals.
 */
export function boxEdges(g: Geofence): Float32Array {
  const [x0, y0, z0] = g.min;
  const [x1, y1, z1] = g.max;
  const ring = (z: number) => [x0, y0, z, x1, y0, z, x1, y0, z, x1, y1, z, x1, y1, z, x0, y1, z, x0, y1, z, x0, y0, z];
  const up: number[] = [];
  for (const [x, y] of [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) up.push(x, y, z0, x, y, z1);
  return new Float32Array([...ring(z0), ...ring(z1), ...up]);
}
