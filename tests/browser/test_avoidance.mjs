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

runTest('browser_avoidance', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2] });
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  const sub = await api(swarm.base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(mission()) });
  assert([200, 201, 202].includes(sub.status), `submit: ${sub.status} ${JSON.stringify(sub.body)}`);
  const id = sub.body.id ?? sub.body.mission_record?.id;
  log(`mission ${id}`);
  await page.goto(`${swarm.base}/#live`);
  await waitFor('the live view on the mission with frames', async () =>
    page.evaluate((mid) => window.swarmUi.live.missionId === mid && window.swarmUi.scene().frames > 10, id), { timeout: 30000 });

  // 1. The geofence box.
  const want = `${FENCE.min_m.join(',')};${FENCE.max_m.join(',')}`;
  await waitFor('data-geofence on the live scene', async () => (await page.getAttribute('#live-scene', 'data-geofence')) === want, { timeout: 10000 });
  let s = await page.evaluate(() => window.swarmUi.scene());
  assert(JSON.stringify(s.geofence) === JSON.stringify({ min: FENCE.min_m, max: FENCE.max_m }), `scene geofence ${JSON.stringify(s.geofence)}`);
  assert(s.fenceVertices === 24, `the box's 12 edges: ${s.fenceVertices} vertices`);

  // 2. The swap: poll the panel and the scene until the mission ends.
  let maxAgents = 0;
  let episodes = 0;
  let giveWay = '';
  let ringed = 0;
  let lineVertices = 0;
  let shot = false;
  const t0 = Date.now();
  for (;;) {
    const st = await page.getAttribute('#live-status .badge', 'data-status');
    const p = await page.evaluate(() => {
      const el = document.getElementById('live-avoidance');
      const sc = window.swarmUi.scene();
      return {
        agents: Number(el?.dataset.agents ?? 0),
        episodes: Number(el?.dataset.episodes ?? 0),
        visible: !!el && !el.hidden,
        text: el?.textContent ?? '',
        avoiding: sc.avoiding.length,
        avoidVertices: sc.avoidVertices,
      };
    });
    maxAgents = Math.max(maxAgents, p.visible ? p.agents : 0);
    episodes = Math.max(episodes, p.episodes);
    ringed = Math.max(ringed, p.avoiding);
    lineVertices = Math.max(lineVertices, p.avoidVertices);
    if (!giveWay && p.visible && /agent [0-2] gives way to [0-2]/.test(p.text)) {
      giveWay = p.text;
      log(`panel: ${p.text}`);
    }
    if (!shot && p.visible && p.avoiding > 0 && p.avoidVertices > 0) {
      shot = true;
      await screenshot(o, page, '01_avoiding');
    }
    if (['completed', 'aborted', 'failed', 'interrupted'].includes(st)) {
      assert(st === 'completed', `mission ${st}`);
      break;
    }
    assert(Date.now() - t0 < 120000, 'the mission did not finish in 120 s');
    await page.waitForTimeout(100);
  }
  log(`avoidance panel: up to ${maxAgents} agents, ${episodes} episodes; scene: up to ${ringed} amber rings, ${lineVertices} line vertices`);
  assert(maxAgents >= 1, `the avoidance panel listed an engaged agent during the swap (max data-agents ${maxAgents})`);
  assert(episodes >= 1, `an avoidance episode counted (data-episodes ${episodes})`);
  assert(giveWay, 'the panel named a neighbour an agent gives way to');
  assert(ringed >= 1, `the scene ringed an agent whose sample has safety_active (${ringed})`);
  assert(lineVertices >= 2, `the scene drew a line to the neighbour (${lineVertices} vertices)`);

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
