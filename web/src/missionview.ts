// A mission on screen: the 3-D scene, the three plots and the scene controls. Fed frames
// by the live view (SSE) or by the replay player; knows nothing about where they come from.

import { h } from './dom';
import { Plot } from './plots';
import { SwarmScene } from './scene';
import { TelemetryStore, type Frame } from './telemetry';
import { agentIds, type JsonObject } from './mission';

export class MissionView {
  readonly el: HTMLElement;
  readonly store = new TelemetryStore();
  readonly scene: SwarmScene;
  readonly plots: Plot[];
  private agentSel: HTMLSelectElement;
  private order: number[] = [];
  private timer: ReturnType<typeof setInterval>;
  private agentCount = 0;
  /** Time spent redrawing the plots [ms] (window.__swarmStats). */
  plotMs = 0;

  constructor(readonly name: string) {
    const sceneBox = h('div', { class: 'scene', id: `${name}-scene` });
    const follow = h('input', { type: 'checkbox', checked: true });
    const labels = h('input', { type: 'checkbox', checked: true });
    this.agentSel = h('select', { 'aria-label': 'agent of the command plot', class: 'agent-select' });
    const indexOf = (id: number) => Math.max(this.order.indexOf(id) - 1, 0);
    this.plots = [
      new Plot('formation', 'Formation error of each follower |p − p_slot|', this.store, indexOf),
      new Plot('tracking', "Leader's tracking error |p − p_ref|", this.store, indexOf),
      new Plot('commands', 'Control commands (red: saturated)', this.store, indexOf),
    ];
    // Plot ids are unique per view.
    for (const p of this.plots) p.el.id = `${name}-plot-${p.kind}`;
    this.el = h(
      'div',
      { class: 'mission-view' },
      h(
        'div',
        { class: 'scene-col' },
        sceneBox,
        h(
          'div',
          { class: 'scene-tools' },
          h('label', { class: 'inline' }, follow, ' follow swarm'),
          h('label', { class: 'inline' }, labels, ' labels'),
          h('span', { class: 'legend' }, h('i', { class: 'sw leader' }), 'leader ', h('i', { class: 'sw ghost' }), 'slot ', h('i', { class: 'sw path' }), 'reference path ', h('i', { class: 'sw avoid' }), 'avoiding ', h('i', { class: 'sw fence' }), 'geofence'),
        ),
      ),
      h(
        'div',
        { class: 'plot-col' },
        this.plots[0].el,
        this.plots[1].el,
        h('div', { class: 'plot-tools' }, h('label', { class: 'inline' }, 'Commands of agent ', this.agentSel)),
        this.plots[2].el,
      ),
    );
    this.scene = new SwarmScene(sceneBox);
    follow.addEventListener('change', () => this.scene.setFollow(follow.checked));
    sceneBox.addEventListener('followchange', (e) => (follow.checked = (e as CustomEvent).detail));
    labels.addEventListener('change', () => this.scene.setLabels(labels.checked));
    this.agentSel.addEventListener('change', () => {
      this.plots[2].agent = Number(this.agentSel.value);
      this.plots[2].refresh(true);
      this.scene.select(Number(this.agentSel.value));
    });
    this.timer = setInterval(() => {
      const t0 = performance.now();
      this.plots.forEach((p) => p.refresh());
      // uPlot draws in a microtask queued by setData: count it too.
      queueMicrotask(() => (this.plotMs += performance.now() - t0));
    }, 250);
  }

  setMission(m: JsonObject | null): void {
    this.store.clear();
    this.scene.setMission(m);
    this.order = m ? agentIds(m) : [];
    this.agentCount = 0;
    this.fillAgents(this.order);
    this.scene.setLabels(this.order.length <= 16);
    (this.el.querySelectorAll('.scene-tools input')[1] as HTMLInputElement).checked = this.order.length <= 16;
  }

  private fillAgents(ids: number[]): void {
    const cur = this.agentSel.value;
    this.agentSel.replaceChildren(...ids.map((id, i) => h('option', { value: String(id) }, i === 0 ? `${id} (leader)` : String(id))));
    if (cur && ids.includes(Number(cur))) this.agentSel.value = cur;
    this.plots[2].agent = ids.length ? Number(this.agentSel.value) : null;
  }

  /** Adds a frame to plots and scene. */
  push(f: Frame): void {
    this.store.add(f);
    this.scene.update(f);
    if (this.store.ids.length !== this.agentCount) {
      this.agentCount = this.store.ids.length;
      const ids = [...new Set([...this.order, ...this.store.ids])];
      this.fillAgents(ids);
    }
  }

  /** Clears data (replay seek) without forgetting the mission. */
  clearData(): void {
    this.store.clear();
    this.scene.reset();
  }

  refreshNow(): void {
    this.plots.forEach((p) => p.refresh(true));
  }

  dispose(): void {
    clearInterval(this.timer);
    this.plots.forEach((p) => p.dispose());
    this.scene.dispose();
  }
}
