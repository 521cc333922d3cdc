// Browser test: the mission editor, a live mission and its replay, against a real
// swarm_server and three real swarm_agent processes (docs/ui.md "Browser tests").
//   1. load the UI; pick paper mission 1 from the presets (screenshot: ui_editor.png)
//   2. submit it; the 3-D scene's quadrotors move and the formation-error plot fills
//   3. the agents panel lists three flying agents
//   4. the live view mid-flight (screenshot: ui_live.png); the mission completes
//   5. History: open the finished mission, replay it from its flight log: play, pause, seek
import { api, assert, launchBrowser, log, runTest, screenshot, sleep, startSwarm, waitFor } from './harness.mjs';

// Tolerances: the leader flies the spiral at about 3 m/s, so in 2 s it moves well over
// 0.2 m; every agent's drawn position must change by more than 1 mm (a follower may be
// hovering: on a loaded machine an agent can miss its leader's deadline and apply the
// mission's leader-loss policy, which is the system working, not a UI failure).
// 20 plot points = under 1 s of the 25 Hz stream.
const MOVE_M = 0.2;
const CHANGE_M = 1e-3;
const MIN_POINTS = 20;

const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

async function scenePositions(page, which = 'scene') {
  return page.evaluate((w) => {
    const d = window.swarmUi[w]();
    return d ? Object.fromEntries(d.agents.map((a) => [a.id, a.p])) : {};
  }, which);
}

runTest('browser_live_replay', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2] });
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);

  // 1. The editor with paper mission 1 from its preset.
  await page.goto(`${swarm.base}/`);
  await page.waitForSelector('#mission-form fieldset');
  await waitFor('the health badge', async () => (await page.textContent('#health')) === 'server ok');
  await page.selectOption('#preset-select', 'paper2'); // away and back: the preset really loads
  await page.selectOption('#preset-select', 'paper1');
  const doc = JSON.parse(await page.inputValue('#mission-json'));
  assert(doc.name === 'paper-mission-1', `preset name ${doc.name}`);
  assert(doc.formation.slots.length === 2, 'two slots');
  assert((await page.getAttribute('#slot-preview', 'data-slots')) === '2', 'slot preview shows two slots');
  assert(Number(await page.getAttribute('#path-preview', 'data-points')) > 100, 'path preview sampled');
  await screenshot(o, page, '01_editor_paper_mission1', 'ui_editor.png');

  // 2. Submit; the live view shows it running.
  await page.click('#submit-mission');
  await page.waitForFunction(() => location.hash === '#live');
  const id = await waitFor('the submitted mission id', async () => {
    const t = await page.textContent('#live-title');
    return /^m-\d+/.test(t) ? t.split(' ')[0] : null;
  });
  log(`mission ${id} submitted`);
  await waitFor('status running', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'running', { timeout: 20000 });
  await waitFor('telemetry frames in the scene', async () => (await page.evaluate(() => window.swarmUi.scene().frames)) > 10, { timeout: 20000 });
  const p0 = await scenePositions(page);
  await sleep(2000);
  const p1 = await scenePositions(page);
  for (const aid of [0, 1, 2]) {
    assert(p0[aid] && p1[aid], `agent ${aid} is in the scene`);
    const d = dist(p0[aid], p1[aid]);
    log(`agent ${aid} moved ${d.toFixed(3)} m in 2 s`);
    assert(d > (aid === 0 ? MOVE_M : CHANGE_M), `agent ${aid} moved ${d} m`);
  }
  await waitFor('formation-error points', async () => Number(await page.getAttribute('#live-plot-formation', 'data-points')) > MIN_POINTS);
  assert((await page.getAttribute('#live-plot-formation', 'data-series')) === '2', 'one formation-error series per follower');
  assert(Number(await page.getAttribute('#live-plot-tracking', 'data-points')) > 0, 'tracking-error plot has data');
  const sceneInfo = await page.evaluate(() => window.swarmUi.scene());
  assert(sceneInfo.ghosts === 2, `two slot ghosts, found ${sceneInfo.ghosts}`);
  assert(sceneInfo.pathPoints > 100, 'reference path drawn');
  await screenshot(o, page, '02_live_early');

  // 3. The agents panel: three flying agents.
  await page.click('#tabs a[data-tab="agents"]');
  await waitFor('three flying agents', async () =>
    (await page.$$eval('#agents-body tr[data-status="flying"]', (rows) => rows.map((r) => r.dataset.agent)))
      .sort().join(',') === '0,1,2', { timeout: 15000 });
  const roles = await page.$$eval('#agents-body tr', (rows) => rows.map((r) => r.dataset.role));
  assert(roles.includes('leader') && roles.filter((r) => r === 'follower').length === 2, `roles ${roles}`);
  await screenshot(o, page, '03_agents_flying');

  // 4. The live view mid-flight, then the end of the mission.
  await page.click('#tabs a[data-tab="live"]');
  await waitFor('mission time past 12 s', async () => parseFloat(await page.textContent('#live-time')) > 12, { timeout: 30000 });
  await screenshot(o, page, '04_live_view', 'ui_live.png');
  await waitFor('status completed', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'completed', { timeout: 60000 });
  const rec = await api(swarm.base, `/missions/${id}`);
  assert(rec.body.status === 'completed', `server says ${rec.body.status}`);

  // 5. Replay from the flight log.
  await page.click('#tabs a[data-tab="history"]');
  const row = `#history-body tr[data-mission="${id}"]`;
  await page.waitForSelector(row);
  await waitFor('completed in the history', async () => (await page.getAttribute(row, 'data-status')) === 'completed');
  await page.click(row);
  await page.waitForSelector('#history-metrics');
  await page.waitForSelector('#replay-open:not([disabled])');
  assert((await page.getAttribute('#download-csv', 'href')).includes(`/missions/${id}/log?format=csv`), 'CSV link');
  await page.click('#replay-open');
  await waitFor('the flight log loaded into the player', async () => (await page.getAttribute('.player', 'data-loaded')) === 'true', { timeout: 60000 });
  const frames = Number(await page.getAttribute('.player', 'data-frames'));
  log(`replay: ${frames} frames`);
  assert(frames > 100, `replay frames ${frames}`);
  await page.selectOption('#replay-speed', '5');
  await page.click('#replay-play');
  await sleep(1500);
  await page.click('#replay-play'); // pause
  const t1 = Number(await page.getAttribute('.player', 'data-t'));
  assert(t1 > 1 && (await page.getAttribute('.player', 'data-playing')) === 'false', `played to ${t1} s and paused`);
  await sleep(500);
  assert(Number(await page.getAttribute('.player', 'data-t')) === t1, 'paused: time stands still');
  const r1 = await scenePositions(page, 'replayScene');
  // Seek with the time slider to 20 s.
  await page.$eval('#replay-slider', (el) => {
    el.value = '20';
    el.dispatchEvent(new Event('input', { bubbles: true }));
  });
  const r2 = await scenePositions(page, 'replayScene');
  assert(Math.abs(Number(await page.getAttribute('.player', 'data-t')) - 20) < 1e-6, 'seeked to 20 s');
  for (const aid of [0, 1, 2]) assert(r1[aid] && r2[aid], `replayed agent ${aid} in the scene`);
  assert(dist(r1[0], r2[0]) > MOVE_M, `the replayed leader moved on seek: ${dist(r1[0], r2[0])} m`);
  assert(Number(await page.getAttribute('#replay-plot-formation', 'data-points')) > MIN_POINTS, 'replay formation plot has data');
  await page.waitForTimeout(400);
  await screenshot(o, page, '05_replay');
  assert(!errors.length, `no page errors: ${errors.join('; ')}`);
});
