// Browser test: the live view's log-scale error plots, the selected agent's highlight and
// the separation highlight, against a real swarm_server and three real swarm_agent
// processes flying paper mission 1 (docs/ui.md "Browser tests").
//   1. the formation-error plot's "log" toggle: the y scale becomes logarithmic (uPlot distr
//      3, equal pixel steps per decade) and back to linear (unequal steps);
//   2. choosing an agent for the command plot rings it in the scene;
//   3. a `separation` event (fed through the live view's event handler, the code path the
//      SSE stream takes; the server's side is tested with the server) draws a red line and
//      two rings and lists the pair; the same event with "cleared": true removes them; an
//      event of another mission is ignored.
import fs from 'node:fs';
import path from 'node:path';
import { api, assert, launchBrowser, log, runTest, screenshot, startSwarm, waitFor } from './harness.mjs';

const DECADES = [0.001, 0.01, 0.1, 1];

async function yScale(page, which) {
  return page.evaluate(({ w, v }) => window.swarmUi.live.view.plots[w].yScale(v), { w: which, v: DECADES });
}
const steps = (pos) => pos.slice(1).map((p, i) => pos[i] - p); // pixels per decade (y grows down)

runTest('browser_plots_separation', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2] });
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  const doc = JSON.parse(fs.readFileSync(path.join(o.source, 'missions', 'paper_mission1.json'), 'utf8'));
  delete doc.$schema;
  const sub = await api(swarm.base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(doc) });
  assert([200, 201, 202].includes(sub.status), `submit: ${sub.status} ${JSON.stringify(sub.body)}`);
  const id = sub.body.id ?? sub.body.mission_record?.id;
  log(`mission ${id}`);
  await page.goto(`${swarm.base}/#live`);
  await waitFor('the live view on the mission with frames', async () =>
    page.evaluate((mid) => window.swarmUi.live.missionId === mid && window.swarmUi.scene().frames > 10, id), { timeout: 30000 });
  await waitFor('formation-error points', async () => Number(await page.getAttribute('#live-plot-formation', 'data-points')) > 20, { timeout: 20000 });

  // 1. Log scale.
  const lin = await yScale(page, 0);
  assert(lin && lin.distr === 1, `linear at first: ${JSON.stringify(lin)}`);
  await page.check('#live-plot-formation .plot-log');
  await waitFor('data-scale log', async () => (await page.getAttribute('#live-plot-formation', 'data-scale')) === 'log');
  const lg = await yScale(page, 0);
  const d = steps(lg.pos);
  log(`log axis: ${lg.pos.map((p) => p.toFixed(1)).join(', ')} px for ${DECADES.join(', ')} m`);
  assert(lg.distr === 3, `uPlot distr 3 (log), got ${lg.distr}`);
  assert(d.every((x) => x > 5) && Math.max(...d) - Math.min(...d) < 0.5, `equal steps per decade: ${d}`);
  await page.check('#live-plot-tracking .plot-log');
  assert((await yScale(page, 1)).distr === 3, 'tracking plot log too');
  await screenshot(o, page, '01_log_scale');
  await page.uncheck('#live-plot-formation .plot-log');
  const back = await yScale(page, 0);
  const db = steps(back.pos);
  assert(back.distr === 1 && db[2] > 5 * db[0], `linear again (1 m .. 0.1 m spans far more than 0.01 .. 0.001): ${db}`);
  assert((await page.getAttribute('#live-plot-formation', 'data-scale')) === 'linear', 'data-scale linear');

  // 2. Selection highlight.
  await page.locator('#tab-live .agent-select').selectOption('2');
  await waitFor('agent 2 selected and ringed', async () => {
    const s = await page.evaluate(() => window.swarmUi.scene());
    return s.selected === 2 && s.rings === 1;
  });

  // 3. Separation.
  const feed = (data) => page.evaluate((x) => window.swarmUi.live.handleEvent({ event: 'separation', data: JSON.stringify(x) }), data);
  await feed({ mission_id: 'm-999999', a: 0, b: 1, distance_m: 0.3, limit_m: 0.5, t_s: 1 });
  assert((await page.getAttribute('#live-separation', 'data-pairs')) === '0', 'another mission\'s event is ignored');
  await feed({ mission_id: id, a: 2, b: 1, distance_m: 0.42, limit_m: 0.5, t_s: 12.3 });
  await waitFor('the pair in the warning', async () => (await page.getAttribute('#live-separation', 'data-pairs')) === '1');
  assert(await page.isVisible('#live-separation'), 'warning visible');
  const txt = await page.textContent('#live-separation');
  assert(/1–2: 0\.420 m \(limit 0\.50 m\) at 12\.3 s/.test(txt), `warning text: ${txt}`);
  let s = await page.evaluate(() => window.swarmUi.scene());
  assert(JSON.stringify(s.separation) === '[[1,2]]', `scene pair ${JSON.stringify(s.separation)}`);
  assert(s.rings === 3 && s.pairVertices === 2, `selected + two red rings, one line: rings ${s.rings}, vertices ${s.pairVertices}`);
  await page.waitForTimeout(300);
  await screenshot(o, page, '02_separation');
  await feed({ mission_id: id, a: 1, b: 2, distance_m: 0.55, limit_m: 0.5, t_s: 13.0, cleared: true });
  await waitFor('the warning gone', async () => !(await page.isVisible('#live-separation')));
  s = await page.evaluate(() => window.swarmUi.scene());
  assert(s.separation.length === 0 && s.rings === 1 && s.pairVertices === 0, `cleared: ${JSON.stringify(s.separation)}, rings ${s.rings}`);
  assert(!errors.length, `no page errors: ${errors.join('; ')}`);
});
