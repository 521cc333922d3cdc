// Browser test: changing a running mission's formation from the live view
// (POST /missions/{id}/formation, docs/api.md), against a real swarm_server and three real
// swarm_agent processes flying paper mission 1 (docs/ui.md "Browser tests").
// ctest name browser_formation_change, DDS domain 161.
//   1. the "Change formation" panel appears for the running mission, starting from its
//      formation; pick a line preset 3 m apart, transition 2 s, assignment by id; submit:
//      the 202 answer is shown (revision, time, the assignment of agents 1 and 2), and the
//      live bar names the revision (the stream's `revision` event);
//   2. an invalid formation (spacing -1 m) is answered 422 and the error is shown on the
//      spacing field (its path);
//   3. after the mission ends the panel is hidden; a direct POST answers 409;
//   4. History lists the mission's revision.
import fs from 'node:fs';
import path from 'node:path';
import { api, assert, launchBrowser, log, runTest, screenshot, startSwarm, waitFor } from './harness.mjs';

runTest('browser_formation_change', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2] });
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  const doc = JSON.parse(fs.readFileSync(path.join(o.source, 'missions', 'paper_mission1.json'), 'utf8'));
  delete doc.$schema;
  doc.duration_s = 25;
  const sub = await api(swarm.base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(doc) });
  assert([200, 201, 202].includes(sub.status), `submit: ${sub.status} ${JSON.stringify(sub.body)}`);
  const id = sub.body.id ?? sub.body.mission_record?.id;
  log(`mission ${id}`);
  await page.goto(`${swarm.base}/#live`);
  await waitFor('status running', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'running', { timeout: 30000 });

  // 1. A line preset, 3 m apart, by id.
  await waitFor('the panel', () => page.isVisible('#formation-change'));
  await page.click('#formation-change summary');
  await page.selectOption('#fc-formation-shape', 'line');
  await page.fill('#formation-change [data-path="/formation/spacing_m"] input', '3');
  await page.dispatchEvent('#formation-change [data-path="/formation/spacing_m"] input', 'change');
  await page.fill('#fc-transition', '2');
  await page.selectOption('#fc-assign', 'ids');
  await page.click('#fc-submit');
  await page.waitForSelector('#fc-accepted, #fc-error', { timeout: 15000 });
  assert(await page.isVisible('#fc-accepted'), `accepted: ${await page.textContent('#fc-result')}`);
  const text = await page.textContent('#fc-result');
  log(`answer: ${text}`);
  assert(/revision \d+/.test(text) && /over 2\.0 s/.test(text) && /assignment ids/.test(text), `the 202 answer shown: ${text}`);
  assert(/\b1: \(/.test(text) && /\b2: \(/.test(text), `the assignment of 1 and 2: ${text}`);
  // The live bar names the revision (SSE event `revision`), and the slot ghosts follow it.
  await waitFor('the revision in the live bar', async () => /Formation revision \d+: 2 slots from t = /.test((await page.textContent('#live-revision')) ?? ''), { timeout: 10000 });
  await screenshot(o, page, '01_formation_changed');

  // 2. An invalid spacing: 422 on its field.
  await page.fill('#formation-change [data-path="/formation/spacing_m"] input', '-1');
  await page.dispatchEvent('#formation-change [data-path="/formation/spacing_m"] input', 'change');
  await page.click('#fc-submit');
  await page.waitForSelector('#fc-error', { timeout: 15000 });
  const ep = await page.getAttribute('#fc-error', 'data-path');
  assert(ep.startsWith('/formation'), `error path names the formation: ${ep}`);
  assert(await page.isVisible('#formation-change .has-error .field-error'), 'the error is shown on a field');
  await screenshot(o, page, '02_formation_error');

  // 3. After the end.
  await waitFor('status completed', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'completed', { timeout: 90000 });
  await waitFor('the panel hidden', async () => !(await page.isVisible('#formation-change')), { timeout: 5000 });
  const late = await api(swarm.base, `/missions/${id}/formation`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ formation: { preset: 'line', spacing_m: 2, count: 2 }, transition_s: 2, assign: 'ids' }),
  });
  assert(late.status === 409, `409 after the end, got ${late.status}`);

  // 4. History lists the revision.
  await page.click('#tabs a[data-tab="history"]');
  const row = `#history-body tr[data-mission="${id}"]`;
  await waitFor('the mission in the history', async () => (await page.getAttribute(row, 'data-status')) === 'completed');
  await page.click(row);
  await page.waitForSelector('#history-revisions', { timeout: 10000 });
  const revs = await page.textContent('#history-revisions');
  log(`history: ${revs}`);
  assert(/Formation revision 1: 2 slots from t = /.test(revs), `the revision in the history: ${revs}`);
  assert(!errors.length, `no page errors: ${errors.join('; ')}`);
});
