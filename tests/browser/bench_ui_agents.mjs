// Benchmark (not a test; docs/ui.md "200 agents", docs/benchmarks.md "Web UI"): the browser
// UI's live view with N real agents at the default telemetry rate (25 Hz batches).
// Many agents (200, in agent hosts) are measured from a recorded mission by bench_ui_replay.mjs.
//
// For each N (default 10, then 50, side by side in one invocation so that the ratio is
// measured on the same machine at the same time): a real swarm_server (loopback, free port,
// temp data dir) and N real swarm_agent processes on the run's own DDS domain (152, 153, ...;
// the browser tests use 150 and 151), under normal scheduling (--rt-priority 0,
// --announce-period-s 1, as bench/dds_scale.cpp); an N-agent grid mission (paper mission 1's
// spiral, 1 leader + N-1 followers in rows of 7, 1 m apart: bench/dds_scale.cpp's layout);
// Debian's headless Chromium (playwright-core, SwiftShader WebGL) on the live view (#live,
// "newest running", follow swarm on). After --warmup-s of steady flight it measures for
// --window-s:
//   * scene frames drawn per second (window.__swarmStats renders) in 1 s windows: median, p10;
//   * main-thread long tasks (PerformanceObserver 'longtask'): count, total, longest; the main
//     thread's busy share (CDP Performance.getMetrics TaskDuration);
//   * telemetry batches received by the page vs sent by the server (SSE ids: gaps, order;
//     "sent" = the ids a second, reference SSE client in this process got in the window);
//   * lag of every received batch: handled in the page (Date.now()) minus its built_ns;
//   * JS heap after a forced GC at the start and the end of the window;
//   * CPU of the agents, the server and Chromium's processes, the machine's load average.
// Prints a markdown table (and the ratio N_max / N_min); --out FILE.json for the raw numbers.
//
//   node tests/browser/bench_ui_agents.mjs --server build/mission_server/swarm_server \
//     --agent build/agent/swarm_agent --web-dir web/dist --web-src web --source . \
//     [--agents 10,50] [--warmup-s 10] [--window-s 30] [--domain 152] [--out FILE.json] \
//     [--agent-rate-hz 100]    # the agents' state rate (the telemetry batches stay at 25 Hz) \
//     [--artifacts DIR]        # keep logs and screenshots there (default: a temp dir, removed)
// or: cmake --build build -t bench_ui_agents   (defaults; JSON in build/bench/ui_agents.json)
//
// Every process it starts (agents, server, Chromium) is stopped by its PID/process group on
// every exit path (end, error, SIGINT/SIGTERM, and a reaper if this process is SIGKILLed);
// temp dirs are removed.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { api, atStop, launchBrowser, log, reapOnDeath, sleep, startProcess, startSwarm, stopAll, stopProcesses, tempDir, waitFor } from './harness.mjs';

function parseBenchArgs(argv = process.argv.slice(2)) {
  const o = { agents: '10,50', 'warmup-s': '10', 'window-s': '30', domain: '152', out: '', artifacts: '', 'timeout-s': '900', 'agent-rate-hz': '100' };
  for (let i = 0; i < argv.length; ++i) {
    const m = /^--([a-z-]+)$/.exec(argv[i]);
    if (!m || !(m[1] in o || ['server', 'agent', 'web-dir', 'web-src', 'source'].includes(m[1]))) throw new Error(`unexpected argument ${argv[i]}`);
    o[m[1]] = argv[++i];
  }
  for (const k of ['server', 'agent', 'web-dir', 'web-src', 'source']) if (!o[k]) throw new Error(`missing --${k}`);
  o.agents = o.agents.split(',').map(Number);
  if (o.agents.some((n) => !Number.isInteger(n) || n < 2 || n > 100)) throw new Error('--agents: counts in 2..100');
  for (const k of ['warmup-s', 'window-s', 'domain', 'timeout-s', 'agent-rate-hz']) o[k] = Number(o[k]);
  if (!(o['window-s'] >= 5)) throw new Error('--window-s: at least 5');
  if (!(o['agent-rate-hz'] >= 10 && o['agent-rate-hz'] <= 1000)) throw new Error('--agent-rate-hz: 10..1000');
  return o;
}

// ---- the mission: bench/dds_scale.cpp's GridMission --------------------------------------

function gridMission(source, n, durationS) {
  const j = JSON.parse(fs.readFileSync(path.join(source, 'missions', 'paper_mission1.json'), 'utf8'));
  delete j.$schema;
  j.name = `ui-bench-${n}`;
  j.description = `bench_ui_agents: paper mission 1's spiral, 1 leader + ${n - 1} followers in rows of 7, 1 m apart`;
  j.duration_s = durationS;
  j.steady_from_s = durationS / 2;
  const slots = [];
  for (let i = 0; i < n - 1; ++i) {
    const row = Math.floor(i / 7), col = i % 7;
    slots.push({ id: i + 1, offset_m: [-1.0 * (row + 1), 1.0 * (col - 3)] });
  }
  j.formation = { law: 'ismc', slots };
  return j;
}

// ---- statistics and /proc ------------------------------------------------------------------

const sorted = (a) => [...a].sort((x, y) => x - y);
function quantile(a, q) {
  if (!a.length) return NaN;
  const s = sorted(a);
  const i = (s.length - 1) * q;
  const lo = Math.floor(i), hi = Math.ceil(i);
  return s[lo] + (s[hi] - s[lo]) * (i - lo);
}

const TICK = 100; // USER_HZ (clock ticks per second in /proc/<pid>/stat)
function procStat(pid) {
  try {
    const t = fs.readFileSync(`/proc/${pid}/stat`, 'utf8');
    const f = t.slice(t.lastIndexOf(')') + 2).split(' ');
    return { ppid: Number(f[1]), cpu: (Number(f[11]) + Number(f[12])) / TICK, comm: t.slice(t.indexOf('(') + 1, t.lastIndexOf(')')) };
  } catch {
    return null;
  }
}

/** Chromium's processes: descendants of this process other than the ones we started ourselves. */
function chromiumProcs(ownPids) {
  const kids = new Map();
  for (const d of fs.readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    const s = procStat(d);
    if (!s) continue;
    if (!kids.has(s.ppid)) kids.set(s.ppid, []);
    kids.get(s.ppid).push(Number(d));
  }
  const out = [];
  const stack = [...(kids.get(process.pid) ?? [])].filter((p) => !ownPids.has(p));
  while (stack.length) {
    const p = stack.pop();
    const s = procStat(p);
    if (!s || s.comm === 'sh' || s.comm === 'sleep') continue;
    let cmd = '';
    try {
      cmd = fs.readFileSync(`/proc/${p}/cmdline`, 'utf8');
    } catch {
      continue;
    }
    const type = /--type=renderer/.test(cmd) ? 'renderer' : /--type=gpu-process/.test(cmd) ? 'gpu' : 'browser+other';
    out.push({ pid: p, type });
    stack.push(...(kids.get(p) ?? []));
  }
  return out;
}

function cpuOf(pids) {
  let s = 0;
  for (const p of pids) s += procStat(p)?.cpu ?? 0;
  return s;
}

function machineCpu() {
  const f = fs.readFileSync('/proc/stat', 'utf8').split('\n')[0].trim().split(/\s+/).slice(1).map(Number);
  const idle = f[3] + (f[4] || 0);
  const total = f.reduce((a, b) => a + b, 0);
  return { idle, total };
}

function metric(text, name) {
  const m = new RegExp(`^${name}(?:\\{[^}]*\\})? ([0-9.e+-]+)$`, 'm').exec(text);
  return m ? Number(m[1]) : NaN;
}

// ---- a reference SSE client: what the server sent ------------------------------------------

function referenceClient(url) {
  const st = { ids: [], lags: [], closed: false };
  const ctrl = new AbortController();
  (async () => {
    try {
      const res = await fetch(url, { headers: { Accept: 'text/event-stream' }, signal: ctrl.signal });
      const dec = new TextDecoder();
      let buf = '';
      for await (const chunk of res.body) {
        buf += dec.decode(chunk, { stream: true });
        let k;
        while ((k = buf.indexOf('\n\n')) >= 0) {
          const ev = buf.slice(0, k);
          buf = buf.slice(k + 2);
          if (!ev.startsWith('id: ')) continue;
          const id = Number(ev.slice(4, ev.indexOf('\n')));
          const m = /"built_ns":(\d+)/.exec(ev.slice(0, 400));
          st.ids.push([Date.now(), id]);
          if (m) st.lags.push([Date.now(), Date.now() - Number(m[1]) / 1e6]);
        }
      }
    } catch {
      /* closed */
    }
    st.closed = true;
  })();
  st.close = () => ctrl.abort();
  return st;
}

// ---- one run -------------------------------------------------------------------------------

const INIT = `(() => {
  window.__longtasks = [];
  try {
    new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__longtasks.push([e.startTime, e.duration]); })
      .observe({ type: 'longtask', buffered: true });
  } catch (e) { window.__longtasks = null; }
})();`;

async function runOne(o, n, domain, artifacts) {
  const runDir = path.join(artifacts, `agents-${n}`);
  const logDir = path.join(runDir, 'logs');
  fs.mkdirSync(logDir, { recursive: true });
  const ids = Array.from({ length: n }, (_, i) => i);
  const startDelay = 3 + n / 10; // as bench/dds_scale.cpp's --start-in
  const duration = Math.ceil(o['warmup-s'] + o['window-s'] + 20);
  const procs = [];
  const dirs = [];
  let ctx = null;
  let browserPid = 0;
  let ref = null;
  const cleanup = async () => {
    ref?.close();
    if (ctx) await Promise.race([ctx.close().catch(() => {}), sleep(10000)]);
    ctx = null;
    if (browserPid && procStat(browserPid)?.comm === 'chromium') {
      // playwright started Chromium in its own process group; make sure it is gone.
      try {
        process.kill(-browserPid, 'SIGKILL');
      } catch {
        /* gone */
      }
    }
    browserPid = 0;
    await stopProcesses(procs, dirs, 8000);
  };
  atStop(cleanup);
  try {
    log(`== ${n} agents on DDS domain ${domain} ==`);
    // The server first, then the browser with the UI loaded, then the agents: a user who has
    // the UI open when the swarm starts (and, with 50 agents saturating the 2-core machine,
    // the only way the first page load finishes in reasonable time).
    const swarm = await startSwarm({ ...o, domain, artifacts: runDir }, {
      ids: [],
      serverArgs: ['--start-delay-s', String(startDelay), '--log-level', 'warn'],
      logDir,
    });
    procs.push(swarm.server);
    dirs.push(swarm.dataDir);

    const before = new Set(fs.readdirSync('/proc').filter((d) => /^\d+$/.test(d)).map(Number));
    const b = await launchBrowser(o);
    ctx = b.ctx;
    dirs.push(b.profile);
    const page = b.page;
    const own = new Set(procs.map((p) => p.child.pid));
    const ownPids = () => new Set(procs.map((p) => p.child.pid));
    browserPid = chromiumProcs(own).map((p) => p.pid).find((p) => !before.has(p) && procStat(p)?.ppid === process.pid) ?? 0;
    log(`chromium pid ${browserPid || '?'}`);
    await page.addInitScript(INIT);
    const cdp = await ctx.newCDPSession(page);
    await cdp.send('Performance.enable');

    // Generous timeouts: on the shared machine the first load alone can take tens of seconds.
    page.setDefaultTimeout(120000);
    await page.goto(`${swarm.base}/#live`, { timeout: 120000 });
    await waitFor('the health badge', async () => (await page.textContent('#health')) === 'server ok', { timeout: 60000 });
    const agents = ids.map((id) => startProcess(`agent${id}`, o.agent,
      ['--id', String(id), '--domain', String(domain), '--log-level', 'warn', '--rt-priority', '0', '--announce-period-s', '1',
        '--rate-hz', String(o['agent-rate-hz'])],
      logDir, {}, { reaper: false }));
    reapOnDeath(agents);
    procs.push(...agents);
    swarm.agents = agents;
    await waitFor(`${n} agents in /api/v1/agents`, async () => {
      const dead = agents.find((a) => a.exited);
      if (dead) throw new Error(`${dead.name} exited (${dead.code}); see ${dead.logFile}`);
      const list = (await api(swarm.base, '/agents')).body;
      const arr = Array.isArray(list) ? list : (list?.agents ?? list?.items ?? []);
      return ids.every((id) => arr.some((a) => a.id === id && a.status !== 'lost'));
    }, { timeout: 180000, interval: 1000 });
    log(`${n} agents ready`);
    const sub = await api(swarm.base, '/missions', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify(gridMission(o.source, n, duration)),
    });
    if (sub.status !== 201 && sub.status !== 200 && sub.status !== 202) throw new Error(`submit: ${sub.status} ${JSON.stringify(sub.body)}`);
    const mid = sub.body.id ?? sub.body.mission_record?.id;
    log(`mission ${mid}: ${n} agents, ${duration} s, start in ${startDelay} s`);
    ref = referenceClient(`${swarm.base}/api/v1/missions/${mid}/telemetry`);
    // The live view attaches to the newest running mission by itself ("Watch: newest running").
    try {
      await waitFor('the live view on the mission, batches arriving', async () => {
        const s = await page.evaluate(() => window.__swarmStats.snapshot());
        return s.mission === mid && s.batches > 5;
      }, { timeout: 180000 + startDelay * 1000, interval: 1000 });
    } catch (e) {
      const m = (await api(swarm.base, `/missions/${mid}`).catch(() => ({ body: {} }))).body;
      const s = await page.evaluate(() => window.__swarmStats.snapshot()).catch((x) => x.message);
      log(`not attached: mission status ${m.status ?? m.mission_record?.status}, reference client got ${ref.ids.length} batches, page ${JSON.stringify(s)}`);
      throw e;
    }
    const stat = () => page.evaluate(() => ({ now: performance.now(), wall: Date.now(), ...window.__swarmStats.snapshot() }));
    log(`flying; warm-up ${o['warmup-s']} s`);
    await sleep(o['warmup-s'] * 1000);

    // ---- the window ----
    const heap = async () => {
      await cdp.send('HeapProfiler.collectGarbage');
      return (await cdp.send('Runtime.getHeapUsage')).usedSize;
    };
    const perf = async () => Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
    const heap0 = await heap();
    const chrome = chromiumProcs(ownPids());
    const agentPids = swarm.agents.map((a) => a.child.pid);
    const cpu0 = { agents: cpuOf(agentPids), server: cpuOf([swarm.server.child.pid]), m: machineCpu() };
    for (const c of chrome) cpu0[c.pid] = procStat(c.pid)?.cpu ?? 0;
    const metrics0 = (await (await fetch(`${swarm.base}/metrics`)).text());
    const load0 = os.loadavg();
    const p0 = await perf();
    const s0 = await stat();
    const refIdx0 = ref.ids.length;
    const refLast0 = ref.ids.at(-1)?.[1] ?? 0;
    const samples = [s0];
    const t0 = Date.now();
    for (let k = 1; k <= o['window-s']; ++k) {
      await sleep(Math.max(0, t0 + k * 1000 - Date.now()));
      samples.push(await stat());
    }
    const s1 = samples.at(-1);
    const refLast1 = ref.ids.at(-1)?.[1] ?? 0;
    const refLags = ref.lags.slice(refIdx0).map((x) => x[1]);
    const p1 = await perf();
    const load1 = os.loadavg();
    const cpuWall = (Date.now() - t0) / 1000;
    const cpu1 = { agents: cpuOf(agentPids), server: cpuOf([swarm.server.child.pid]), m: machineCpu() };
    const chromeCpu = {};
    for (const c of chrome) chromeCpu[c.type] = (chromeCpu[c.type] ?? 0) + ((procStat(c.pid)?.cpu ?? cpu0[c.pid]) - cpu0[c.pid]);
    const metrics1 = (await (await fetch(`${swarm.base}/metrics`)).text());
    const longtasks = (await page.evaluate(() => window.__longtasks)) ?? null;
    const lags = await page.evaluate((from) => window.__swarmStats.lags(from), s0.lagCount);
    const heap1 = await heap();
    const mission = (await api(swarm.base, `/missions/${mid}`)).body;
    const status = mission.status ?? mission.mission_record?.status;

    // What is on screen at the end (outside the window: debug() reads every instance matrix).
    const scene = await page.evaluate(() => window.swarmUi.scene());
    const drawn = scene.agents.filter((a) => a.p[2] > -100).length;
    await page.screenshot({ path: path.join(runDir, 'live.png') });

    const fps = [];
    for (let i = 1; i < samples.length; ++i) {
      fps.push((samples[i].renders - samples[i - 1].renders) / ((samples[i].now - samples[i - 1].now) / 1000));
    }
    const spanMs = s1.now - s0.now;
    const lt = longtasks ? longtasks.filter(([t]) => t >= s0.now && t < s1.now) : null;
    const renders = s1.renders - s0.renders;
    const batches = s1.batches - s0.batches;
    const r = {
      agents: n,
      agent_rate_hz: o['agent-rate-hz'],
      mission: mid,
      status_after_window: status,
      agents_drawn: drawn,
      window_s: spanMs / 1000,
      fps_median: quantile(fps, 0.5),
      fps_p10: quantile(fps, 0.1),
      fps_min: Math.min(...fps),
      fps_windows: fps,
      render_ms_per_frame: renders ? (s1.renderMs - s0.renderMs) / renders : NaN,
      handle_ms_per_batch: batches ? (s1.handleMs - s0.handleMs) / batches : NaN,
      plot_ms_per_s: (s1.plotMs - s0.plotMs) / (spanMs / 1000),
      longtasks: lt ? lt.length : null,
      longtask_total_ms: lt ? lt.reduce((a, [, d]) => a + d, 0) : null,
      longtask_max_ms: lt ? Math.max(0, ...lt.map(([, d]) => d)) : null,
      main_thread_busy_pct: (100 * (p1.TaskDuration - p0.TaskDuration)) / (p1.Timestamp - p0.Timestamp),
      script_pct: (100 * (p1.ScriptDuration - p0.ScriptDuration)) / (p1.Timestamp - p0.Timestamp),
      batches_received: batches,
      batches_sent: refLast1 - refLast0,
      batches_missed: s1.missed - s0.missed,
      batches_out_of_order: s1.outOfOrder - s0.outOfOrder,
      batches_no_id: s1.noId - s0.noId,
      // received = sent + behind_at_start - behind_at_end when nothing was missed.
      behind_at_start: refLast0 - s0.lastId,
      behind_at_end: refLast1 - s1.lastId,
      lag_ms_p50: quantile(lags, 0.5),
      lag_ms_p95: quantile(lags, 0.95),
      lag_ms_max: Math.max(...lags),
      // Sampled every second: how old the newest batch the page had handled was.
      staleness_ms_p50: quantile(samples.map((x) => x.wall - x.lastBuiltMs), 0.5),
      staleness_ms_max: Math.max(...samples.map((x) => x.wall - x.lastBuiltMs)),
      ref_lag_ms_p50: quantile(refLags, 0.5),
      ref_lag_ms_p95: quantile(refLags, 0.95),
      heap_mb_start: heap0 / 2 ** 20,
      heap_mb_end: heap1 / 2 ** 20,
      heap_growth_mb: (heap1 - heap0) / 2 ** 20,
      cpu_pct: {
        agents: (100 * (cpu1.agents - cpu0.agents)) / cpuWall,
        server: (100 * (cpu1.server - cpu0.server)) / cpuWall,
        ...Object.fromEntries(Object.entries(chromeCpu).map(([k, v]) => [`chromium_${k}`, (100 * v) / cpuWall])),
        machine_busy: (100 * os.cpus().length * (1 - (cpu1.m.idle - cpu0.m.idle) / (cpu1.m.total - cpu0.m.total))),
      },
      server_sample_gaps: metric(metrics1, 'swarm_sample_gaps_total') - metric(metrics0, 'swarm_sample_gaps_total'),
      sse_dropped_clients: metric(metrics1, 'swarm_sse_dropped_clients_total') - metric(metrics0, 'swarm_sse_dropped_clients_total'),
      loadavg_start: load0,
      loadavg_end: load1,
      page_errors: b.errors,
    };
    log(`${n} agents: fps ${r.fps_median.toFixed(1)} (p10 ${r.fps_p10.toFixed(1)}), batches ${batches}/${r.batches_sent}, ` +
      `lag p50 ${r.lag_ms_p50.toFixed(0)} ms, heap +${r.heap_growth_mb.toFixed(2)} MB, load ${load1.map((x) => x.toFixed(2)).join(' ')}`);
    await api(swarm.base, `/missions/${mid}/abort`, { method: 'POST' }).catch(() => {});
    return r;
  } catch (e) {
    for (const p of procs) {
      if (p.exited) log(`${p.name} exited early (${p.code}); log ${p.logFile}`);
    }
    throw e;
  } finally {
    await cleanup();
  }
}

// ---- the table -----------------------------------------------------------------------------

const f1 = (x) => (Number.isFinite(x) ? x.toFixed(1) : '–');
const f0 = (x) => (Number.isFinite(x) ? x.toFixed(0) : '–');
const f2 = (x) => (Number.isFinite(x) ? x.toFixed(2) : '–');

function table(rs) {
  const L = [];
  L.push('| agents | scene fps median / p10 / min | long tasks: count, total, longest | main thread busy | batches received / sent (missed, out of order; behind at start → end) | batch lag p50 / p95 / max (reference client p50) | JS heap after GC: start → end | load avg 1 min (start → end) |');
  L.push('|---|---|---|---|---|---|---|---|');
  for (const r of rs) {
    L.push(`| ${r.agents}${r.status_after_window === 'running' ? '' : ` (mission ${r.status_after_window})`} | ${f1(r.fps_median)} / ${f1(r.fps_p10)} / ${f1(r.fps_min)} | ` +
      `${r.longtasks ?? '–'}, ${f0(r.longtask_total_ms)} ms, ${f0(r.longtask_max_ms)} ms | ${f0(r.main_thread_busy_pct)} % | ` +
      `${r.batches_received} / ${r.batches_sent} (${r.batches_missed}, ${r.batches_out_of_order}; ${r.behind_at_start} → ${r.behind_at_end}) | ` +
      `${f0(r.lag_ms_p50)} / ${f0(r.lag_ms_p95)} / ${f0(r.lag_ms_max)} ms (${f0(r.ref_lag_ms_p50)} ms) | ` +
      `${f1(r.heap_mb_start)} → ${f1(r.heap_mb_end)} MB (${r.heap_growth_mb >= 0 ? '+' : ''}${f2(r.heap_growth_mb)}) | ${f2(r.loadavg_start[0])} → ${f2(r.loadavg_end[0])} |`);
  }
  L.push('');
  L.push(`Agents' state rate ${rs.length ? rs[0].agent_rate_hz : '–'} Hz; telemetry batches at the server's default 25 Hz.`);
  L.push('');
  L.push('| agents | render [ms/frame] | batch handling [ms/batch] | plots [ms/s] | CPU [% of a core]: agents / server / Chromium renderer / GPU process / browser+other | machine busy [% of a core] | agents drawn |');
  L.push('|---|---|---|---|---|---|---|');
  for (const r of rs) {
    const c = r.cpu_pct;
    L.push(`| ${r.agents} | ${f1(r.render_ms_per_frame)} | ${f2(r.handle_ms_per_batch)} | ${f0(r.plot_ms_per_s)} | ` +
      `${f0(c.agents)} / ${f0(c.server)} / ${f0(c.chromium_renderer)} / ${f0(c.chromium_gpu)} / ${f0(c['chromium_browser+other'])} | ${f0(c.machine_busy)} | ${r.agents_drawn} of ${r.agents} |`);
  }
  if (rs.length >= 2) {
    const a = rs[0], z = rs.at(-1);
    L.push('');
    L.push(`Ratio ${z.agents} / ${a.agents} agents (same invocation): fps median ${f2(z.fps_median / a.fps_median)}, ` +
      `p10 ${f2(z.fps_p10 / a.fps_p10)}; main thread busy ${f2(z.main_thread_busy_pct / a.main_thread_busy_pct)}; ` +
      `render per frame ${f2(z.render_ms_per_frame / a.render_ms_per_frame)}; batch handling ${f2(z.handle_ms_per_batch / a.handle_ms_per_batch)}; ` +
      `lag p50 ${f2(z.lag_ms_p50 / a.lag_ms_p50)}.`);
  }
  return L.join('\n');
}

// ---- main ----------------------------------------------------------------------------------

async function main() {
  const o = parseBenchArgs();
  const keep = !!o.artifacts;
  const artifacts = keep ? path.resolve(o.artifacts) : tempDir('swarm-bench-ui-');
  fs.mkdirSync(artifacts, { recursive: true });
  let timer;
  const deadline = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new Error(`the benchmark took longer than ${o['timeout-s']} s`)), o['timeout-s'] * 1000);
  });
  const info = {
    date: new Date().toISOString(),
    host: { cpus: os.cpus().length, model: os.cpus()[0]?.model, mem_gb: os.totalmem() / 2 ** 30, kernel: os.release() },
    node: process.version,
    loadavg_before: os.loadavg(),
  };
  log(`load average before: ${info.loadavg_before.map((x) => x.toFixed(2)).join(' ')} (${info.host.cpus} CPUs)`);
  const results = [];
  let ok = false;
  try {
    await Promise.race([(async () => {
      for (const [i, n] of o.agents.entries()) {
        results.push(await runOne(o, n, o.domain + i, artifacts));
        if (i + 1 < o.agents.length) await sleep(3000); // let the machine settle between runs
      }
    })(), deadline]);
    ok = true;
  } catch (e) {
    console.error(`bench_ui_agents: ${e.stack || e}`);
  } finally {
    clearTimeout(timer);
  }
  if (results.length) {
    const md = table(results);
    console.log(`\n${md}\n`);
    if (o.out) {
      fs.mkdirSync(path.dirname(path.resolve(o.out)), { recursive: true });
      fs.writeFileSync(o.out, JSON.stringify({ ...info, window_s: o['window-s'], warmup_s: o['warmup-s'], results }, null, 2) + '\n');
      log(`results in ${o.out}`);
    }
  }
  if (keep) log(`logs and screenshots in ${artifacts}`);
  await stopAll();
  process.exit(ok ? 0 : 1);
}

main();
