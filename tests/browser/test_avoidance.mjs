// Browser test: collision avoidance and the geofence in the live view (docs/ui.md "Live"),
// against a real swarm_server and three real swarm_agent processes: a hovering leader at
// (0, 0, 2) and two followers on either side of it, at (2, 0) and (-2, 0), that swap sides at
// t = 3 s ("assign": "ids", over 6 s), every straight path through the leader; with
// safety.avoidance on and a geofence box [-4, -4, 0] .. [4, 4, 5] (a smaller
// missions/crossing_swap.json). ctest name browser_avoidance, DDS domain 162.
//   1. the geofence box is drawn in the live scene (its 12 edges, the container's
//      data-geofence);
//   2. during the swap the avoidance panel (#live-avoidance) lists at least one engaged agent
//      that gives way to a neighbour (the server's `avoidance` events, data-agents,
//      data-episodes), the scene rings the agents whose newest sample has safety_active
//      (amber) and draws the line to the neighbour;
//   3. the replay of the finished mission draws the box too.
import { api, assert, launchBrowser, log, runTest, screenshot, startSwarm, waitFor } from './harness.mjs';

const FENCE = { min_m: [-4, -4, 0], max_m: [4, 4, 5] };

function mission() {
  const slot = (id, x) => ({ id, offset_m: [x, 0], start_m: [x, 0, 2] });
  return {
    version: 1,
    name: 'browser-avoidance-swap',
    duration_s: 14,
    leader: { id: 0, start_m: [0, 0, 2] },
    trajectory: { type: 'hover', center_m: [0, 0, 2] },
    formation: { law: 'ismc', frame: 'world', slots: [slot(1, 2), slot(2, -2)] },
    safety: { min_separation_m: 0.5, avoidance: { enabled: true }, geofence: FENCE },
    events: [
      { at_s: 3, formation: { slots: [{ id: 1, offset_m: [-2, 0] }, { id: 2, offset_m: [2, 0] }] }, transition_s: 6, assign: 'ids' },
    ],
  };
}

// Runs in the page before its scripts: once #live-avoidance exists, records the most agents
// it listed at once (while shown), its episode count, the texts naming a neighbour and the
// live mission time of the first; every 50 ms the scene's amber rings and avoidance lines.
const RECORDER = `(() => {
  const rec = (window.__avoidRec = { maxAgents: 0, episodes: 0, texts: [], firstT: null, ringed: 0, lineVertices: 0, engagedNow: false });
  const take = (el) => {
    if (!el.hidden) rec.maxAgents = Math.max(rec.maxAgents, Number(el.dataset.agents));
    rec.episodes = Math.max(rec.episodes, Number(el.dataset.episodes));
    const t = el.textContent;
    if (!el.hidden && /gives way to/.test(t)) {
      if (rec.firstT === null) rec.firstT = window.swarmUi?.live?.lastT ?? null;
      if (rec.texts.length < 12 && !rec.texts.includes(t)) rec.texts.push(t);
    }
  };
  const wait = setInterval(() => {
    const el = document.getElementById('live-avoidance');
    if (!el || !window.swarmUi) return;
    clearInterval(wait);
    new MutationObserver(() => take(el)).observe(el, { attributes: true, childList: true, subtree: true, characterData: true });
    take(el);
    setInterval(() => {
      const s = window.swarmUi.scene();
      rec.ringed = Math.max(rec.ringed, s.avoiding.length);
      rec.lineVertices = Math.max(rec.lineVertices, s.avoidVertices);
      rec.engagedNow = s.avoiding.length > 0 && s.avoidVertices > 0 && !el.hidden;
    }, 50);
  }, 20);
})();`;

runTest('browser_avoidance', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2] });
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  const sub = await api(swarm.base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(mission()) });
  assert([200, 201, 202].includes(sub.status), `submit: ${sub.status} ${JSON.stringify(sub.body)}`);
  const id = sub.body.id ?? sub.body.mission_record?.id;
  log(`mission ${id}`);
  await page.addInitScript(RECORDER);
  await page.goto(`${swarm.base}/#live`);
  await waitFor('the live view on the mission with frames', async () =>
    page.evaluate((mid) => window.swarmUi.live.missionId === mid && window.swarmUi.scene().frames > 10, id), { timeout: 30000 });

  // 1. The geofence box.
  const want = `${FENCE.min_m.join(',')};${FENCE.max_m.join(',')}`;
  await waitFor('data-geofence on the live scene', async () => (await page.getAttribute('#live-scene', 'data-geofence')) === want, { timeout: 10000 });
  let s = await page.evaluate(() => window.swarmUi.scene());
  assert(JSON.stringify(s.geofence) === JSON.stringify({ min: FENCE.min_m, max: FENCE.max_m }), `scene geofence ${JSON.stringify(s.geofence)}`);
  assert(s.fenceVertices === 24, `the box's 12 edges: ${s.fenceVertices} vertices`);

  // 2. The swap. A recorder in the page (installed before the page's scripts ran, below) saw
  // every change of the panel, and sampled the scene every 50 ms: the episodes last a few
  // seconds, and polls from here can come late on a loaded machine.
  let shot = false;
  const t0 = Date.now();
  for (;;) {
    const st = await page.getAttribute('#live-status .badge', 'data-status');
    if (!shot && (await page.evaluate(() => window.__avoidRec.engagedNow))) {
      shot = true;
      await screenshot(o, page, '01_avoiding');
    }
    if (['completed', 'aborted', 'failed', 'interrupted'].includes(st)) {
      assert(st === 'completed', `mission ${st}`);
      break;
    }
    assert(Date.now() - t0 < 120000, 'the mission did not finish in 120 s');
    await page.waitForTimeout(200);
  }
  const rec = await page.evaluate(() => window.__avoidRec);
  log(`avoidance panel: up to ${rec.maxAgents} agents, ${rec.episodes} episodes, first at t = ${rec.firstT} s; ` +
    `scene: up to ${rec.ringed} amber rings, ${rec.lineVertices} line vertices`);
  for (const t of rec.texts) log(`panel: ${t}`);
  assert(rec.maxAgents >= 1, `the avoidance panel listed an engaged agent during the swap (max data-agents ${rec.maxAgents})`);
  assert(rec.episodes >= 1, `an avoidance episode counted (data-episodes ${rec.episodes})`);
  assert(rec.texts.some((t) => /agent [0-2] gives way to [0-2]/.test(t)), 'the panel named a neighbour an agent gives way to');
  assert(rec.firstT !== null && rec.firstT >= 3, `the first engagement after the swap began (t = ${rec.firstT} s)`);
  assert(rec.ringed >= 1, `the scene ringed an agent whose sample has safety_active (${rec.ringed})`);
  assert(rec.lineVertices >= 2, `the scene drew a line to the neighbour (${rec.lineVertices} vertices)`);

  // 3. The replay draws the box too.
  await page.click('#tabs a[data-tab="history"]');
  const row = `#history-body tr[data-mission="${id}"]`;
  await waitFor('completed in the history', async () => (await page.getAttribute(row, 'data-status')) === 'completed');
  await page.click(row);
  await page.waitForSelector('#replay-open:not([disabled])');
  await page.click('#replay-open');
  await waitFor('the replay scene with the box', async () => {
    const r = await page.evaluate(() => window.swarmUi.replayScene());
    return r && r.fenceVertices === 24 && JSON.stringify(r.geofence) === JSON.stringify({ min: FENCE.min_m, max: FENCE.max_m });
  }, { timeout: 15000 });
  assert((await page.getAttribute('#replay-scene', 'data-geofence')) === want, 'data-geofence on the replay scene');
  await screenshot(o, page, '02_replay_fence');
  assert(!errors.length, `no page errors: ${errors.join('; ')}`);
});
