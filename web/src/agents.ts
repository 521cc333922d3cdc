// The agents panel: every agent the server knows with role, status (idle, flying, lost),
// host, last seen, rejected-sample counts, its clock's offset to the mission's issuer and a
// state summary; polled once a second.

import { listAgents, type AgentInfo } from './api';
import { ago, clear, fmt, h, statusBadge } from './dom';

// eslint-disable-next-line @typescript-eslint/no-explicit-any
type Any = any;

/** Seconds since the agent was last heard from, from whichever field the server gives. */
export function ageSeconds(a: AgentInfo, nowMs = Date.now()): number | null {
  const x = a as Any;
  for (const k of ['last_seen_age_s', 'age_s', 'last_seen_s_ago', 'since_last_seen_s']) if (typeof x[k] === 'number') return x[k];
  const ls = x.last_seen ?? x.last_seen_at;
  if (typeof ls === 'string') {
    const t = Date.parse(ls);
    if (Number.isFinite(t)) return Math.max(0, (nowMs - t) / 1000);
  }
  if (typeof ls === 'number') {
    // ns, ms or s since the epoch.
    const ms = ls > 1e17 ? ls / 1e6 : ls > 1e12 ? ls : ls * 1000;
    return Math.max(0, (nowMs - ms) / 1000);
  }
  if (typeof x.last_seen_ns === 'number') return Math.max(0, (nowMs - x.last_seen_ns / 1e6) / 1000);
  return null;
}

const REJECT_KEYS = ['non_finite', 'out_of_order', 'implausible', 'wrong_sender'];

/** Rejected-sample counts as {kind: count}; total under "total". */
export function rejectedCounts(a: AgentInfo): Record<string, number> {
  const x = a as Any;
  const out: Record<string, number> = {};
  const obj = x.rejected ?? x.rejected_samples ?? x.samples_rejected;
  if (obj && typeof obj === 'object') {
    for (const [k, v] of Object.entries(obj)) if (typeof v === 'number') out[k] = v;
  } else if (typeof obj === 'number') out.total = obj;
  for (const k of REJECT_KEYS) {
    for (const key of [k, `leader_${k}`, `rejected_${k}`]) if (typeof x[key] === 'number' && out[k] === undefined) out[k] = x[key];
    if (x.health && typeof x.health[`leader_${k}`] === 'number' && out[k] === undefined) out[k] = x.health[`leader_${k}`];
  }
  if (out.total === undefined) {
    const sum = Object.entries(out).reduce((s, [, v]) => s + v, 0);
    out.total = sum;
  }
  return out;
}

/**
 * The agent's clock against its mission issuer's (docs/agents.md "Clocks"): the offset it
 * estimates, and whether it refuses or waits for its mission for it. `warn` when it does.
 */
export function clockText(a: AgentInfo): { text: string; warn: boolean } {
  const x = (a as Any).health ?? {};
  const state = typeof x.clock_state === 'string' ? x.clock_state : 'unused';
  const off = typeof x.clock_offset_ms === 'number' ? x.clock_offset_ms : null;
  const err = typeof x.clock_error_ms === 'number' ? x.clock_error_ms : null;
  const value = off === null ? '' : `${off >= 0 ? '+' : ''}${fmt(off, 1)} ms${err === null ? '' : ` (±${fmt(err, 1)})`}`;
  if (state === 'refused') return { text: `refused: ${value}`, warn: true };
  if (state === 'waiting') return { text: value ? `waiting: ${value}` : 'waiting for an estimate', warn: true };
  return { text: value || '–', warn: false };
}

function stateSummary(a: AgentInfo): string {
  const x = a as Any;
  const s = x.state ?? x.state_summary ?? x;
  const parts: string[] = [];
  const p = s.p_m ?? s.position_m;
  if (Array.isArray(p)) parts.push(`p (${p.map((v: number) => fmt(v, 2)).join(', ')}) m`);
  const err = s.error_m;
  if (Array.isArray(err)) parts.push(`|e| ${fmt(Math.hypot(err[0], err[1], err[2]), 3)} m`);
  else if (typeof err === 'number') parts.push(`|e| ${fmt(err, 3)} m`);
  else if (typeof s.error_norm_m === 'number') parts.push(`|e| ${fmt(s.error_norm_m, 3)} m`);
  const mid = (typeof x.mission === 'string' ? x.mission : null) ?? x.mission_id ?? s.mission_id;
  if (mid !== undefined && mid !== null && mid !== 0 && mid !== '') parts.push(`mission ${mid}`);
  const t = s.mission_time_s ?? s.t_s;
  if (typeof t === 'number') parts.push(`t ${fmt(t, 1)} s`);
  if (typeof s.agent_status === 'string') parts.push(s.agent_status);
  else if (typeof x.health?.agent_status === 'string') parts.push(x.health.agent_status);
  else if (typeof s.flight_status === 'string') parts.push(s.flight_status);
  return parts.join(' · ');
}

export class AgentsPanel {
  readonly el: HTMLElement;
  private tbody: HTMLElement;
  private note: HTMLElement;
  private timer: ReturnType<typeof setInterval>;
  agents: AgentInfo[] = [];

  constructor(root: HTMLElement) {
    this.tbody = h('tbody', { id: 'agents-body' });
    this.note = h('div', { class: 'note', id: 'agents-note' });
    this.el = h(
      'div',
      { class: 'agents' },
      h(
        'table',
        { class: 'grid', id: 'agents-table' },
        h(
          'thead',
          {},
          h('tr', {}, ...['id', 'role', 'status', 'host', 'last seen', 'rejected samples', 'clock offset', 'state'].map((c) => h('th', {}, c))),
        ),
        this.tbody,
      ),
      this.note,
    );
    root.append(this.el);
    this.timer = setInterval(() => void this.refresh(), 1000);
    void this.refresh();
  }

  /** Polls always (the tab title shows the count); renders the table only when visible. */
  async refresh(force = false): Promise<void> {
    try {
      this.agents = (await listAgents()).sort((a, b) => a.id - b.id);
      this.note.textContent = this.agents.length ? '' : 'No agents have announced themselves yet.';
      if (force || this.el.offsetParent) this.render();
    } catch (e) {
      this.note.textContent = `Could not read the agents: ${(e as Error).message}`;
    }
  }

  private render(): void {
    clear(this.tbody);
    for (const a of this.agents) {
      const rej = rejectedCounts(a);
      const detail = Object.entries(rej)
        .filter(([k, v]) => k !== 'total' && v > 0)
        .map(([k, v]) => `${k.replace(/_/g, ' ')} ${v}`)
        .join(', ');
      const status = String(a.status ?? 'unknown');
      const clock = clockText(a);
      this.tbody.append(
        h(
          'tr',
          { 'data-agent': String(a.id), 'data-status': status, 'data-role': String(a.role ?? '') },
          h('td', { class: 'mono' }, String(a.id)),
          h('td', {}, String(a.role ?? '–')),
          h('td', {}, statusBadge(status)),
          h('td', {}, String(a.host ?? '–')),
          h('td', { class: 'mono' }, ago(ageSeconds(a))),
          h('td', { class: rej.total ? 'warn mono' : 'mono', title: detail }, `${rej.total}${detail ? ` (${detail})` : ''}`),
          h('td', { class: clock.warn ? 'warn mono' : 'mono', 'data-clock': String((a as Any).health?.clock_state ?? '') }, clock.text),
          h('td', { class: 'small-text' }, stateSummary(a)),
        ),
      );
    }
  }

  dispose(): void {
    clearInterval(this.timer);
  }
}
