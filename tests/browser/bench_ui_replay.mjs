// Benchmark (not a test; docs/ui.md "200 agents", docs/benchmarks.md "Web UI"): the browser
// UI drawing a recorded 200-agent mission. Two phases in one invocation:
//   (a) record: a real swarm_server (loopback, free port, data dir) and --hosts real
//       swarm_agent processes hosting the mission's agents between them (`--ids A-B`,
//       docs/agents.md "Agent hosts") on the run's own DDS domain (default 165), under
//       normal scheduling, fly --mission (default missions/grid_200.json: 200 quadrotors in
//       a grid preset) to its end through the real server; then the agents are stopped.
//   (b) replay: Debian's headless Chromium (playwright-core, SwiftShader WebGL) opens the
//       finished mission in History, loads its flight log (GET /missions/{id}/telemetry,
//       the replay of a finished mission) into the player and plays it at --speed; over
//       --window-s of play it records every requestAnimationFrame delta (the frame time),
//       the scene's drawn frames, long tasks and the main thread's busy share (CDP).
// Prints a markdown table; --out FILE.json for the raw numbers. Targets (issue 15): frame
// time median <= 33 ms and p95 <= 50 ms at 200 agents.
//
//   node tests/browser/bench_ui_replay.mjs --server build/mission_server/swarm_server \
//     --agent build/agent/swarm_agent --web-dir web/dist --web-src web --source . \
//     [--mission missions/grid_200.json] [--hosts 4] [--domain 165] [--window-s 20] \
//     [--speed 1] [--data-dir DIR]   # keep the server's data there; a finished mission in it
//                                    # is replayed without recording again
//     [--out FILE.json] [--artifacts DIR]
//     [--profile yes]               # also a CPU profile of the page over the window: the top
//                                   # functions by self time are printed
//
// Every process it starts (agent hosts, server, Chromium) is stopped by its PID/process
// group on every exit path (end, error, SIGINT/SIGTERM, a reaper if this is SIGKILLed).
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { api, atStop, launchBrowser, log, reapOnDeath, sleep, startProcess, startServer, stopAll, stopProcesses, tempDir, waitFor } from './harness.mjs';

function parseBenchArgs(argv = process.argv.slice(2)) {
  const o = { profile: '', mission: '', hosts: '4', domain: '165', 'window-s': '20', speed: '1', 'data-dir': '', out: '', artifacts: '', 'timeout-s': '900' };
  for (let i = 0; i < argv.length; ++i) {
    const m = /^--([a-z-]+)$/.exec(argv[i]);
    if (!m || !(m[1] in o || ['server', 'agent', 'web-dir', 'web-src', 'source'].includes(m[1]))) throw new Error(`unexpected argument ${argv[i]}`);
    o[m[1]] = argv[++i];
  }
  for (const k of ['server', 'agent', 'web-dir', 'web-src', 'source']) if (!o[k]) throw new Error(`missing --${k}`);
  if (!o.mission) o.mission = path.join(o.source, 'missions', 'grid_200.json');
  for (const k of ['hosts', 'domain', 'window-s', 'speed', 'timeout-s']) o[k] = Number(o[k]);
  if (!(Number.isInteger(o.hosts) && o.hosts >= 1 && o.hosts <= 50)) throw new Error('--hosts: 1..50');
  if (!(o['window-s'] >= 5)) throw new Error('--window-s: at least 5');
  if (!([0.25, 0.5, 1, 2, 5, 10].includes(o.speed))) throw new Error('--speed: one of the player\'s 0.25, 0.5, 1, 2, 5, 10');
  return o;
}

const sorted = (a) => [...a].sort((x, y) => x - y);
function quantile(a, q) {
  if (!a.length) return NaN;
  const s = sorted(a);
  const i = (s.length - 1) * q;
  const lo = Math.floor(i), hi = Math.ceil(i);
  return s[lo] + (s[hi] - s[lo]) * (i - lo);
}

/** The mission's agent ids (leader first), from the document or the server's record. */
function missionIds(rec) {
  const ids = rec.agent_ids ?? rec.mission_record?.agent_ids;
  if (Array.isArray(ids) && ids.length) return ids;
  throw new Error(`the mission record has no agent_ids: ${JSON.stringify(rec).slice(0, 300)}`);
}

/** Splits ids into n contiguous groups as `--ids` lists ("a-b"). */
function hostLists(ids, n) {
  const s = sorted(ids);
  const per = Math.ceil(s.length / n);
  const out = [];
  for (let i = 0; i < s.length; i += per) {
    const g = s.slice(i, i + per);
    const contiguous = g.every((v, k) => k === 0 || v === g[k - 1] + 1);
    out.push(contiguous ? `${g[0]}-${g.at(-1)}` : g.join(','));
  }
  return out;
}

function startBenchServer(o, dataDir, logDir) {
  return startServer(o, { dataDir, logDir, serverArgs: ['--log-level', 'warn', '--start-delay-s', '25'] });
}

const FINAL = ['completed', 'aborted', 'failed', 'interrupted'];

/** Phase (a): flies the mission with agent hosts; returns the finished mission's id. */
async function record(o, base, logDir) {
  const doc = JSON.parse(fs.readFileSync(o.mission, 'utf8'));
  delete doc.$schema;
  // The ids: submitting without agents answers 409 naming the missing ones; cheaper to expand
  // here the same way the server does for the two forms the presets use.
  const f = doc.formation ?? {};
  const leader = doc.leader?.id ?? 0;
  let ids = [leader];
  if (Array.isArray(f.slots)) ids.push(...f.slots.map((s) => s.id));
  else if (Array.isArray(f.ids)) ids.push(...f.ids);
  else if (typeof f.count === 'number') for (let k = 1; k <= f.count; ++k) ids.push(leader + k);
  ids = [...new Set(ids)];
  const lists = hostLists(ids, o.hosts);
  const hosts = lists.map((l, k) => startProcess(`host${k}`, o.agent,
    ['--ids', l, '--domain', String(o.domain), '--log-level', 'warn', '--rt-priority', '0', '--announce-period-s', '1'],
    logDir, {}, { reaper: false }));
  reapOnDeath(hosts);
  try {
    await waitFor(`${ids.length} agents in /api/v1/agents`, async () => {
      const dead = hosts.find((a) => a.exited);
      if (dead) throw new Error(`${dead.name} exited (${dead.code}); see ${dead.logFile}`);
      const list = (await api(base, '/agents')).body;
      const arr = Array.isArray(list) ? list : (list?.agents ?? list?.items ?? []);
      const up = new Set(arr.filter((a) => a.status !== 'lost').map((a) => a.id));
      return ids.every((id) => up.has(id));
    }, { timeout: 180000, interval: 1000 });
    log(`${ids.length} agents ready in ${hosts.length} hosts (${lists.join(' ')})`);
    const sub = await api(base, '/missions', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(doc) });
    if (![200, 201, 202].includes(sub.status)) throw new Error(`submit: ${sub.status} ${JSON.stringify(sub.body)}`);
    const mid = sub.body.id ?? sub.body.mission_record?.id;
    log(`mission ${mid} submitted (${doc.duration_s} s); recording`);
    const rec = await waitFor(`mission ${mid} to finish`, async () => {
      const r = (await api(base, `/missions/${mid}`)).body;
      return FINAL.includes(r.status) ? r : null;
    }, { timeout: (doc.duration_s + 120) * 1000, interval: 2000 });
    log(`mission ${mid}: ${rec.status}`);
    if (rec.status !== 'completed') throw new Error(`mission ${mid} ended ${rec.status}: ${rec.reason ?? ''}`);
    return mid;
  } finally {
    await stopProcesses(hosts, [], 8000);
  }
}

const INIT = `(() => {
  window.__longtasks = [];
  try {
    new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__longtasks.push([e.startTime, e.duration]); })
      .observe({ type: 'longtask', buffered: true });
  } catch (e) { window.__longtasks = null; }
  window.__raf = { on: false, t: [] };
  const tick = (now) => { if (window.__raf.on) window.__raf.t.push(now); requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
})();`;

/** Phase (b): the replay in the browser; returns the measurement. */
async function replay(o, base, mid, artifacts) {
  const b = await launchBrowser({ ...o, artifacts });
  const page = b.page;
  await page.addInitScript(INIT);
  const cdp = await b.ctx.newCDPSession(page);
  await cdp.send('Performance.enable');
  page.setDefaultTimeout(120000);
  await page.goto(`${base}/#history`, { timeout: 120000 });
  const row = `#history-body tr[data-mission="${mid}"]`;
  await page.waitForSelector(row);
  await page.click(row);
  await page.waitForSelector('#replay-open:not([disabled])');
  const t0 = Date.now();
  await page.click('#replay-open');
  await waitFor('the flight log loaded into the player', async () => (await page.getAttribute('.player', 'data-loaded')) === 'true', { timeout: 300000, interval: 500 });
  const loadS = (Date.now() - t0) / 1000;
  const frames = Number(await page.getAttribute('.player', 'data-frames'));
  log(`flight log loaded: ${frames} frames in ${loadS.toFixed(1)} s`);
  await page.selectOption('#replay-speed', String(o.speed));
  await page.locator('#replay-scene').scrollIntoViewIfNeeded();
  await page.click('#replay-play');
  await sleep(1000); // past the first frames (shader compilation)
  const perf = async () => Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
  const p0 = await perf();
  const s0 = await page.evaluate(() => ({ now: performance.now(), t: Number(document.querySelector('.player').dataset.t), ...window.swarmUi.replayCounters() }));
  if (o.profile) {
    await cdp.send('Profiler.enable');
    await cdp.send('Profiler.start');
  }
  await page.evaluate(() => { window.__raf.on = true; });
  await sleep(o['window-s'] * 1000);
  await page.evaluate(() => { window.__raf.on = false; });
  if (o.profile) printProfile((await cdp.send('Profiler.stop')).profile);
  const s1 = await page.evaluate(() => ({ now: performance.now(), t: Number(document.querySelector('.player').dataset.t), ...window.swarmUi.replayCounters() }));
  const p1 = await perf();
  const ts = await page.evaluate(() => window.__raf.t);
  const longtasks = ((await page.evaluate(() => window.__longtasks)) ?? []).filter(([t]) => t >= s0.now && t < s1.now);
  const scene = await page.evaluate(() => window.swarmUi.replayScene());
  await page.screenshot({ path: path.join(artifacts, 'replay.png') });
  const dts = [];
  for (let i = 1; i < ts.length; ++i) dts.push(ts[i] - ts[i - 1]);
  // The frame time is measured by INIT's own requestAnimationFrame loop (every rAF delta,
  // whether the scene drew in that frame or not): how soon the page gets its next frame. The
  // scene draws on demand, at most every 33 ms (80 ms for a crowd on software WebGL,
  // scene.ts): scene_fps and scene_interval_ms are the drawn frames.
  const renders = s1.renders - s0.renders;
  const spanS = (s1.now - s0.now) / 1000;
  const r = {
    mission: mid,
    frames_in_log: frames,
    log_load_s: loadS,
    agents_drawn: scene.agents.filter((a) => a.p[2] > -100).length,
    draw_calls: s1.drawCalls,
    speed: o.speed,
    window_s: spanS,
    mission_time_played_s: s1.t - s0.t,
    raf_frames: dts.length,
    frame_ms_median: quantile(dts, 0.5),
    frame_ms_p95: quantile(dts, 0.95),
    frame_ms_p99: quantile(dts, 0.99),
    frame_ms_max: Math.max(...dts),
    scene_fps: renders / spanS,
    scene_interval_ms: renders ? (1000 * spanS) / renders : NaN,
    render_ms_per_frame: renders ? (s1.renderMs - s0.renderMs) / renders : NaN,
    plot_ms_per_s: (s1.plotMs - s0.plotMs) / spanS,
    longtasks: longtasks.length,
    longtask_total_ms: longtasks.reduce((a, [, d]) => a + d, 0),
    longtask_max_ms: Math.max(0, ...longtasks.map(([, d]) => d)),
    main_thread_busy_pct: (100 * (p1.TaskDuration - p0.TaskDuration)) / (p1.Timestamp - p0.Timestamp),
    script_pct: (100 * (p1.ScriptDuration - p0.ScriptDuration)) / (p1.Timestamp - p0.Timestamp),
    page_errors: b.errors,
  };
  return r;
}

/** The top functions of a CDP CPU profile by self time. */
function printProfile(p) {
  const dt = new Map();
  for (let i = 0; i < p.samples.length; ++i) dt.set(p.samples[i], (dt.get(p.samples[i]) ?? 0) + (p.timeDeltas[i] ?? 0) / 1000);
  const self = new Map();
  for (const n of p.nodes) {
    const f = n.callFrame;
    const k = `${f.functionName || '(anon)'} ${path.basename(f.url || '')}:${f.lineNumber}`;
    self.set(k, (self.get(k) ?? 0) + (dt.get(n.id) ?? 0));
  }
  const top = [...self].sort((a, b) => b[1] - a[1]).slice(0, 25);
  log('CPU profile, self time [ms]:');
  for (const [k, v] of top) console.log(`  ${v.toFixed(0).padStart(7)}  ${k}`);
}

const f1 = (x) => (Number.isFinite(x) ? x.toFixed(1) : '–');
const f0 = (x) => (Number.isFinite(x) ? x.toFixed(0) : '–');

function table(r, agents) {
  return [
    '| agents drawn | frame time median / p95 / p99 / max [ms] | scene frames/s (render ms/frame) | draw calls | plots [ms/s] | long tasks: count, total, longest | main thread busy | mission time played / wall |',
    '|---|---|---|---|---|---|---|---|',
    `| ${r.agents_drawn} of ${agents} | ${f1(r.frame_ms_median)} / ${f1(r.frame_ms_p95)} / ${f1(r.frame_ms_p99)} / ${f0(r.frame_ms_max)} | ` +
      `${f1(r.scene_fps)} (${f1(r.render_ms_per_frame)}) | ${r.draw_calls} | ${f0(r.plot_ms_per_s)} | ${r.longtasks}, ${f0(r.longtask_total_ms)} ms, ${f0(r.longtask_max_ms)} ms | ` +
      `${f0(r.main_thread_busy_pct)} % | ${f1(r.mission_time_played_s)} s / ${f1(r.window_s)} s |`,
  ].join('\n');
}

async function main() {
  const o = parseBenchArgs();
  const artifacts = o.artifacts ? path.resolve(o.artifacts) : tempDir('swarm-bench-replay-');
  const logDir = path.join(artifacts, 'logs');
  fs.mkdirSync(logDir, { recursive: true });
  const dataDir = o['data-dir'] ? path.resolve(o['data-dir']) : tempDir('swarm-bench-replay-data-');
  fs.mkdirSync(dataDir, { recursive: true });
  let timer;
  const deadline = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new Error(`the benchmark took longer than ${o['timeout-s']} s`)), o['timeout-s'] * 1000);
  });
  const info = { date: new Date().toISOString(), host: { cpus: os.cpus().length, model: os.cpus()[0]?.model }, loadavg_before: os.loadavg() };
  let ok = false;
  let result = null;
  const procs = [];
  atStop(() => stopProcesses(procs, [], 8000));
  try {
    await Promise.race([(async () => {
      const { server, base } = await startBenchServer(o, dataDir, logDir);
      procs.push(server);
      // A finished mission in a kept data dir (--data-dir) is replayed as it is.
      const done = (await api(base, '/missions?status=completed&limit=1')).body;
      const prior = o['data-dir'] ? (done?.items ?? done?.missions ?? (Array.isArray(done) ? done : []))[0] : null;
      const mid = prior ? prior.id : await record(o, base, logDir);
      if (prior) log(`replaying ${mid} recorded earlier in ${dataDir}`);
      const rec = (await api(base, `/missions/${mid}`)).body;
      const agents = missionIds(rec).length;
      info.loadavg_replay_start = os.loadavg();
      result = { agents, ...(await replay(o, base, mid, artifacts)) };
      info.loadavg_replay_end = os.loadavg();
    })(), deadline]);
    ok = true;
  } catch (e) {
    console.error(`bench_ui_replay: ${e.stack || e}`);
  } finally {
    clearTimeout(timer);
  }
  if (result) {
    console.log(`\n${table(result, result.agents)}\n`);
    console.log(`load average ${info.loadavg_replay_start.map((x) => x.toFixed(2)).join(' ')} -> ${info.loadavg_replay_end.map((x) => x.toFixed(2)).join(' ')}`);
    if (o.out) {
      fs.mkdirSync(path.dirname(path.resolve(o.out)), { recursive: true });
      fs.writeFileSync(o.out, JSON.stringify({ ...info, result }, null, 2) + '\n');
      log(`results in ${o.out}`);
    }
  }
  if (o.artifacts) log(`logs and screenshots in ${artifacts}`);
  await stopAll();
  process.exit(ok ? 0 : 1);
}

main();
