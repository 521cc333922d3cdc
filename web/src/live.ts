// The live view: one mission's telemetry stream (SSE) into a MissionView, its mission
// time and status, the abort button, the pairs closer than the minimum separation (the
// stream's `separation` events: a red line and rings in the scene, a warning listing them),
// the agents whose safety filter is engaged (the batches' `safety_active` and
// `geofence_limited`, the `avoidance` events: amber rings and dashed lines to the neighbours
// they give way to, a panel listing them) and the formation change of a running mission. Without a chosen mission it attaches to
// the newest running one.

import { AvoidanceState, avoidanceText } from './avoidance';
import { abortMission, getMission, listMissions, openStream, ApiError, type MissionSummary, type StreamHandle } from './api';
import { h, statusBadge, fmt } from './dom';
import { FormationChange, revisionText } from './formationchange';
import { MissionView } from './missionview';
import { SeparationPairs, closestApproach, pairText } from './separation';
import { parseTelemetry, type SseEvent } from './telemetry';
import { StreamStats } from './stats';
import type { JsonObject } from './mission';

const FINAL = new Set(['completed', 'aborted', 'failed', 'interrupted']);

export function missionDoc(m: MissionSummary): JsonObject | null {
  const d = m.mission ?? (m as JsonObject).effective_mission ?? (m as JsonObject).mission_json;
  if (typeof d === 'string') {
    try {
      return JSON.parse(d);
    } catch {
      return null;
    }
  }
  return d && typeof d === 'object' ? (d as JsonObject) : null;
}

export class LiveView {
  readonly el: HTMLElement;
  readonly view: MissionView;
  /** The stream's counters (window.__swarmStats). */
  readonly stats = new StreamStats();
  missionId: string | null = null;
  private record: MissionSummary | null = null;
  private stream: StreamHandle | null = null;
  private statusEl: HTMLElement;
  private timeEl: HTMLElement;
  private titleEl: HTMLElement;
  private abortBtn: HTMLButtonElement;
  private noteEl: HTMLElement;
  private missionSel: HTMLSelectElement;
  private lastT = 0;
  private status = '';
  private poll: ReturnType<typeof setInterval>;
  private pinned = false;
  private pairs = new SeparationPairs();
  private sepEl: HTMLElement;
  private avoidance = new AvoidanceState();
  private avoidEl: HTMLElement;
  private closestEl: HTMLElement;
  private revisionEl: HTMLElement;
  readonly formation = new FormationChange();

  constructor(root: HTMLElement) {
    this.view = new MissionView('live');
    this.statusEl = h('span', { id: 'live-status' }, statusBadge('none'));
    this.timeEl = h('span', { id: 'live-time', class: 'mono' }, '–');
    this.titleEl = h('span', { id: 'live-title', class: 'title' }, 'no mission running: submit one in the editor');
    this.noteEl = h('span', { id: 'live-note', class: 'note' });
    this.missionSel = h('select', { id: 'live-mission', 'aria-label': 'mission to watch' }, h('option', { value: '' }, 'newest running'));
    this.missionSel.addEventListener('change', () => {
      if (this.missionSel.value) this.watch(this.missionSel.value, true);
      else {
        this.pinned = false;
        void this.autoAttach();
      }
    });
    this.sepEl = h('div', { id: 'live-separation', class: 'separation-warn', hidden: true, 'data-pairs': '0' });
    this.avoidEl = h('div', { id: 'live-avoidance', class: 'avoidance-note', hidden: true, 'data-agents': '0', 'data-episodes': '0' });
    this.closestEl = h('span', { id: 'live-closest', class: 'note' });
    this.revisionEl = h('span', { id: 'live-revision', class: 'note' });
    this.abortBtn = h('button', { class: 'danger', id: 'abort-mission', disabled: true, onclick: () => void this.abort() }, 'Abort');
    this.el = h(
      'div',
      { class: 'live' },
      h(
        'div',
        { class: 'live-bar' },
        this.titleEl,
        this.statusEl,
        h('span', { class: 'lbl' }, 'mission time'),
        this.timeEl,
        this.abortBtn,
        this.noteEl,
        h('span', { class: 'spacer' }),
        h('label', { class: 'inline' }, 'Watch ', this.missionSel),
      ),
      this.sepEl,
      this.avoidEl,
      this.closestEl,
      this.revisionEl,
      this.formation.el,
      this.view.el,
    );
    root.append(this.el);
    this.poll = setInterval(() => void this.tick(), 1000);
  }

  /** Watches a mission (after a submit, or chosen in the list). */
  watch(id: string, pin = true): void {
    this.pinned = pin;
    if (id === this.missionId && this.stream && !this.stream.closed) return;
    this.stream?.close();
    this.missionId = id;
    this.record = null;
    this.lastT = 0;
    this.status = '';
    this.stats.reset();
    this.pairs.clear();
    this.showPairs();
    this.avoidance.clear();
    this.showAvoidance();
    this.closestEl.textContent = '';
    this.revisionEl.textContent = '';
    this.formation.setMission(null, null, 'pending');
    this.view.setMission(null);
    this.titleEl.textContent = id;
    this.setStatus('pending');
    this.noteEl.textContent = '';
    void this.refreshRecord().then(() => this.connect(id));
  }

  private connect(id: string): void {
    if (id !== this.missionId) return;
    this.stream = openStream(`/missions/${encodeURIComponent(id)}/telemetry`, {
      reconnect: true,
      onEvent: (e) => {
        if (id === this.missionId) this.handleEvent(e);
      },
      onError: (e) => {
        if (id !== this.missionId) return;
        this.noteEl.textContent = e instanceof ApiError ? `telemetry: ${e.message}` : 'telemetry: reconnecting…';
      },
      onOpen: () => {
        if (id === this.missionId) this.noteEl.textContent = '';
      },
    });
  }

  /** One event of the mission's stream (also the page-side hook the browser tests feed). */
  handleEvent(e: SseEvent): void {
    if (e.event === 'telemetry' || e.event === 'message') {
      const t0 = performance.now();
      const frames = parseTelemetry(e.data);
      let flags = false;
      for (const f of frames) {
        this.view.push(f);
        this.lastT = f.t_s;
        if (this.avoidance.samples(f.agents)) flags = true;
      }
      if (flags) this.showAvoidance();
      this.showTime();
      this.stats.batch(e.id, frames[0]?.built_ns, Date.now(), performance.now() - t0);
    } else if (e.event === 'separation') {
      if (this.pairs.apply(e.data, this.missionId)) this.showPairs();
    } else if (e.event === 'avoidance') {
      if (this.avoidance.apply(e.data, this.missionId)) this.showAvoidance();
    } else if (e.event === 'revision') {
      // A formation change in flight (docs/api.md "Change the formation in flight").
      try {
        const r = JSON.parse(e.data);
        if (r.mission_id === undefined || r.mission_id === this.missionId) {
          this.revisionEl.textContent = revisionText(r);
          this.revisionEl.dataset.revision = String(r.revision ?? '');
          this.view.scene.setSlotsMoving();
          void this.refreshRecord();
        }
      } catch {
        /* ignore a malformed revision */
      }
    } else if (e.event === 'status') {
      try {
        const s = JSON.parse(e.data);
        if (typeof s.status === 'string') this.setStatus(s.status);
        if (typeof s.t_s === 'number') this.lastT = Math.max(this.lastT, s.t_s);
      } catch {
        /* ignore malformed status */
      }
    } else if (e.event === 'end') {
      this.stream?.close();
      void this.refreshRecord();
    }
  }

  private showPairs(): void {
    const list = this.pairs.list();
    this.view.scene.setSeparation(list);
    this.sepEl.hidden = list.length === 0;
    this.sepEl.dataset.pairs = String(list.length);
    this.sepEl.replaceChildren(
      h('b', {}, `Too close (${list.length}): `),
      ...list.slice(0, 8).map((p) => h('span', { class: 'pair mono', 'data-pair': `${p.a}-${p.b}` }, pairText(p))),
      list.length > 8 ? h('span', { class: 'note' }, ` and ${list.length - 8} more`) : '',
    );
  }

  private showAvoidance(): void {
    const list = this.avoidance.list();
    this.view.scene.setAvoidance(this.avoidance.links());
    this.avoidEl.hidden = list.length === 0;
    this.avoidEl.dataset.agents = String(list.length);
    this.avoidEl.dataset.episodes = String(this.avoidance.started);
    this.avoidEl.replaceChildren(
      h('b', {}, `Avoiding (${list.length}): `),
      ...list.slice(0, 8).map((a) => h('span', { class: 'mono', 'data-agent': String(a.agent) }, avoidanceText(a))),
      list.length > 8 ? h('span', { class: 'note' }, ` and ${list.length - 8} more`) : '',
    );
  }

  private async refreshRecord(): Promise<void> {
    const id = this.missionId;
    if (!id) return;
    try {
      const r = await getMission(id);
      if (id !== this.missionId) return;
      const first = !this.record;
      this.record = r;
      if (first) {
        const doc = missionDoc(r);
        this.view.setMission(doc);
        this.titleEl.textContent = `${r.id}${r.name ? ' · ' + r.name : doc?.name ? ' · ' + doc.name : ''}`;
      }
      this.setStatus(r.status);
      this.formation.setMission(r.id, missionDoc(r), r.status);
      const revs = (r as JsonObject).revisions;
      if (Array.isArray(revs) && revs.length) {
        this.revisionEl.textContent = revisionText(revs[revs.length - 1] as JsonObject);
        this.revisionEl.dataset.revision = String((revs[revs.length - 1] as JsonObject).revision ?? '');
      }
      const ca = closestApproach(r.metrics);
      this.closestEl.textContent = ca ? `Separation: ${ca}` : '';
      const mt = (r as JsonObject).mission_time_s;
      if (typeof mt === 'number' && this.view.store.frames === 0) this.lastT = Math.max(0, mt);
    } catch (e) {
      this.noteEl.textContent = `mission ${id}: ${(e as Error).message}`;
    }
  }

  private setStatus(s: string): void {
    if (s === this.status) return;
    this.status = s;
    this.statusEl.replaceChildren(statusBadge(s));
    this.abortBtn.disabled = !(s === 'pending' || s === 'running');
    if (s !== 'running') this.formation.setMission(this.missionId, null, s);
    // A finished mission's stream ends after its replay; stop reconnecting to it.
    if (FINAL.has(s) && this.stream && this.view.store.frames > 0) {
      setTimeout(() => {
        if (FINAL.has(this.status)) this.stream?.close();
      }, 3000);
    }
  }

  private showTime(): void {
    const d = this.record?.duration_s ?? (missionDoc(this.record ?? ({} as MissionSummary))?.duration_s as number | undefined);
    this.timeEl.textContent = `${fmt(this.lastT, 1)}${d ? ` / ${fmt(d, 0)}` : ''} s`;
  }

  private async abort(): Promise<void> {
    if (!this.missionId) return;
    this.abortBtn.disabled = true;
    try {
      await abortMission(this.missionId);
      this.noteEl.textContent = 'abort requested';
      await this.refreshRecord();
    } catch (e) {
      this.noteEl.textContent = `abort: ${(e as Error).message}`;
      this.abortBtn.disabled = false;
    }
  }

  private async autoAttach(): Promise<void> {
    try {
      const running = await listMissions({ status: 'running', per_page: 5 });
      const pending = running.items.length ? running : await listMissions({ status: 'pending', per_page: 5 });
      const m = pending.items[0];
      if (m && m.id !== this.missionId) this.watch(m.id, false);
    } catch {
      /* the server may be restarting */
    }
  }

  private async fillMissionList(): Promise<void> {
    try {
      const page = await listMissions({ per_page: 15 });
      const cur = this.missionSel.value;
      const opts = [h('option', { value: '' }, 'newest running')];
      for (const m of page.items) opts.push(h('option', { value: m.id }, `${m.id} ${m.name ?? ''} (${m.status})`));
      this.missionSel.replaceChildren(...opts);
      this.missionSel.value = cur;
    } catch {
      /* keep the old list */
    }
  }

  private ticks = 0;
  private async tick(): Promise<void> {
    if (!this.el.offsetParent) return;
    this.ticks++;
    if (this.ticks % 5 === 1) void this.fillMissionList();
    if (!this.pinned && (!this.missionId || FINAL.has(this.status))) await this.autoAttach();
    if (this.missionId && !FINAL.has(this.status)) await this.refreshRecord();
    this.showTime();
  }

  dispose(): void {
    clearInterval(this.poll);
    this.stream?.close();
    this.view.dispose();
  }
}
