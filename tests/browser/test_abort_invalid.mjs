// Browser test: the token prompt, validation errors next to their fields, and aborting a
// mission, against a real swarm_server (with a bearer token) and three real swarm_agent
// processes (docs/ui.md "Browser tests").
//   0. submitting asks for the token: a wrong one is refused, the right one is used
//   1. an invalid mission (a duplicate slot id) -> the server's 400 shows next to that id
//   2. an invalid value typed into the JSON text -> the error shows next to its form field;
//      avoidance and a geofence set in the safety section reach the JSON, and a neighbour
//      radius inside the keep-out distance shows the server's error next to its field
//   3. a valid mission, aborted from the live view -> its status changes to aborted; agent 2's
//      clock runs 2 s ahead (libfaketime): the agents page shows that it refuses the mission
import { api, assert, clockOffsetEnv, launchBrowser, log, runTest, screenshot, startSwarm, waitFor } from './harness.mjs';

async function fieldError(page, pointer) {
  return page.evaluate((p) => {
    const box = [...document.querySelectorAll('.field-error')].find((b) => !b.hidden && b.dataset.errorPath === p);
    if (!box) return null;
    const holder = box.parentElement;
    return { text: box.textContent, holder: holder.dataset.path ?? null, visible: box.getBoundingClientRect().height > 0 };
  }, pointer);
}

const TOKEN = 'browser-test-token';

async function answerToken(page, token) {
  await page.waitForSelector('#token-dialog[open]');
  await page.fill('#token-input', token);
  await page.click('#token-ok');
}

runTest('browser_abort_invalid', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [0, 1, 2], token: TOKEN, agentEnv: { 2: clockOffsetEnv(2) } });
  const anon = await api(swarm.base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: '{}' });
  assert(anon.status === 401, `the server requires the token (got ${anon.status})`);
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  await page.goto(`${swarm.base}/`);
  await page.waitForSelector('#mission-form fieldset');
  await page.selectOption('#preset-select', 'paper1');

  // 1. Duplicate slot id, entered in the form.
  const idInput = '[data-path="/formation/slots/1/id"] input';
  await page.fill(idInput, '1');
  assert(JSON.parse(await page.inputValue('#mission-json')).formation.slots[1].id === 1, 'the form writes the JSON');
  // 0. The first submit asks for the token; a wrong one ends in "not authorized".
  await page.click('#submit-mission');
  await answerToken(page, 'wrong-token');
  await waitFor('the unauthorized message', async () => /Not authorized/.test((await page.textContent('#submit-error')) ?? ''));
  await screenshot(o, page, '00_token_refused');
  // The next submit asks again, now with the right token.
  await page.click('#submit-mission');
  await answerToken(page, TOKEN);
  const e1 = await waitFor('the error next to /formation/slots/1/id', () => fieldError(page, '/formation/slots/1/id'));
  log(`error shown at ${e1.holder}: ${e1.text}`);
  assert(e1.holder === '/formation/slots/1/id' && e1.visible, `error placed at ${e1.holder}`);
  assert(/duplicate_id/.test(e1.text), `error text: ${e1.text}`);
  assert(await page.$eval(idInput, (el) => el.closest('.field').classList.contains('has-error')), 'the field is marked');
  assert((await page.evaluate(() => location.hash)) !== '#live', 'stays in the editor');
  await screenshot(o, page, '01_invalid_slot_id');

  // 2. Out-of-range value typed into the JSON text.
  await page.selectOption('#preset-select', 'paper1');
  const doc = JSON.parse(await page.inputValue('#mission-json'));
  doc.wind.amplitude_m_s = 99;
  await page.fill('#mission-json', JSON.stringify(doc, null, 2));
  await page.waitForFunction(() => document.querySelector('[data-path="/wind/amplitude_m_s"] input').value === '99');
  await page.click('#submit-mission');
  const e2 = await waitFor('the error next to /wind/amplitude_m_s', () => fieldError(page, '/wind/amplitude_m_s'));
  assert(e2.holder === '/wind/amplitude_m_s' && /out_of_range/.test(e2.text), `error ${JSON.stringify(e2)}`);
  await screenshot(o, page, '02_invalid_wind');

  // 2b. The safety section: avoidance and a geofence set in the form reach the JSON; a
  // neighbour radius inside the filter's keep-out distance is refused next to its field.
  await page.selectOption('#preset-select', 'paper1');
  await page.selectOption('[data-path="/safety/avoidance/enabled"] select', 'on');
  await page.fill('[data-path="/safety/avoidance/radius_m"] input', '0.6');
  for (const [i, lo, hi] of [[0, -10, 10], [1, -10, 10], [2, -1, 20]]) {
    await page.fill(`[data-path="/safety/geofence/min_m/${i}"]`, String(lo));
    await page.fill(`[data-path="/safety/geofence/max_m/${i}"]`, String(hi));
  }
  const safety = JSON.parse(await page.inputValue('#mission-json')).safety;
  assert(
    JSON.stringify(safety) === JSON.stringify({ avoidance: { enabled: true, radius_m: 0.6 }, geofence: { min_m: [-10, -10, -1], max_m: [10, 10, 20] } }),
    `the form writes the safety section: ${JSON.stringify(safety)}`,
  );
  await page.click('#submit-mission');
  const e2b = await waitFor('the error next to /safety/avoidance/radius_m', () => fieldError(page, '/safety/avoidance/radius_m'));
  assert(e2b.holder === '/safety/avoidance/radius_m' && /out_of_range/.test(e2b.text) && /keep-out/.test(e2b.text), `error ${JSON.stringify(e2b)}`);
  await screenshot(o, page, '02b_avoidance_radius');

  // 3. A valid mission, aborted while it runs.
  await page.selectOption('#preset-select', 'paper1');
  await page.fill('[data-path="/duration_s"] input', '60');
  await page.fill('[data-path="/name"] input', 'to-abort');
  await page.click('#submit-mission');
  await page.waitForFunction(() => location.hash === '#live');
  const id = await waitFor('the mission id', async () => {
    const t = await page.textContent('#live-title');
    return /^m-\d+/.test(t) ? t.split(' ')[0] : null;
  });
  await waitFor('status running', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'running', { timeout: 20000 });
  await waitFor('telemetry', async () => (await page.evaluate(() => window.swarmUi.scene().frames)) > 10, { timeout: 20000 });
  // Agent 2 refuses it: its clock is 2 s off the server's (docs/agents.md "Clocks").
  await page.click('#tabs a[data-tab="agents"]');
  const clockCell = '#agents-body tr[data-agent="2"] td[data-clock]';
  await waitFor('agent 2 refusing for its clock', async () => (await page.getAttribute(clockCell, 'data-clock')) === 'refused', { timeout: 15000 });
  const clockText = await page.textContent(clockCell);
  log(`agent 2's clock cell: ${clockText}`);
  assert(/^refused: -(1999|2000)\.\d ms/.test(clockText), `agent 2's clock cell: ${clockText}`);
  assert(await page.$eval(clockCell, (el) => el.classList.contains('warn')), 'the refusal is marked');
  assert((await page.getAttribute('#agents-body tr[data-agent="1"] td[data-clock]', 'data-clock')) === 'synced', 'agent 1 is synced');
  await screenshot(o, page, '03_agents_clock_refused');
  await page.click('#tabs a[data-tab="live"]');
  await page.click('#abort-mission');
  await waitFor('status aborted in the live view', async () => (await page.getAttribute('#live-status .badge', 'data-status')) === 'aborted', { timeout: 20000 });
  assert(await page.isDisabled('#abort-mission'), 'abort button disabled after the abort');
  const rec = await api(swarm.base, `/missions/${id}`);
  assert(rec.body.status === 'aborted', `server says ${rec.body.status}`);
  await screenshot(o, page, '04_aborted_live');
  await page.click('#tabs a[data-tab="history"]');
  await waitFor('aborted in the history', async () => (await page.getAttribute(`#history-body tr[data-mission="${id}"]`, 'data-status')) === 'aborted');
  await screenshot(o, page, '05_aborted_history');
  assert(!errors.length, `no page errors: ${errors.join('; ')}`);
});
