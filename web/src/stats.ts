// Counters of the live view's telemetry stream, for benchmarks and diagnostics
// (window.__swarmStats, tests/browser/bench_ui_agents.mjs). Pure logic, no DOM: a few
// additions per batch, nothing that would show up in what it measures.

/** What a reader gets: a copy, so reading cannot change the counters. */
export interface StreamStatsSnapshot {
  /** Telemetry batches received (SSE `event: telemetry`) since the mission was chosen. */
  batches: number;
  /** SSE ids of the first and the newest batch (-1: none yet). */
  firstId: number;
  lastId: number;
  /** Ids skipped between consecutive batches (a gap of k ids adds k). */
  missed: number;
  /** Batches whose id was not above the previous one. */
  outOfOrder: number;
  /** Batches without a numeric id. */
  noId: number;
  /** The newest batch's `built_ns` [ms since the epoch] and when it was handled (Date.now()). */
  lastBuiltMs: number;
  lastRecvMs: number;
  /** Main-thread time spent handling batches (parse, store, scene update) [ms]. */
  handleMs: number;
  /** Lags (handled - built) recorded so far; read them with lags(from). */
  lagCount: number;
}

const RING = 4096;

export class StreamStats {
  private s: StreamStatsSnapshot = StreamStats.empty();
  private ring = new Float64Array(RING);

  private static empty(): StreamStatsSnapshot {
    return { batches: 0, firstId: -1, lastId: -1, missed: 0, outOfOrder: 0, noId: 0, lastBuiltMs: NaN, lastRecvMs: NaN, handleMs: 0, lagCount: 0 };
  }

  reset(): void {
    this.s = StreamStats.empty();
  }

  /** One batch: its SSE id, its `built_ns`, when it was handled and how long that took. */
  batch(id: string | undefined, builtNs: number | undefined, recvMs: number, handleMs: number): void {
    const s = this.s;
    s.batches++;
    s.handleMs += handleMs;
    s.lastRecvMs = recvMs;
    const k = id !== undefined && /^\d+$/.test(id) ? Number(id) : NaN;
    if (Number.isNaN(k)) s.noId++;
    else {
      if (s.firstId < 0) s.firstId = k;
      if (s.lastId >= 0 && k <= s.lastId) s.outOfOrder++;
      else {
        if (s.lastId >= 0) s.missed += k - s.lastId - 1;
        s.lastId = k;
      }
    }
    if (builtNs !== undefined && Number.isFinite(builtNs)) {
      s.lastBuiltMs = builtNs / 1e6;
      this.ring[s.lagCount % RING] = recvMs - s.lastBuiltMs;
      s.lagCount++;
    }
  }

  snapshot(): StreamStatsSnapshot {
    return { ...this.s };
  }

  /** The lags [ms] recorded from the `from`-th on (at most the newest 4096). */
  lags(from = 0): number[] {
    const n = this.s.lagCount;
    const start = Math.max(from, n - RING, 0);
    const out: number[] = [];
    for (let i = start; i < n; ++i) out.push(this.ring[i % RING]);
    return out;
  }
}
