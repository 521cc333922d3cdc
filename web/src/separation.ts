// Pairs of agents closer than the mission's minimum separation: the server's `separation`
// SSE events (docs/api.md, on /telemetry and /missions/{id}/telemetry) open a pair and the
// same event with "cleared": true closes it; and the closest approach of a finished mission
// (its metrics' `separation`). Pure logic, no DOM.

import { missionEventData } from './json';
import { fmt } from './dom';
import type { SeparationPair } from './scene';

// eslint-disable-next-line @typescript-eslint/no-explicit-any
type Any = any;

export class SeparationPairs {
  private pairs = new Map<string, SeparationPair>();

  clear(): void {
    this.pairs.clear();
  }

  /**
   * Applies one event's data (a JSON string or object) for mission `missionId`; returns true
   * when the set of pairs changed. Malformed data and other missions' events are ignored.
   */
  apply(data: string | Any, missionId: string | null): boolean {
    const d: Any = missionEventData(data, missionId);
    if (!d || typeof d.a !== 'number' || typeof d.b !== 'number') return false;
    const key = `${Math.min(d.a, d.b)}-${Math.max(d.a, d.b)}`;
    if (d.cleared === true) return this.pairs.delete(key);
    this.pairs.set(key, {
      a: Math.min(d.a, d.b),
      b: Math.max(d.a, d.b),
      distance_m: Number(d.distance_m),
      limit_m: Number(d.limit_m),
      t_s: Number(d.t_s),
    });
    return true;
  }

  list(): SeparationPair[] {
    return [...this.pairs.values()].sort((x, y) => x.distance_m - y.distance_m);
  }

  get size(): number {
    return this.pairs.size;
  }
}

/** One line per pair: "1–2: 0.420 m (limit 0.50 m) at 12.3 s". */
export function pairText(p: SeparationPair): string {
  return `${p.a}–${p.b}: ${fmt(p.distance_m, 3)} m (limit ${fmt(p.limit_m, 2)} m) at ${fmt(p.t_s, 1)} s`;
}

/**
 * The closest approach from a mission's metrics (`metrics.separation`: min_separation_m,
 * pair, at_s, below_min_s, limit_m), or null when the metrics have none.
 */
export function closestApproach(metrics: Any): string | null {
  const s = metrics && typeof metrics === 'object' ? metrics.separation : null;
  if (!s || typeof s !== 'object' || typeof s.min_separation_m !== 'number') return null;
  const pair = Array.isArray(s.pair) && s.pair.length === 2 ? ` between ${s.pair[0]} and ${s.pair[1]}` : '';
  const at = typeof s.at_s === 'number' ? ` at ${fmt(s.at_s, 1)} s` : '';
  const lim = typeof s.limit_m === 'number' ? ` (minimum ${fmt(s.limit_m, 2)} m` : '';
  const below = typeof s.below_min_s === 'number' ? `${lim ? ', ' : ' ('}${fmt(s.below_min_s, 1)} s below it)` : lim ? ')' : '';
  return `closest approach ${fmt(s.min_separation_m, 3)} m${pair}${at}${lim}${below}`;
}
