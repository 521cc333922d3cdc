// Maps a validation error's JSON pointer (RFC 6901, docs/missions.md "Validation errors")
// to the editor field that should show it: the registered field whose pointer is the
// longest prefix of the error's pointer, segment by segment. An error about
// "/formation/slots/1/angle_rad" lands on that angle input; "/formation/slots/1" (e.g.
// conflicting_keys) on the slot's row; "/formation" (a preset's slots_too_close) on the
// formation section; "" or an unknown path on nothing (the caller shows it globally).

export function splitPointer(p: string): string[] {
  if (p === '' || p === undefined || p === null) return [];
  if (!p.startsWith('/')) return [p];
  return p
    .slice(1)
    .split('/')
    .map((s) => s.replace(/~1/g, '/').replace(/~0/g, '~'));
}

export function joinPointer(parts: (string | number)[]): string {
  return parts.map((s) => '/' + String(s).replace(/~/g, '~0').replace(/\//g, '~1')).join('');
}

/** The best field for an error path, or null when no field is a prefix of it. */
export function bestField(errorPath: string, fieldPaths: Iterable<string>): string | null {
  const err = splitPointer(errorPath);
  let best: string | null = null;
  let bestLen = 0; // the root "" is never a useful field
  for (const fp of fieldPaths) {
    const f = splitPointer(fp);
    if (f.length === 0 || f.length > err.length || f.length <= bestLen) continue;
    let ok = true;
    for (let i = 0; i < f.length && ok; ++i) ok = f[i] === err[i];
    if (ok) {
      best = fp;
      bestLen = f.length;
    }
  }
  return best;
}

/** Reads the value at a pointer; undefined when absent. */
// eslint-disable-next-line @typescript-eslint/no-explicit-any
export function getAt(doc: any, pointer: string): any {
  let cur = doc;
  for (const k of splitPointer(pointer)) {
    if (cur === null || typeof cur !== 'object') return undefined;
    cur = Array.isArray(cur) ? cur[Number(k)] : cur[k];
  }
  return cur;
}

/**
 * Writes (or with value === undefined, deletes) the value at a pointer, creating objects
 * on the way. Array indices must exist or be the next index.
 */
// eslint-disable-next-line @typescript-eslint/no-explicit-any
export function setAt(doc: any, pointer: string, value: unknown): void {
  const parts = splitPointer(pointer);
  if (!parts.length) throw new Error('cannot set the document root');
  let cur = doc;
  for (let i = 0; i < parts.length - 1; ++i) {
    const k = Array.isArray(cur) ? Number(parts[i]) : parts[i];
    if (cur[k] === null || typeof cur[k] !== 'object') cur[k] = /^\d+$/.test(parts[i + 1]) ? [] : {};
    cur = cur[k];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) {
    if (Array.isArray(cur)) cur.splice(Number(last), 1);
    else delete cur[last];
  } else if (Array.isArray(cur)) cur[Number(last)] = value;
  else cur[last] = value;
}

/** The error body of the REST API: {"error": {"code", "message", "path"}}. */
export interface ApiErrorBody {
  code: string;
  message: string;
  path?: string;
}

// eslint-disable-next-line @typescript-eslint/no-explicit-any
export function parseErrorBody(body: any): ApiErrorBody | null {
  const e = body && typeof body === 'object' ? (body.error ?? body) : null;
  if (!e || typeof e !== 'object') return null;
  const code = typeof e.code === 'string' ? e.code : typeof e.rule === 'string' ? e.rule : 'error';
  const message = typeof e.message === 'string' ? e.message : JSON.stringify(e);
  const path = typeof e.path === 'string' ? e.path : typeof e.pointer === 'string' ? e.pointer : undefined;
  return { code, message, path };
}
