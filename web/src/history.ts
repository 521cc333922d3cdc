// History: past missions with status and final metrics; one opens into its details, the
// log and CSV downloads, and a replay from its flight log (the server replays the log
// through the telemetry endpoint; the player buffers the frames and plays, pauses and
// seeks locally).

import { revisionText } from './formationchange';
import { getMission, listMissions, logUrl, openStream, type MissionSummary, type StreamHandle } from './api';
import { clear, fmt, h, statusBadge } from './dom';
import { missionDoc } from './live';
import { closestApproach } from './separation';
import { MissionView } from './missionview';
import { parseTelemetry, type Frame } from './telemetry';
import type { JsonObject } from './mission';

/** The metrics people look at first (metrics.json keys), then the rest alphabetically. */
const FIRST_METRICS = ['tracking_rms_m', 'tracking_max_m', 'formation_rms_m', 'formation_max_m', 'settling_time_s', 'settling_time_10cm_s', 'overshoot_pct'];
const FINAL_STATUSES = ['completed', 'aborted', 'failed', 'interrupted'];

const STATUSES = ['', 'pending', 'running', 'completed', 'aborted', 'failed', 'interrupted'];
/** Replay rate while loading the log into the player: 0 = as fast as the server can. */
const LOAD_SPEED = 0;
/** Frames the player keeps (25 Hz: 10 min); longer logs keep every k-th frame. */
const MAX_FRAMES = 15000;

// eslint-disable-next-line @typescript-eslint/no-explicit-any
type Any = any;

function metricsAgents(m: MissionSummary): Any[] {
  const x = (m.metrics ?? (m as Any).final_metrics) as Any;
  if (!x) return [];
  if (Array.isArray(x.agents)) return x.agents;
  if (Array.isArray(x)) return x;
  return [];
}

/** A one-line summary of the final metrics: worst follower RMS, leader tracking RMS. */
export function metricsSummary(m: MissionSummary): string {
  const agents = metricsAgents(m);
  if (!agents.length) return '–';
  const f = agents.map((a) => a.formation_rms_m).filter((v): v is number => typeof v === 'number');
  const l = agents.map((a) => a.tracking_rms_m).filter((v): v is number => typeof v === 'number');
  const parts: string[] = [];
  if (l.length) parts.push(`tracking RMS ${fmt(l[0], 3)} m`);
  if (f.length) parts.push(`formation RMS ≤ ${fmt(Math.max(...f), 3)} m`);
  return parts.join(', ') || '–';
}

/** {a: {b: 1}} -> {"a.b": 1}, for the metrics table. */
export function flatten(o: Any, prefix = '', out: Record<string, unknown> = {}): Record<string, unknown> {
  for (const [k, v] of Object.entries(o ?? {})) {
    if (v && typeof v === 'object' && !Array.isArray(v)) flatten(v, `${prefix}${k}.`, out);
    else out[`${prefix}${k}`] = v;
  }
  return out;
}

function when(v: unknown): string {
  if (typeof v === 'string') {
    const t = Date.parse(v);
    return Number.isFinite(t) ? new Date(t).toLocaleString() : v;
  }
  if (typeof v === 'number' && v > 0) return new Date(v > 1e17 ? v / 1e6 : v > 1e12 ? v : v * 1000).toLocaleString();
  return '–';
}

class Player {
  readonly el: HTMLElement;
  readonly view: MissionView;
  private frames: Frame[] = [];
  private cursor = 0; // frames[0..cursor) are in the view
  private t = 0;
  private duration = 0;
  private playing = false;
  private speed = 1;
  private raf = 0;
  private lastNow = 0;
  private stream: StreamHandle | null = null;
  private loaded = false;
  private playBtn: HTMLButtonElement;
  private slider: HTMLInputElement;
  private timeEl: HTMLElement;
  private loadEl: HTMLElement;
  private shownT = '';

  constructor() {
    this.view = new MissionView('replay');
    this.playBtn = h('button', { id: 'replay-play', class: 'primary', onclick: () => this.toggle() }, 'Play');
    this.slider = h('input', { type: 'range', id: 'replay-slider', min: '0', max: '1', step: '0.01', value: '0', 'aria-label': 'replay time' });
    this.slider.addEventListener('input', () => this.seek(Number(this.slider.value)));
    const speedSel = h('select', { id: 'replay-speed', 'aria-label': 'replay speed' }, ...[0.25, 0.5, 1, 2, 5, 10].map((s) => h('option', { value: String(s) }, `${s}×`)));
    speedSel.value = '1';
    speedSel.addEventListener('change', () => (this.speed = Number(speedSel.value)));
    this.timeEl = h('span', { id: 'replay-time', class: 'mono' }, '0.0 s');
    this.loadEl = h('span', { id: 'replay-load', class: 'note' });
    this.el = h(
      'div',
      { class: 'player' },
      h('div', { class: 'player-bar' }, this.playBtn, speedSel, this.slider, this.timeEl, this.loadEl),
      this.view.el,
    );
  }

  open(id: string, doc: JsonObject | null, duration: number): void {
    this.close();
    this.frames = [];
    this.cursor = 0;
    this.t = 0;
    this.loaded = false;
    this.duration = duration || 1;
    this.slider.max = String(this.duration);
    this.slider.value = '0';
    this.view.setMission(doc);
    this.el.dataset.mission = id;
    this.el.dataset.frames = '0';
    this.el.dataset.loaded = 'false';
    this.loadEl.textContent = 'loading the flight log…';
    // The server replays at its batch rate (25 Hz); thin very long logs to MAX_FRAMES.
    const stride = Math.max(1, Math.ceil((this.duration * 25) / MAX_FRAMES));
    let seen = 0;
    this.stream = openStream(`/missions/${encodeURIComponent(id)}/telemetry?speed=${LOAD_SPEED}`, {
      reconnect: false,
      onEvent: (e) => {
        if (e.event === 'telemetry' || e.event === 'message') {
          for (const f of parseTelemetry(e.data)) {
            if (this.frames.length && f.t_s < this.frames[this.frames.length - 1].t_s) continue;
            if (seen++ % stride !== 0) continue;
            this.frames.push(f);
          }
          const last = this.frames.length ? this.frames[this.frames.length - 1].t_s : 0;
          this.loadEl.textContent = `loading ${Math.min(100, (100 * last) / this.duration).toFixed(0)} %`;
          this.el.dataset.frames = String(this.frames.length);
          if (!this.playing && this.cursor === 0 && this.frames.length) this.seek(0);
        } else if (e.event === 'end' || (e.event === 'status' && /"(completed|aborted|failed|interrupted)"/.test(e.data) && this.frames.length)) {
          // the stream's end follows
        }
      },
      onEnd: () => this.finishLoad(),
      onError: (e) => {
        this.loadEl.textContent = `log: ${(e as Error).message}`;
      },
    });
  }

  private finishLoad(): void {
    this.loaded = true;
    const last = this.frames.length ? this.frames[this.frames.length - 1].t_s : 0;
    if (last > 0) {
      this.duration = last;
      this.slider.max = String(last);
    }
    this.loadEl.textContent = `${this.frames.length} frames, ${fmt(last, 1)} s`;
    this.el.dataset.frames = String(this.frames.length);
    this.el.dataset.loaded = 'true';
  }

  private toggle(): void {
    if (this.playing) this.pause();
    else this.play();
  }

  play(): void {
    if (this.t >= this.duration - 1e-9) this.seek(0);
    this.playing = true;
    this.playBtn.textContent = 'Pause';
    this.el.dataset.playing = 'true';
    this.lastNow = performance.now();
    const step = (now: number) => {
      if (!this.playing) return;
      const dt = Math.min((now - this.lastNow) / 1000, 0.25);
      this.lastNow = now;
      this.advance(Math.min(this.t + dt * this.speed, this.duration));
      if (this.t >= this.duration && this.loaded) {
        this.pause();
        return;
      }
      this.raf = requestAnimationFrame(step);
    };
    this.raf = requestAnimationFrame(step);
  }

  pause(): void {
    this.playing = false;
    cancelAnimationFrame(this.raf);
    this.playBtn.textContent = 'Play';
    this.el.dataset.playing = 'false';
  }

  /** Feeds frames up to time t (forward only). */
  private advance(t: number): void {
    this.t = t;
    while (this.cursor < this.frames.length && this.frames[this.cursor].t_s <= t) this.view.push(this.frames[this.cursor++]);
    // The slider and the clock at 0.1 s steps: every animation frame would restyle the page.
    const shown = fmt(t, 1);
    if (shown !== this.shownT) {
      this.shownT = shown;
      this.slider.value = String(t);
      this.timeEl.textContent = `${shown} / ${fmt(this.duration, 1)} s`;
    }
    this.el.dataset.t = t.toFixed(3);
  }

  /** Jumps to time t: rebuilds the view from the start of the log. */
  seek(t: number): void {
    if (t < this.t || this.cursor === 0) {
      this.view.clearData();
      this.cursor = 0;
    }
    this.advance(t);
    this.view.refreshNow();
  }

  close(): void {
    this.pause();
    this.stream?.close();
    this.stream = null;
  }
}

export class HistoryPanel {
  readonly el: HTMLElement;
  private tbody: HTMLElement;
  private detail: HTMLElement;
  private statusSel: HTMLSelectElement;
  private pageEl: HTMLElement;
  private page = 1;
  private perPage = 15;
  private total = 0;
  private player: Player | null = null;
  private openId: string | null = null;
  private timer: ReturnType<typeof setInterval>;
  /** Details of finished missions (they never change), for the list's metrics column. */
  private finalCache = new Map<string, MissionSummary>();

  constructor(root: HTMLElement) {
    this.statusSel = h('select', { id: 'history-status', 'aria-label': 'status filter' }, ...STATUSES.map((s) => h('option', { value: s }, s || 'all')));
    this.statusSel.addEventListener('change', () => {
      this.page = 1;
      void this.refresh(true);
    });
    this.pageEl = h('span', { class: 'mono' });
    this.tbody = h('tbody', { id: 'history-body' });
    this.detail = h('div', { class: 'history-detail', id: 'history-detail' });
    this.el = h(
      'div',
      { class: 'history' },
      h(
        'div',
        { class: 'history-bar' },
        h('label', { class: 'inline' }, 'Status ', this.statusSel),
        h('button', { class: 'small', onclick: () => this.turn(-1) }, '‹ newer'),
        this.pageEl,
        h('button', { class: 'small', onclick: () => this.turn(1) }, 'older ›'),
        h('button', { class: 'small', onclick: () => void this.refresh(true) }, 'Refresh'),
      ),
      h(
        'table',
        { class: 'grid clickable', id: 'history-table' },
        h('thead', {}, h('tr', {}, ...['id', 'name', 'status', 'submitted', 'duration', 'agents', 'final metrics'].map((c) => h('th', {}, c)))),
        this.tbody,
      ),
      this.detail,
    );
    root.append(this.el);
    this.timer = setInterval(() => void this.refresh(), 3000);
  }

  private turn(d: number): void {
    const pages = Math.max(1, Math.ceil(this.total / this.perPage));
    this.page = Math.min(Math.max(1, this.page + d), pages);
    void this.refresh(true);
  }

  async refresh(force = false): Promise<void> {
    if (!force && !this.el.offsetParent) return;
    try {
      const p = await listMissions({ status: this.statusSel.value || undefined, page: this.page, per_page: this.perPage });
      this.total = p.total;
      this.pageEl.textContent = `page ${this.page} of ${Math.max(1, Math.ceil(p.total / this.perPage))} (${p.total})`;
      // The list carries no metrics: fetch each finished mission's details once.
      await Promise.all(
        p.items
          .filter((m) => FINAL_STATUSES.includes(m.status) && !this.finalCache.has(m.id))
          .map(async (m) => {
            try {
              this.finalCache.set(m.id, await getMission(m.id));
            } catch {
              /* shown without metrics */
            }
          }),
      );
      clear(this.tbody);
      for (const item of p.items) {
        const cached = this.finalCache.get(item.id);
        const m = cached && cached.status === item.status ? { ...item, metrics: cached.metrics } : item;
        const doc = missionDoc(m);
        const ids = m.agent_ids ?? [];
        const row = h(
          'tr',
          { 'data-mission': m.id, 'data-status': m.status, class: m.id === this.openId ? 'selected' : '' },
          h('td', { class: 'mono' }, m.id),
          h('td', {}, m.name ?? String(doc?.name ?? '')),
          h('td', {}, statusBadge(m.status)),
          h('td', {}, when(m.created_at ?? (m as Any).created_ns ?? (m as Any).submitted_at)),
          h('td', { class: 'mono' }, m.duration_s !== undefined ? `${fmt(m.duration_s, 0)} s` : '–'),
          h('td', { class: 'mono' }, ids.length ? String(ids.length) : '–'),
          h('td', {}, metricsSummary(m)),
        );
        row.addEventListener('click', () => void this.open(m.id));
        this.tbody.append(row);
      }
      if (!p.items.length) this.tbody.append(h('tr', {}, h('td', { colspan: '7', class: 'note' }, 'No missions yet.')));
    } catch (e) {
      this.pageEl.textContent = `Could not list the missions: ${(e as Error).message}`;
    }
  }

  async open(id: string): Promise<void> {
    this.openId = id;
    this.tbody.querySelectorAll('tr').forEach((r) => r.classList.toggle('selected', r.dataset.mission === id));
    let m: MissionSummary;
    try {
      m = await getMission(id);
    } catch (e) {
      this.detail.replaceChildren(h('div', { class: 'error-box' }, `mission ${id}: ${(e as Error).message}`));
      return;
    }
    const doc = missionDoc(m);
    const agents = metricsAgents(m);
    const flat: Any[] = agents.map((a) => flatten(a));
    const all = [...new Set(flat.flatMap((a) => Object.keys(a)))].filter((k) => k !== 'id' && k !== 'role');
    const keys = [...FIRST_METRICS.filter((k) => all.includes(k)), ...all.filter((k) => !FIRST_METRICS.includes(k))];
    const metrics = agents.length
      ? h(
          'table',
          { class: 'grid metrics', id: 'history-metrics' },
          h('thead', {}, h('tr', {}, h('th', {}, 'agent'), h('th', {}, 'role'), ...keys.map((k) => h('th', {}, k)))),
          h(
            'tbody',
            {},
            ...flat.map((a) =>
              h(
                'tr',
                {},
                h('td', { class: 'mono' }, String(a.id)),
                h('td', {}, String(a.role ?? '')),
                ...keys.map((k) => h('td', { class: 'mono' }, typeof a[k] === 'number' ? (Number.isInteger(a[k]) ? String(a[k]) : fmt(a[k], 4)) : a[k] === undefined ? '–' : String(a[k]))),
              ),
            ),
          ),
        )
      : h('div', { class: 'note' }, m.status === 'running' || m.status === 'pending' ? 'Metrics appear when the mission ends.' : 'No metrics recorded.');
    if (!this.player) this.player = new Player();
    const done = FINAL_STATUSES.includes(m.status);
    const replayBtn = h('button', { class: 'primary', id: 'replay-open', disabled: !done }, 'Replay');
    replayBtn.addEventListener('click', () => {
      this.player!.el.hidden = false;
      this.player!.open(id, doc, m.duration_s ?? Number(doc?.duration_s ?? 0));
    });
    this.player.close();
    this.player.el.hidden = true;
    this.detail.replaceChildren(
      h(
        'div',
        { class: 'detail-head' },
        h('h3', {}, `${m.id} · ${m.name ?? doc?.name ?? ''}`),
        statusBadge(m.status),
        m.reason ? h('span', { class: 'note' }, String(m.reason)) : null,
        h('span', { class: 'spacer' }),
        replayBtn,
        h('a', { class: 'button', href: logUrl(id), download: `${id}.pb`, id: 'download-log' }, 'Flight log'),
        h('a', { class: 'button', href: logUrl(id, 'csv'), download: `${id}.csv`, id: 'download-csv' }, 'CSV'),
      ),
      h(
        'div',
        { class: 'detail-times small-text' },
        `submitted ${when(m.created_at ?? (m as Any).created_ns)} · started ${when(m.started_at ?? (m as Any).start_at)} · ended ${when(m.ended_at ?? (m as Any).ended_ns)}`,
      ),
      closestApproach(m.metrics) ? h('div', { class: 'separation-summary', id: 'history-separation' }, `Separation: ${closestApproach(m.metrics)}`) : '',
      Array.isArray((m as Any).revisions) && (m as Any).revisions.length
        ? h(
            'div',
            { class: 'revisions small-text', id: 'history-revisions', 'data-count': String((m as Any).revisions.length) },
            ...((m as Any).revisions as JsonObject[]).map((r) => h('div', {}, revisionText(r))),
          )
        : '',
      agents.length ? h('div', { class: 'metrics-wrap' }, metrics) : metrics,
      this.player.el,
    );
  }

  /** The replay player's view, once a mission was opened (tests, benchmarks). */
  replayView(): MissionView | null {
    return this.player?.view ?? null;
  }

  dispose(): void {
    clearInterval(this.timer);
    this.player?.close();
  }
}
