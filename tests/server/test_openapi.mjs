// The OpenAPI description (docs/openapi.json, served at GET /api/v1/openapi.json) against a
// real swarm_server on a free loopback port with a token and one real swarm_agent on the
// test's own DDS domain (tests/browser/harness.mjs starts and stops them):
//  1. the served document is docs/openapi.json with the mission schema inlined, and both
//     validate with @seriousme/openapi-schema-validator (OpenAPI 3.1);
//  2. the server's route table (GET /api/v1 "endpoints") and the documented operations are
//     the same list, in both directions;
//  3. every documented operation is requested, each at least once with a success and once
//     with a client error, flying two missions (one completed, one aborted), and every
//     response (status, media type, required headers, body; SSE events one by one) validates
//     against the schema the document gives it; with --retain-missions 1 the completed one is
//     pruned at the end, and its 410s are checked too.
// Command line: node test_openapi.mjs --server BIN --agent BIN --web-dir DIR --web-src DIR
//               --source DIR --artifacts DIR --domain N [--timeout-s S]
import fs from 'node:fs';
import path from 'node:path';
import { isDeepStrictEqual } from 'node:util';
import { pathToFileURL } from 'node:url';

import { assert, log, runTest, startSwarm, waitFor } from '../browser/harness.mjs';
import { OpenApiChecker, compareOperations, documentedOperations, pointer } from './openapi_check.mjs';

const TOKEN = 'openapi-test-token';
const AUTH = { Authorization: `Bearer ${TOKEN}` };

function hover(patch = {}, duration = 3) {
  return { version: 1, name: 'openapi-test', duration_s: duration, trajectory: { type: 'hover', center_m: [0, 0, 1] }, ...patch };
}

runTest('openapi', async (o) => {
  const docsDir = path.join(o.source, 'docs');
  const source = JSON.parse(fs.readFileSync(path.join(docsDir, 'openapi.json'), 'utf8'));
  const missionSchema = JSON.parse(fs.readFileSync(path.join(docsDir, 'mission.schema.json'), 'utf8'));
  const swarm = await startSwarm(o, {
    ids: [0, 1],
    token: TOKEN,
    serverArgs: ['--heartbeat-s', '0.5', '--max-body-bytes', '65536', '--agent-timeout-s', '3', '--start-delay-s', '1',
      '--retain-missions', '1'],
  });
  const base = swarm.base;

  // ---- 1. the document ----------------------------------------------------------------
  const served = await fetch(`${base}/api/v1/openapi.json`);
  assert(served.status === 200, `GET /api/v1/openapi.json: ${served.status}`);
  const servedText = await served.text();
  const doc = JSON.parse(servedText);
  assert(source.components.schemas.Mission.$ref === 'mission.schema.json',
    'docs/openapi.json refers to the mission schema as components/schemas/Mission: {"$ref": "mission.schema.json"}');
  const expected = structuredClone(source);
  expected.components.schemas.Mission = missionSchema;
  assert(isDeepStrictEqual(doc, expected),
    'the served document is docs/openapi.json with docs/mission.schema.json inlined (rebuild swarm_server after editing either)');

  const validatorUrl = pathToFileURL(path.join(o['web-src'], 'node_modules', '@seriousme', 'openapi-schema-validator', 'index.js'));
  const { Validator } = await import(validatorUrl.href);
  const v1 = new Validator();
  const r1 = await v1.validate(structuredClone(doc));
  assert(r1.valid, `the served document is not valid OpenAPI ${v1.version}: ${JSON.stringify(r1.errors)}`);
  assert(v1.version === '3.1', `the served document is OpenAPI ${v1.version}, expected 3.1`);
  const v2 = new Validator();
  await v2.addSpecRef(structuredClone(missionSchema), 'mission.schema.json');
  const r2 = await v2.validate(structuredClone(source));
  assert(r2.valid, `docs/openapi.json (with docs/mission.schema.json) is not valid OpenAPI: ${JSON.stringify(r2.errors)}`);
  log(`the document validates as OpenAPI ${v1.version}: ${documentedOperations(doc).length} operations`);

  // ---- 2. the route table against the documented operations ------------------------------
  const index = await (await fetch(`${base}/api/v1`)).json();
  const { undocumented, notRouted } = compareOperations(index.endpoints, documentedOperations(doc));
  assert(undocumented.length === 0, `routes missing from docs/openapi.json: ${undocumented.join(', ')}`);
  assert(notRouted.length === 0, `documented operations the server does not route: ${notRouted.join(', ')}`);
  log(`route table = documented operations (${index.endpoints.length})`);

  // ---- 3. real requests, every response checked ------------------------------------------
  const checker = new OpenApiChecker(doc, o['web-src']);
  const problems = [];
  const responses = [];
  /** One request; SSE streams are read for `sseMs` at most (or to their end). */
  async function call(method, url, { headers = {}, body, sseMs = 0, expect } = {}) {
    const ctl = new AbortController();
    const res = await fetch(`${base}${url}`, { method, headers, body, signal: ctl.signal });
    let text = '';
    if ((res.headers.get('content-type') ?? '').startsWith('text/event-stream')) {
      const reader = res.body.getReader();
      const dec = new TextDecoder();
      const end = Date.now() + sseMs;
      let timer;
      for (;;) {
        const left = end - Date.now();
        if (left <= 0) break;
        const next = await Promise.race([reader.read(), new Promise((r) => { timer = setTimeout(() => r(null), left); })]);
        clearTimeout(timer);
        if (next === null || next.done) break;
        text += dec.decode(next.value, { stream: true });
      }
      ctl.abort();
      text = text.slice(0, text.lastIndexOf('\n\n') + 2); // whole events only
    } else {
      text = await res.text();
    }
    const urlPath = url.split('?')[0];
    const p = checker.check(method, urlPath, res.status, res.headers, text);
    problems.push(...p);
    if (expect !== undefined && res.status !== expect) {
      problems.push(`${method} ${url}: expected ${expect}, got ${res.status}: ${text.slice(0, 300)}`);
    }
    // A documented path that the server does not route answers 404 with error.path "url".
    if (res.status === 404 || res.status === 405) {
      try {
        const e = JSON.parse(text).error;
        if (e.path === 'url') problems.push(`${method} ${url}: the server does not route it (${res.status} ${e.message})`);
      } catch {
        /* not JSON: the checker reported it */
      }
    }
    responses.push(`${method} ${url} -> ${res.status}${p.length ? ' (PROBLEMS)' : ''}`);
    return { status: res.status, text, headers: res.headers };
  }
  const json = (r) => JSON.parse(r.text);
  const post = (url, body, headers = AUTH, ct = 'application/json') =>
    call('POST', url, { headers: { ...headers, 'Content-Type': ct }, body });

  // The request body as documented: the valid mission validates, the bad one does not.
  const missionPtr = pointer(['paths', '/api/v1/missions', 'post', 'requestBody', 'content', 'application/json', 'schema']);
  assert(checker.validateAt(missionPtr, hover()).length === 0, `the test mission does not validate: ${checker.validateAt(missionPtr, hover())}`);
  assert(checker.validateAt(missionPtr, hover({ trajectory: { type: 'loop' } })).length > 0, 'a "loop" trajectory validates against the mission schema');

  for (const p of ['/api/v1', '/api/v1/health', '/api/v1/schema/mission', '/api/v1/openapi.json', '/api/v1/agents', '/metrics', '/api/v1/metrics']) {
    await call('GET', p, { expect: 200 });
    await call('GET', `${p}?unknown=1`, { expect: 400 });
  }
  // Submit: the errors first, then a mission that flies.
  await post('/api/v1/missions', JSON.stringify(hover()), {}).then((r) => assert(json(r).error.code === 'missing_token', 'no token: missing_token'));
  await post('/api/v1/missions', JSON.stringify(hover()), { Authorization: 'Bearer wrong' }).then((r) => assert(r.status === 401, 'wrong token: 401'));
  await post('/api/v1/missions', JSON.stringify(hover()), AUTH, 'text/plain').then((r) => assert(r.status === 415, 'text/plain: 415'));
  await post('/api/v1/missions', JSON.stringify(hover({ trajectory: { type: 'loop' } }))).then((r) => assert(r.status === 400, 'bad mission: 400'));
  await post('/api/v1/missions', '{"version": 1,').then((r) => assert(json(r).error.code === 'invalid_json', 'truncated JSON: invalid_json'));
  await post('/api/v1/missions', JSON.stringify(hover({ leader: { id: 7 } }))).then((r) => assert(r.status === 409, 'absent leader: 409'));
  await post('/api/v1/missions', JSON.stringify(hover({ name: 'x'.repeat(70000) }))).then((r) => assert(r.status === 413, 'big body: 413'));
  await post('/api/v1/missions?x=1', JSON.stringify(hover())).then((r) => assert(r.status === 400, 'unknown parameter: 400'));
  const a = json(await post('/api/v1/missions', JSON.stringify(hover()))).id;
  assert(/^m-\d+$/.test(a ?? ''), `the submitted mission has an id (${a})`);

  const missingId = 'm-999999';
  await call('GET', `/api/v1/missions/${missingId}`, { expect: 404 });
  await call('GET', `/api/v1/missions/${a}?x=1`, { expect: 400 });
  await call('GET', `/api/v1/missions/${missingId}/log`, { expect: 404 });
  await call('GET', `/api/v1/missions/${a}/log?format=xml`, { expect: 400 });
  await call('GET', `/api/v1/missions/${missingId}/telemetry`, { expect: 404 });
  await call('GET', `/api/v1/missions/${a}/telemetry?speed=-1`, { expect: 400 });
  await call('GET', `/api/v1/missions/${a}/telemetry`, { headers: { 'Last-Event-ID': 'abc' }, expect: 400 });
  const liveMission = await call('GET', `/api/v1/missions/${a}/telemetry`, { sseMs: 3000, expect: 200 }); // while it flies
  assert(/^event: status$/m.test(liveMission.text), 'the mission stream starts with its status');
  const live = await call('GET', '/api/v1/telemetry', { sseMs: 1500, expect: 200 });
  assert(/^event: telemetry$/m.test(live.text), 'the live stream has telemetry batches');
  await call('GET', '/api/v1/telemetry?last_event_id=x', { expect: 400 });
  await call('GET', '/api/v1/telemetry?speed=1', { expect: 400 });
  await call('GET', '/api/v1/missions?status=flying', { expect: 400 });
  await call('GET', '/api/v1/missions?limit=0', { expect: 400 });
  await call('GET', '/api/v1/missions?offset=-1', { expect: 400 });

  await waitFor(`mission ${a} to complete`, async () => {
    const r = await fetch(`${base}/api/v1/missions/${a}`);
    const s = (await r.json()).status;
    if (['failed', 'aborted', 'interrupted'].includes(s)) throw new Error(`mission ${a} ended ${s}`);
    return s === 'completed';
  }, { timeout: 60000, interval: 250 });
  await call('GET', `/api/v1/missions/${a}`, { expect: 200 });
  await call('GET', '/api/v1/missions', { expect: 200 });
  await call('GET', '/api/v1/missions?status=completed&limit=1&offset=0', { expect: 200 });
  await call('GET', `/api/v1/missions/${a}/log`, { expect: 200 });
  await call('GET', `/api/v1/missions/${a}/log?format=csv`, { expect: 200 });
  await call('GET', `/api/v1/missions/${a}/log?format=mcap`, { expect: 200 });
  const replay = await call('GET', `/api/v1/missions/${a}/telemetry?speed=0`, { sseMs: 30000, expect: 200 });
  assert(/event: end\ndata: \{[^\n]*"replay_finished"/.test(replay.text), 'the replay ends with event: end (replay_finished)');
  assert(/event: telemetry/.test(replay.text), 'the replay has telemetry batches');

  // A formation change in flight (a mission with a follower): the errors, then one accepted.
  const slots = (x, y) => ({ slots: [{ id: 1, offset_m: [x, y] }] });
  const c = json(await post('/api/v1/missions', JSON.stringify(hover({ formation: slots(-2, 0) }, 12)))).id;
  await post(`/api/v1/missions/${c}/formation`, JSON.stringify({ formation: slots(0, 2) })).then((r) => assert(r.status === 409, `formation change before it runs: 409, got ${r.status}`));
  await waitFor(`mission ${c} to run`, async () => {
    const r = await (await fetch(`${base}/api/v1/missions/${c}`)).json();
    return r.status === 'running' && r.mission_time_s > 0.5;
  }, { timeout: 30000, interval: 100 });
  await post(`/api/v1/missions/${missingId}/formation`, JSON.stringify({ formation: slots(0, 2) })).then((r) => assert(r.status === 404, 'formation change of an unknown id: 404'));
  await post(`/api/v1/missions/${c}/formation`, JSON.stringify({ formation: slots(0, 2) }), {}).then((r) => assert(r.status === 401, 'formation change without token: 401'));
  await post(`/api/v1/missions/${c}/formation`, JSON.stringify({ formation: slots(0, 2), speed: 1 })).then((r) => assert(r.status === 422 && json(r).error.path === '/speed', `formation change with an unknown key: 422 at /speed, got ${r.status}`));
  await post(`/api/v1/missions/${c}/formation`, JSON.stringify({ formation: slots(0, 2), at_s: 0.1 })).then((r) => assert(json(r).error.code === 'too_late', 'formation change in the past: too_late'));
  const change = await post(`/api/v1/missions/${c}/formation`, JSON.stringify({ formation: slots(0, 2), transition_s: 4 }));
  assert(change.status === 202 && json(change).revision === 1, `formation change: 202 revision 1, got ${change.status}: ${change.text.slice(0, 300)}`);
  await call('GET', `/api/v1/missions/${c}`, { expect: 200 }).then((r) => assert(json(r).revision === 1, 'GET shows revision 1'));

  // Abort: a mission that waits (30 s) is aborted; again: 409; and the auth and id errors.
  const b = json(await post('/api/v1/missions', JSON.stringify(hover({}, 30)))).id;
  await post(`/api/v1/missions/${b}/abort`, undefined, {}).then((r) => assert(r.status === 401, 'abort without token: 401'));
  await post(`/api/v1/missions/${missingId}/abort`, undefined).then((r) => assert(r.status === 404, 'abort an unknown id: 404'));
  await post(`/api/v1/missions/${b}/abort?x=1`, undefined).then((r) => assert(r.status === 400, 'abort with a parameter: 400'));
  await post(`/api/v1/missions/${b}/abort`, undefined).then((r) => assert(r.status === 200, `abort: 200, got ${r.status}`));
  await post(`/api/v1/missions/${b}/abort`, undefined).then((r) => assert(json(r).error.code === 'not_abortable', 'abort twice: not_abortable'));

  // Retention (--retain-missions 1): with b finished too, a (the earliest finished) is pruned.
  await waitFor(`mission ${a} to be pruned`, async () => (await fetch(`${base}/api/v1/missions/${a}`)).status === 410,
    { timeout: 10000, interval: 100 });
  await call('GET', `/api/v1/missions/${a}`, { expect: 410 }).then((r) => assert(json(r).error.code === 'pruned', 'a pruned mission: pruned'));
  await call('GET', `/api/v1/missions/${a}/log`, { expect: 410 });
  await call('GET', `/api/v1/missions/${a}/telemetry`, { expect: 410 });
  await post(`/api/v1/missions/${a}/abort`, undefined).then((r) => assert(r.status === 410, `abort a pruned mission: 410, got ${r.status}`));
  await post(`/api/v1/missions/${a}/formation`, JSON.stringify({ formation: slots(0, 2) })).then((r) => assert(r.status === 410, `formation change of a pruned mission: 410, got ${r.status}`));

  fs.writeFileSync(path.join(o.artifacts, 'responses.txt'), responses.join('\n') + '\n');
  assert(problems.length === 0, `${problems.length} responses differ from the document:\n  ${problems.join('\n  ')}`);
  const noSuccess = checker.uncovered('2');
  const noError = checker.uncovered('4');
  assert(noSuccess.length === 0, `documented operations never answered with a success: ${noSuccess.join(', ')}`);
  assert(noError.length === 0, `documented operations never answered with a client error: ${noError.join(', ')}`);
  log(`${responses.length} responses as documented; every operation seen with a success and a client error`);
});
