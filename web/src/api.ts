// REST client for /api/v1 (docs/api.md). Mutating requests carry the bearer token when
// one is known; a 401 asks for it (the `askToken` hook) and retries once. Errors become
// ApiError with the server's {code, message, path}.

import { parseErrorBody, type ApiErrorBody } from './errorpath';
import { SseParser, type SseEvent } from './telemetry';
import type { JsonObject } from './mission';

export const API = 'api/v1';
const TOKEN_KEY = 'swarm.token';

export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly body: ApiErrorBody,
  ) {
    super(body.message);
  }
  get code(): string {
    return this.body.code;
  }
  get path(): string | undefined {
    return this.body.path;
  }
}

let promptUser: (reason: string) => Promise<string | null> = async () => null;
let pendingPrompt: Promise<string | null> | null = null;
let declinedAt = -Infinity;

export function setTokenPrompt(f: (reason: string) => Promise<string | null>): void {
  promptUser = f;
}

/**
 * Asks for the token once for all the requests that need it at the same moment (polls,
 * streams and a submit may all get a 401 together); after a cancel, polls do not ask
 * again for 30 s (a submit, `force`, always asks).
 */
function askToken(reason: string, force = false): Promise<string | null> {
  if (pendingPrompt) return pendingPrompt;
  if (!force && performance.now() - declinedAt < 30000) return Promise.resolve(null);
  pendingPrompt = promptUser(reason).then((t) => {
    pendingPrompt = null;
    if (t === null) declinedAt = performance.now();
    return t;
  });
  return pendingPrompt;
}

export function getToken(): string | null {
  try {
    return sessionStorage.getItem(TOKEN_KEY);
  } catch {
    return null;
  }
}

export function setToken(t: string | null): void {
  try {
    if (t) sessionStorage.setItem(TOKEN_KEY, t);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    /* storage disabled: the token lives for this request only */
  }
}

/** The base URL of the API relative to the page (the UI is served at the server's /). */
export function apiUrl(path: string): string {
  return `${API}${path.startsWith('/') ? path : '/' + path}`;
}

async function errorOf(res: Response): Promise<ApiError> {
  let body: unknown = null;
  const text = await res.text().catch(() => '');
  try {
    body = JSON.parse(text);
  } catch {
    body = null;
  }
  const e = parseErrorBody(body) ?? { code: `http_${res.status}`, message: text.trim() || `${res.status} ${res.statusText}` };
  return new ApiError(res.status, e);
}

async function request(method: string, path: string, body?: unknown, retried = false): Promise<Response> {
  const headers: Record<string, string> = { Accept: 'application/json' };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const res = await fetch(apiUrl(path), {
    method,
    headers,
    body: body === undefined ? undefined : typeof body === 'string' ? body : JSON.stringify(body),
  });
  if (res.status === 401 && !retried) {
    const err = await errorOf(res);
    const t = await askToken(token ? `The token was not accepted (${err.message}).` : 'This server requires a token.', method !== 'GET');
    if (t === null) throw err;
    setToken(t);
    return request(method, path, body, true);
  }
  if (!res.ok) throw await errorOf(res);
  return res;
}

export async function getJson<T = JsonObject>(path: string): Promise<T> {
  return (await (await request('GET', path)).json()) as T;
}

export async function postJson<T = JsonObject>(path: string, body?: unknown): Promise<T> {
  const res = await request('POST', path, body ?? {});
  const text = await res.text();
  return (text ? JSON.parse(text) : {}) as T;
}

// Shapes of the API (docs/api.md); every field optional in practice so that an older or
// newer server degrades gracefully.
export interface MissionSummary {
  id: string;
  name?: string;
  status: string;
  created_at?: string;
  started_at?: string;
  ended_at?: string;
  duration_s?: number;
  agent_ids?: number[];
  reason?: string;
  metrics?: JsonObject;
  mission?: JsonObject;
  [k: string]: unknown;
}

export interface AgentInfo {
  id: number;
  role?: string;
  host?: string;
  status?: string;
  last_seen?: string | number;
  last_seen_s?: number;
  age_s?: number;
  [k: string]: unknown;
}

// eslint-disable-next-line @typescript-eslint/no-explicit-any
function listOf<T>(v: any, ...keys: string[]): T[] {
  if (Array.isArray(v)) return v as T[];
  for (const k of keys) if (v && Array.isArray(v[k])) return v[k] as T[];
  return [];
}

export interface MissionPage {
  items: MissionSummary[];
  total: number;
  page: number;
  per_page: number;
}

/** One page of missions, newest first (the server pages with limit/offset). */
export async function listMissions(opts: { status?: string; page?: number; per_page?: number } = {}): Promise<MissionPage> {
  const perPage = opts.per_page ?? 20;
  const page = Math.max(1, opts.page ?? 1);
  const q = new URLSearchParams();
  if (opts.status) q.set('status', opts.status);
  q.set('limit', String(perPage));
  q.set('offset', String((page - 1) * perPage));
  const v = await getJson<JsonObject>(`/missions?${q}`);
  const items = listOf<MissionSummary>(v, 'items', 'missions', 'data');
  return { items, total: typeof v.total === 'number' ? v.total : items.length, page, per_page: perPage };
}

export async function getMission(id: string): Promise<MissionSummary> {
  const v = await getJson<JsonObject>(`/missions/${encodeURIComponent(id)}`);
  return (v.mission_record ?? v) as MissionSummary;
}

export async function submitMission(doc: string | JsonObject): Promise<MissionSummary> {
  const v = await postJson<JsonObject>('/missions', doc);
  return v as MissionSummary;
}

export async function abortMission(id: string): Promise<JsonObject> {
  return postJson(`/missions/${encodeURIComponent(id)}/abort`);
}

export async function listAgents(): Promise<AgentInfo[]> {
  return listOf<AgentInfo>(await getJson('/agents'), 'agents', 'items');
}

export function logUrl(id: string, format?: 'csv'): string {
  return apiUrl(`/missions/${encodeURIComponent(id)}/log${format ? '?format=' + format : ''}`);
}

export interface StreamHandle {
  close(): void;
  readonly closed: boolean;
}

/**
 * An SSE stream over fetch (so it can carry the token and report HTTP errors). Calls
 * `onEvent` for every event; reconnects after a drop unless `reconnect` is false; calls
 * `onEnd` when the server ends the stream and no reconnect follows.
 */
export function openStream(
  path: string,
  handlers: {
    onEvent: (e: SseEvent) => void;
    onError?: (e: unknown) => void;
    onOpen?: () => void;
    onEnd?: () => void;
    reconnect?: boolean;
  },
): StreamHandle {
  let closed = false;
  let ctrl: AbortController | null = null;
  let lastId: string | undefined;
  let asked = false;
  const run = async () => {
    let delay = 500;
    while (!closed) {
      ctrl = new AbortController();
      try {
        const headers: Record<string, string> = { Accept: 'text/event-stream' };
        const token = getToken();
        if (token) headers.Authorization = `Bearer ${token}`;
        // Resume after the last batch seen (the server keeps a ring of recent batches).
        if (lastId !== undefined) headers['Last-Event-ID'] = lastId;
        const res = await fetch(apiUrl(path), { headers, signal: ctrl.signal, cache: 'no-store' });
        if (res.status === 401 && !asked) {
          asked = true;
          const err = await errorOf(res);
          const t = await askToken(`Reading telemetry needs a token (${err.message}).`);
          if (t === null) throw err;
          setToken(t);
          continue;
        }
        if (!res.ok || !res.body) throw await errorOf(res);
        handlers.onOpen?.();
        delay = 500;
        const parser = new SseParser();
        const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          for (const e of parser.push(value)) {
            if (e.id !== undefined && e.id !== '') lastId = e.id;
            handlers.onEvent(e);
          }
        }
        if (!handlers.reconnect) {
          closed = true;
          handlers.onEnd?.();
          return;
        }
      } catch (e) {
        if (closed) return;
        handlers.onError?.(e);
        if (e instanceof ApiError && e.status >= 400 && e.status < 500 && e.status !== 408 && e.status !== 429) {
          closed = true;
          handlers.onEnd?.();
          return;
        }
      }
      await new Promise((r) => setTimeout(r, delay));
      delay = Math.min(delay * 2, 5000);
    }
  };
  void run();
  return {
    close() {
      closed = true;
      ctrl?.abort();
    },
    get closed() {
      return closed;
    },
  };
}
