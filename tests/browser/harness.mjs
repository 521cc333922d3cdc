// Browser-test harness (docs/ui.md "Browser tests"): a real swarm_server on a free loopback
// port with a temp data dir, real swarm_agent processes on the test's own DDS domain,
// Debian's Chromium driven by playwright-core (from web/node_modules, never downloaded).
// Every process is started in its own process group and stopped (SIGTERM, then SIGKILL) on
// every exit path: normal end, failure, exception, SIGINT/SIGTERM, and ctest's timeout.
//
// Command line (tests/browser.cmake passes it):
//   node test_x.mjs --server BIN --agent BIN --web-dir DIR --web-src DIR --source DIR
//                   --artifacts DIR --domain N [--timeout-s S] [--docs-img DIR]
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

export function parseArgs(argv = process.argv.slice(2)) {
  const o = {};
  for (let i = 0; i < argv.length; ++i) {
    const m = /^--([a-z-]+)$/.exec(argv[i]);
    if (!m) throw new Error(`unexpected argument ${argv[i]}`);
    o[m[1]] = argv[++i];
  }
  for (const k of ['server', 'agent', 'web-dir', 'web-src', 'source', 'artifacts', 'domain']) {
    if (!o[k]) throw new Error(`missing --${k}`);
  }
  o.domain = Number(o.domain);
  o['timeout-s'] = Number(o['timeout-s'] || 360);
  // SWARM_DOCS_IMG=DIR (or --docs-img DIR) also writes the README screenshots there.
  o['docs-img'] = o['docs-img'] || process.env.SWARM_DOCS_IMG || '';
  return o;
}

const children = []; // {name, child, log}
const tempDirs = [];
let stopping = null;

export function log(...a) {
  const t = new Date().toISOString().slice(11, 23);
  console.log(`[${t}]`, ...a);
}

export function tempDir(prefix) {
  const d = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
  tempDirs.push(d);
  return d;
}

/**
 * Starts a process in its own process group, output to logDir/name.log. `reaper: false`
 * leaves out the per-process reaper (the caller then covers it with reapOnDeath: one shell
 * for many processes, so that 50 agents do not come with 50 shells polling every second).
 */
export function startProcess(name, cmd, args, logDir, env = {}, { reaper = true } = {}) {
  const logFile = path.join(logDir, `${name}.log`);
  const fd = fs.openSync(logFile, 'w');
  const childEnv = { ...process.env, ...env };
  for (const [k, v] of Object.entries(childEnv)) if (v === undefined) delete childEnv[k];
  const child = spawn(cmd, args, { detached: true, stdio: ['ignore', fd, fd], env: childEnv });
  fs.closeSync(fd);
  const entry = { name, child, logFile, exited: false, code: null };
  child.on('exit', (code, sig) => {
    entry.exited = true;
    entry.code = code ?? sig;
  });
  children.push(entry);
  if (reaper) reapOnDeath([entry]);
  log(`started ${name} (pid ${child.pid}): ${cmd} ${args.join(' ')}`);
  return entry;
}

/**
 * A reaper outlives a SIGKILLed harness (e.g. ctest's timeout): once this process is gone
 * it stops the process groups of `entries` (from startProcess).
 */
export function reapOnDeath(entries) {
  const groups = entries.map((e) => `-${e.child.pid}`).join(' ');
  spawn('sh', ['-c', `while kill -0 ${process.pid} 2>/dev/null; do sleep 1; done; ` +
    `kill -TERM ${groups} 2>/dev/null; sleep 3; kill -KILL ${groups} 2>/dev/null; exit 0`],
  { detached: true, stdio: 'ignore' }).unref();
}

function killGroup(pid, sig) {
  try {
    process.kill(-pid, sig);
  } catch {
    /* already gone */
  }
}

/**
 * Stops `list` (entries from startProcess): SIGTERM to each group, SIGKILL after `graceMs`;
 * then removes the temp dirs `dirs` (from tempDir).
 */
export async function stopProcesses(list, dirs = [], graceMs = 5000) {
  for (const c of [...list].reverse()) if (!c.exited) killGroup(c.child.pid, 'SIGTERM');
  const deadline = Date.now() + graceMs;
  while (list.some((c) => !c.exited) && Date.now() < deadline) await sleep(100);
  for (const c of list) {
    if (!c.exited) {
      log(`${c.name} (pid ${c.child.pid}) ignored SIGTERM; SIGKILL`);
      killGroup(c.child.pid, 'SIGKILL');
    }
  }
  const killed = Date.now() + 2000;
  while (list.some((c) => !c.exited) && Date.now() < killed) await sleep(50);
  for (const d of dirs) {
    fs.rmSync(d, { recursive: true, force: true });
    const i = tempDirs.indexOf(d);
    if (i >= 0) tempDirs.splice(i, 1);
  }
}

const stopHooks = [];
/** Runs `f` (async, e.g. closing a browser) first when stopAll runs. */
export function atStop(f) {
  stopHooks.push(f);
}

/** Stops every process this harness started: SIGTERM to each group, SIGKILL after 5 s. */
export async function stopAll() {
  if (stopping) return stopping;
  stopping = (async () => {
    for (const f of stopHooks.splice(0)) {
      await Promise.race([Promise.resolve().then(f).catch((e) => log(`stop hook: ${e.message}`)), sleep(10000)]);
    }
    await stopProcesses(children, [...tempDirs]);
  })();
  return stopping;
}

// Last-resort cleanup: the event loop may be gone, so kill synchronously.
process.on('exit', () => {
  for (const c of children) if (!c.exited) killGroup(c.child.pid, 'SIGKILL');
});
for (const sig of ['SIGINT', 'SIGTERM', 'SIGHUP']) {
  process.on(sig, () => {
    log(`${sig}: stopping`);
    stopAll().finally(() => process.exit(130));
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** Polls `f` until it returns a truthy value; throws after `timeout` ms naming `what`. */
export async function waitFor(what, f, { timeout = 30000, interval = 250 } = {}) {
  const end = Date.now() + timeout;
  let last;
  for (;;) {
    try {
      const v = await f();
      if (v) return v;
      last = v;
    } catch (e) {
      last = e;
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeout} ms waiting for ${what} (last: ${last instanceof Error ? last.message : JSON.stringify(last)})`);
    await sleep(interval);
  }
}

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

export async function api(base, p, opts = {}) {
  const res = await fetch(`${base}/api/v1${p}`, opts);
  const text = await res.text();
  let body = null;
  try {
    body = JSON.parse(text);
  } catch {
    body = text;
  }
  return { status: res.status, body };
}

/** A real swarm_server on a free loopback port (--port 0, reported in --port-file: no race)
 *  with its data in dataDir; resolves once /api/v1/health answers. */
export async function startServer(o, { dataDir, logDir, token = '', serverArgs = [] }) {
  const portFile = path.join(dataDir, 'port');
  fs.rmSync(portFile, { force: true });
  const args = ['--bind', '127.0.0.1', '--port', '0', '--port-file', portFile, '--data-dir', dataDir,
    '--domain', String(o.domain), '--web-dir', o['web-dir'], ...serverArgs];
  if (token) args.push('--token', token);
  // A token in the caller's environment must not leak into an open-server test.
  const env = { SWARM_SERVER_TOKEN: undefined };
  const server = startProcess('swarm_server', o.server, args, logDir, env);
  const port = await waitFor('the server\'s port file', () => {
    if (server.exited) throw new Error(`swarm_server exited (${server.code}); see ${server.logFile}`);
    const t = fs.existsSync(portFile) ? fs.readFileSync(portFile, 'utf8').trim() : '';
    return /^\d+$/.test(t) ? Number(t) : null;
  }, { timeout: 30000, interval: 100 });
  const base = `http://127.0.0.1:${port}`;
  await waitFor('the server to answer /api/v1/health', async () => {
    if (server.exited) throw new Error(`swarm_server exited (${server.code}); see ${server.logFile}`);
    return (await api(base, '/health')).status === 200;
  }, { timeout: 30000 });
  return { server, base, port };
}

/** libfaketime (Debian package faketime): an agent whose CLOCK_REALTIME runs `offsetS` ahead. */
export const FAKETIME_LIB = '/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1';
export function clockOffsetEnv(offsetS) {
  if (!fs.existsSync(FAKETIME_LIB)) throw new Error(`${FAKETIME_LIB} not found (scripts/setup.sh installs faketime)`);
  return { FAKETIME: `${offsetS >= 0 ? '+' : ''}${offsetS}`, FAKETIME_DONT_FAKE_MONOTONIC: '1', LD_PRELOAD: FAKETIME_LIB };
}

/**
 * A swarm: agents `ids` on `domain`, a server on a free port with a temp data dir.
 * `agentEnv`: extra environment by agent id (e.g. clockOffsetEnv(2)).
 * Returns {base, port, dataDir, logDir, agents}.
 */
export async function startSwarm(o, { ids = [0, 1, 2], token = '', serverArgs = [], agentArgs = [], agentEnv = {}, readyTimeoutMs = 45000, logDir: logDirOpt = '', sharedReaper = false } = {}) {
  const logDir = logDirOpt || path.join(o.artifacts, 'logs');
  fs.mkdirSync(logDir, { recursive: true });
  for (const f of [o.server, o.agent]) if (!fs.existsSync(f)) throw new Error(`${f} not found (build the project first)`);
  if (!fs.existsSync(path.join(o['web-dir'], 'index.html'))) throw new Error(`${o['web-dir']}/index.html not found (build the web_ui target)`);
  const dataDir = tempDir('swarm-browser-data-');
  // The agents' default leader deadline and lease: with WebGL rendered on the CPU next to the
  // swarm, a starved leader costs its followers a short hold, not the mission.
  const agents = ids.map((id) =>
    startProcess(`agent${id}`, o.agent, ['--id', String(id), '--domain', String(o.domain), '--log-level', 'warn', ...agentArgs], logDir,
      agentEnv[id] ?? {}, { reaper: !sharedReaper }),
  );
  if (sharedReaper) reapOnDeath(agents);
  const { server, base, port } = await startServer(o, { dataDir, logDir, token, serverArgs });
  await waitFor(`agents ${ids.join(', ')} in /api/v1/agents`, async () => {
    const dead = agents.find((a) => a.exited);
    if (dead) throw new Error(`${dead.name} exited (${dead.code}); see ${dead.logFile}`);
    const r = await api(base, '/agents');
    const list = Array.isArray(r.body) ? r.body : (r.body?.agents ?? r.body?.items ?? []);
    return ids.every((id) => list.some((a) => a.id === id && a.status !== 'lost'));
  }, { timeout: readyTimeoutMs, interval: ids.length > 10 ? 1000 : 250 });
  log(`swarm ready at ${base} (domain ${o.domain}, agents ${ids.join(', ')})`);
  return { base, port, dataDir, logDir, agents, server };
}

const CHROMIUM = '/usr/bin/chromium';

/** Debian's Chromium, headless, fresh profile; collects page errors. */
export async function launchBrowser(o) {
  if (!fs.existsSync(CHROMIUM)) throw new Error(`${CHROMIUM} not found: run scripts/setup_web.sh (apt-get install chromium)`);
  const pw = path.join(o['web-src'], 'node_modules', 'playwright-core', 'index.mjs');
  if (!fs.existsSync(pw)) throw new Error(`${pw} not found: run npm ci in web/ (scripts/setup_web.sh)`);
  const { chromium } = await import(pathToFileURL(pw).href);
  const profile = tempDir('swarm-browser-profile-');
  const ctx = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    // Our SIGINT/SIGTERM/SIGHUP handlers stop everything (stopAll closes this browser first);
    // playwright's own would exit the process before the other processes and temp dirs are.
    handleSIGINT: false,
    handleSIGTERM: false,
    handleSIGHUP: false,
    viewport: { width: 1500, height: 950 },
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ],
  });
  // The browser is a child of this process (playwright spawns it in its own group): stopAll
  // closes it before it stops the other processes and removes the profile.
  atStop(() => ctx.close());
  const page = ctx.pages()[0] ?? (await ctx.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(`pageerror: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) errors.push(`console: ${m.text()}`);
  });
  page.setDefaultTimeout(30000);
  return { ctx, page, errors, profile };
}

export async function screenshot(o, page, name, docsName = '') {
  fs.mkdirSync(o.artifacts, { recursive: true });
  const file = path.join(o.artifacts, `${name}.png`);
  await page.screenshot({ path: file });
  log(`screenshot ${file}`);
  if (docsName && o['docs-img']) {
    fs.mkdirSync(o['docs-img'], { recursive: true });
    fs.copyFileSync(file, path.join(o['docs-img'], docsName));
    log(`  copied to ${path.join(o['docs-img'], docsName)}`);
  }
  return file;
}

/** Runs a test body with cleanup on every path; exits 0 on success, 1 on failure. */
export async function runTest(name, body) {
  const o = parseArgs();
  fs.mkdirSync(o.artifacts, { recursive: true });
  const ctxs = [];
  let ok = false;
  let timer;
  try {
    // Fail (and clean up) before ctest's own timeout would SIGKILL this process.
    const deadline = new Promise((_, reject) => {
      timer = setTimeout(() => reject(new Error(`the test took longer than ${o['timeout-s']} s`)), o['timeout-s'] * 1000);
    });
    await Promise.race([body(o, { track: (c) => ctxs.push(c) }), deadline]);
    ok = true;
  } catch (e) {
    console.error(`FAIL ${name}: ${e.stack || e}`);
    for (const c of children) {
      try {
        const tail = fs.readFileSync(c.logFile, 'utf8').split('\n').slice(-15).join('\n');
        console.error(`--- ${c.name} (${c.logFile}) ---\n${tail}`);
      } catch {
        /* no log */
      }
    }
  } finally {
    clearTimeout(timer);
    for (const c of ctxs) await c.close().catch(() => {});
    await stopAll();
  }
  log(ok ? `PASS ${name}` : `FAIL ${name}; artifacts in ${o.artifacts}`);
  process.exit(ok ? 0 : 1);
}

export function assert(cond, msg) {
  if (!cond) throw new Error(`assertion failed: ${msg}`);
}
