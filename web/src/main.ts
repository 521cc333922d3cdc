// App shell: tabs (hash routing), the token prompt, server health, and a small test hook
// (window.swarmUi) that reports what the scene and the plots hold.

import './style.css';
import { getJson, setTokenPrompt } from './api';
import { AgentsPanel } from './agents';
import { $ } from './dom';
import { Editor } from './editor';
import { HistoryPanel } from './history';
import { LiveView } from './live';

const TABS = ['editor', 'live', 'agents', 'history'] as const;
type Tab = (typeof TABS)[number];

function showTab(tab: Tab): void {
  for (const t of TABS) {
    $(`#tab-${t}`).hidden = t !== tab;
    document.querySelector(`#tabs a[data-tab="${t}"]`)?.classList.toggle('active', t === tab);
  }
  window.dispatchEvent(new Event('resize'));
}

function route(): void {
  const t = location.hash.replace('#', '') as Tab;
  showTab(TABS.includes(t) ? t : 'editor');
}

function askToken(reason: string): Promise<string | null> {
  const dlg = $('#token-dialog') as HTMLDialogElement;
  const input = $('#token-input') as HTMLInputElement;
  $('#token-reason').textContent = reason;
  input.value = '';
  return new Promise((resolve) => {
    dlg.addEventListener(
      'close',
      () => resolve(dlg.returnValue === 'ok' && input.value.trim() ? input.value.trim() : null),
      { once: true },
    );
    dlg.showModal();
    input.focus();
  });
}

async function health(): Promise<void> {
  const el = $('#health');
  try {
    const hz = await getJson<Record<string, unknown>>('/health');
    const ok = hz.status === undefined || hz.status === 'ok';
    el.textContent = ok ? 'server ok' : `server ${String(hz.status)}`;
    el.className = `health ${ok ? 'ok' : 'bad'}`;
  } catch (e) {
    el.textContent = 'server unreachable';
    el.className = 'health bad';
    el.title = (e as Error).message;
  }
}

setTokenPrompt(askToken);
const live = new LiveView($('#tab-live'));
const editor = new Editor($('#tab-editor'), (m) => {
  if (m.id) live.watch(m.id);
  location.hash = '#live';
});
const agents = new AgentsPanel($('#tab-agents'));
const history = new HistoryPanel($('#tab-history'));

window.addEventListener('hashchange', () => {
  route();
  if (location.hash === '#agents') void agents.refresh(true);
  if (location.hash === '#history') void history.refresh(true);
});
route();
void health();
setInterval(() => void health(), 5000);
setInterval(() => {
  $('#agents-count').textContent = agents.agents.length ? String(agents.agents.length) : '';
}, 1000);

// For the browser tests and for debugging from the console.
declare global {
  interface Window {
    swarmUi: unknown;
    __swarmStats: unknown;
  }
}
window.swarmUi = {
  editor,
  live,
  agents,
  history,
  scene: () => live.view.scene.debug(),
  replayScene: () => history.replayView()?.scene.debug() ?? null,
  /** The replay view's cheap counters (tests/browser/bench_ui_replay.mjs). */
  replayCounters: () => {
    const v = history.replayView();
    return v ? { ...v.scene.counters(), plotMs: v.plotMs } : null;
  },
};

// Read-only counters of the live view, cheap enough to poll every second while it draws
// (tests/browser/bench_ui_agents.mjs): frames drawn, batches received and their ids, lags.
Object.defineProperty(window, '__swarmStats', {
  value: Object.freeze({
    snapshot: () => ({ ...live.stats.snapshot(), ...live.view.scene.counters(), plotMs: live.view.plotMs, mission: live.missionId }),
    lags: (from = 0) => live.stats.lags(from),
  }),
  writable: false,
});
