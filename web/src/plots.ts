// Time-series plots (uPlot) fed from a TelemetryStore: formation error of every follower,
// the leader's tracking error, and one agent's control commands with its saturation
// intervals shaded. Redrawn at most a few times per second, only when visible and when
// the store changed. The error plots have a log-scale toggle: steady errors of millimetres
// sit next to transients of metres.

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { agentColor, h } from './dom';
import { envelope, type TelemetryStore } from './telemetry';

type Kind = 'formation' | 'tracking' | 'commands';

/**
 * Above this many followers the formation plot draws their envelope (max, median, min of
 * |e| at each time) instead of one line each: 199 lines are unreadable and cost the canvas
 * more than the whole 3-D scene (tests/browser/bench_ui_replay.mjs).
 */
export const ENVELOPE_ABOVE = 24;

const AXIS = {
  stroke: '#8b949e',
  grid: { stroke: 'rgba(139,148,158,0.12)', width: 1 },
  ticks: { stroke: 'rgba(139,148,158,0.25)', width: 1 },
};

export class Plot {
  readonly el: HTMLElement;
  private body: HTMLElement;
  private plot: uPlot | null = null;
  private seriesKey = '';
  private seenVersion = -1;
  private ro: ResizeObserver;
  /** The agent whose commands are shown (commands plot). */
  agent: number | null = null;
  /** Logarithmic y axis (error plots). */
  private log = false;
  private logBox: HTMLInputElement | null = null;

  constructor(
    readonly kind: Kind,
    title: string,
    private readonly store: TelemetryStore,
    private readonly leaderIndexOf: (id: number) => number,
  ) {
    this.body = h('div', { class: 'plot-body' });
    const head = h('div', { class: 'plot-title' }, title);
    if (kind !== 'commands') {
      this.logBox = h('input', { type: 'checkbox', class: 'plot-log', 'aria-label': 'logarithmic error axis' });
      this.logBox.addEventListener('change', () => this.setLog(this.logBox!.checked));
      head.append(h('label', { class: 'inline plot-log-label' }, this.logBox, ' log'));
    }
    this.el = h('div', { class: 'plot', id: `plot-${kind}`, 'data-points': '0', 'data-scale': 'linear' }, head, this.body);
    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(this.body);
    window.addEventListener('resize', () => this.resize());
  }

  private ids(): number[] {
    if (this.kind === 'formation') return this.store.followers();
    if (this.kind === 'tracking') return this.store.leaders();
    return this.agent !== null && this.store.ids.includes(this.agent) ? [this.agent] : this.store.leaders().slice(0, 1);
  }

  /** Canvas size: the body's width; a third of the window's height (the legend adds to it). */
  private size(): { width: number; height: number } {
    const compact = !!this.el.closest('.player');
    const hgt = compact ? 150 : Math.min(Math.max((window.innerHeight - 360) / 3, 120), 420);
    return { width: Math.max(this.body.clientWidth, 200), height: Math.round(hgt) };
  }

  private lastSize = '';
  private resize(): void {
    if (!this.plot || this.body.clientWidth <= 0) return;
    const s = this.size();
    const key = `${s.width}x${s.height}`;
    if (key === this.lastSize) return; // the observer also fires for our own height change
    this.lastSize = key;
    this.plot.setSize(s);
  }

  private build(ids: number[]): void {
    this.plot?.destroy();
    const series: uPlot.Series[] = [{ label: 't [s]', value: (_u, v) => (v === null ? '–' : v.toFixed(2)) }];
    const axes: uPlot.Axis[] = [{ ...AXIS, label: 't [s]', labelSize: 14, size: 30 }];
    const scales: uPlot.Scales = { x: { time: false } };
    if (this.kind === 'commands') {
      const id = ids[0];
      series.push(
        { label: `U1 [N] (${id ?? '–'})`, stroke: '#58a6ff', width: 1.5, scale: 'N', spanGaps: false },
        { label: 'u2 [N]', stroke: '#3fb950', width: 1, scale: 'n' },
        { label: 'u3 [N]', stroke: '#d2a8ff', width: 1, scale: 'n' },
        { label: 'u4 [N·m]', stroke: '#ffa657', width: 1, scale: 'n' },
      );
      axes.push({ ...AXIS, scale: 'N', label: 'U1 [N]', labelSize: 14, size: 44 }, { ...AXIS, scale: 'n', side: 1, label: 'u2…u4', labelSize: 14, size: 44, grid: { show: false } });
    } else if (this.enveloped(ids)) {
      series.push(
        { label: `max of ${ids.length}`, stroke: '#f85149', width: 1.25, value: (_u, v) => (v === null ? '–' : v.toFixed(3)) },
        { label: 'median', stroke: '#58a6ff', width: 1.25, value: (_u, v) => (v === null ? '–' : v.toFixed(3)) },
        { label: 'min', stroke: '#3fb950', width: 1.25, value: (_u, v) => (v === null ? '–' : v.toFixed(3)) },
      );
    } else {
      for (const id of ids) {
        const lead = this.kind === 'tracking';
        series.push({
          label: `${lead ? 'leader ' : ''}${id}`,
          stroke: agentColor(this.leaderIndexOf(id), lead),
          width: 1.25,
          value: (_u, v) => (v === null ? '–' : v.toFixed(3)),
        });
      }
    }
    if (this.kind !== 'commands') {
      axes.push({ ...AXIS, label: '|e| [m]', labelSize: 14, size: 44 });
      scales.y = this.log
        ? // Whole decades, at least 1 mm .. 10 cm (an empty plot still shows a useful range), at
          // most down to 10 um.
          { distr: 3, log: 10, range: (_u, lo, hi) => uPlot.rangeLog(Math.min(Math.max(lo ?? 1e-3, 1e-5), 1e-3), Math.max(hi ?? 0.1, 0.1), 10, true) }
        : { range: (_u, _lo, hi) => [0, Math.max(hi ?? 0, 0.05) * 1.08] };
    }
    const opts: uPlot.Options = {
      ...this.size(),
      series,
      axes,
      scales,
      legend: { show: ids.length <= 12 || this.kind === 'commands' || this.enveloped(ids), live: false },
      cursor: { drag: { x: true, y: false } },
      hooks: this.kind === 'commands' ? { drawClear: [(u) => this.shadeSaturation(u)] } : {},
    };
    this.plot = new uPlot(opts, this.data(ids), this.body);
    this.lastSize = '';
  }

  private data(ids: number[]): uPlot.AlignedData {
    const t = this.store.t;
    if (this.kind === 'commands') {
      const id = ids[0];
      const u = id !== undefined ? this.store.u.get(id) : undefined;
      const empty = t.map(() => null);
      return [t, ...(u ?? [empty, empty, empty, empty])] as uPlot.AlignedData;
    }
    let cols = ids.map((id) => this.store.err.get(id) ?? t.map(() => null));
    if (this.enveloped(ids)) cols = envelope(cols, t.length);
    // A log axis has no place for 0 (an exact hit): leave such samples out.
    const pos = (c: (number | null)[]) => (c.some((v) => v !== null && v <= 0) ? c.map((v) => (v !== null && v <= 0 ? null : v)) : c);
    return [t, ...(this.log ? cols.map(pos) : cols)] as uPlot.AlignedData;
  }

  /** Red bands where the shown agent's rotors or commands saturated. */
  private shadeSaturation(u: uPlot): void {
    const id = this.ids()[0];
    if (id === undefined) return;
    const ctx = u.ctx;
    const { top, height } = u.bbox;
    ctx.save();
    ctx.fillStyle = 'rgba(248, 81, 73, 0.22)';
    const dt = this.store.t.length > 1 ? (this.store.t[this.store.t.length - 1] - this.store.t[0]) / this.store.t.length : 0;
    let n = 0;
    for (const [a, b] of this.store.saturatedIntervals(id)) {
      const x0 = u.valToPos(a - dt / 2, 'x', true);
      const x1 = u.valToPos(b + dt / 2, 'x', true);
      ctx.fillRect(x0, top, Math.max(x1 - x0, 2), height);
      n++;
    }
    ctx.restore();
    this.el.dataset.saturated = String(n);
  }

  private enveloped(ids: number[]): boolean {
    return this.kind === 'formation' && ids.length > ENVELOPE_ABOVE;
  }

  /** Switches the error axis between linear and logarithmic (rebuilds the plot). */
  setLog(on: boolean): void {
    if (this.kind === 'commands') return;
    this.log = on;
    if (this.logBox) this.logBox.checked = on;
    this.el.dataset.scale = on ? 'log' : 'linear';
    this.seriesKey = '';
    this.refresh(true);
  }

  /** The y scale as drawn, for tests: its distribution (1 linear, 3 log) and value -> pixel. */
  yScale(values: number[]): { distr: number; pos: number[] } | null {
    if (!this.plot) return null;
    return { distr: this.plot.scales.y?.distr ?? 1, pos: values.map((v) => this.plot!.valToPos(v, 'y')) };
  }

  /** Redraws if the store changed; call from a timer. */
  refresh(force = false): void {
    if (!force && (this.store.version === this.seenVersion || !this.el.offsetParent)) return;
    this.seenVersion = this.store.version;
    const ids = this.ids();
    const key = ids.join(',');
    if (!this.plot || key !== this.seriesKey) {
      this.seriesKey = key;
      this.build(ids);
    } else {
      this.plot.setData(this.data(ids));
    }
    let points = 0;
    if (this.kind === 'commands') points = ids.length ? this.store.points(ids[0]) : 0;
    else for (const id of ids) points += this.store.points(id);
    this.el.dataset.points = String(points);
    this.el.dataset.series = String(ids.length);
    this.el.dataset.envelope = String(this.enveloped(ids));
  }

  dispose(): void {
    this.ro.disconnect();
    this.plot?.destroy();
  }
}
