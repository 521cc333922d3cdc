// Browser test: the API reference page (docs/api.md "OpenAPI") against a real swarm_server
// (no agents needed): the UI's "API reference" link leads to /reference/, which renders the
// server's GET /api/v1/openapi.json with Swagger UI; the operations it shows are exactly the
// documented ones, and the page has no script errors.
import { api, assert, launchBrowser, log, runTest, screenshot, startSwarm, waitFor } from './harness.mjs';

runTest('browser_api_reference', async (o, { track }) => {
  const swarm = await startSwarm(o, { ids: [] });
  const doc = (await api(swarm.base, '/openapi.json')).body;
  const documented = [];
  for (const [p, item] of Object.entries(doc.paths)) {
    for (const m of ['get', 'post', 'put', 'patch', 'delete']) if (item[m]) documented.push(`${m.toUpperCase()} ${p}`);
  }
  const { ctx, page, errors } = await launchBrowser(o);
  track(ctx);
  await page.goto(`${swarm.base}/`);
  const link = await page.waitForSelector('#api-reference');
  const href = await link.evaluate((a) => a.href);
  assert(href === `${swarm.base}/reference/`, `the UI links to the reference page (${href})`);
  await page.goto(href);
  await page.waitForSelector('.opblock-summary');
  const shown = await waitFor('every documented operation on the page', async () => {
    const ops = await page.$$eval('.opblock-summary', (els) => els.map((e) =>
      `${e.querySelector('.opblock-summary-method')?.textContent.trim()} ${e.querySelector('.opblock-summary-path')?.getAttribute('data-path')}`));
    return ops.length >= documented.length ? ops : null;
  });
  log(`the reference page shows ${shown.length} operations`);
  const missing = documented.filter((d) => !shown.includes(d));
  const extra = shown.filter((s) => !documented.includes(s));
  assert(missing.length === 0 && extra.length === 0, `operations on the page differ: missing ${missing.join(', ')}; extra ${extra.join(', ')}`);
  const title = await page.textContent('.info .title');
  assert(title.includes(doc.info.title), `the page's title is the document's (${title})`);
  await screenshot(o, page, '00_api_reference');
  assert(errors.length === 0, `page errors: ${errors.join('; ')}`);
});
