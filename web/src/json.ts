// JSON text for people: objects one key per line, but arrays of numbers (vectors) and
// short flat objects (a waypoint, a slot) on one line. JSON.parse(prettyJson(v)) equals v.

const INLINE_WIDTH = 72;

function flatArray(v: unknown[]): string {
  return `[${v.map((x) => JSON.stringify(x)).join(', ')}]`;
}

function isPrimitive(v: unknown): boolean {
  return v === null || typeof v !== 'object';
}

export function prettyJson(v: unknown, indent = '  ', level = 0): string {
  if (isPrimitive(v)) return JSON.stringify(v);
  const pad = indent.repeat(level + 1);
  const end = indent.repeat(level);
  if (Array.isArray(v)) {
    if (!v.length) return '[]';
    const flat = v.every(isPrimitive) ? flatArray(v) : '';
    if (flat && flat.length <= INLINE_WIDTH * 2) return flat;
    const inner = v.map((x) => prettyJson(x, indent, level + 1));
    return `[\n${inner.map((x) => pad + x).join(',\n')}\n${end}]`;
  }
  const entries = Object.entries(v as Record<string, unknown>);
  if (!entries.length) return '{}';
  const shallow = entries.every(([, x]) => isPrimitive(x) || (Array.isArray(x) && x.every(isPrimitive)));
  if (shallow) {
    const one = `{ ${entries.map(([k, x]) => `${JSON.stringify(k)}: ${Array.isArray(x) ? flatArray(x) : JSON.stringify(x)}`).join(', ')} }`;
    if (one.length + pad.length <= INLINE_WIDTH && level > 0) return one;
  }
  return `{\n${entries.map(([k, x]) => `${pad}${JSON.stringify(k)}: ${prettyJson(x, indent, level + 1)}`).join(',\n')}\n${end}}`;
}

/**
 * The data of an SSE event of mission `missionId` (a JSON string or an object): the object, or
 * null when it is malformed or of another mission (a `mission_id` that differs).
 */
// eslint-disable-next-line @typescript-eslint/no-explicit-any
export function missionEventData(data: unknown, missionId: string | null): any | null {
  let d: unknown = data;
  if (typeof data === 'string') {
    try {
      d = JSON.parse(data);
    } catch {
      return null;
    }
  }
  if (!d || typeof d !== 'object') return null;
  const m = (d as { mission_id?: unknown }).mission_id;
  if (missionId && typeof m === 'string' && m !== missionId) return null;
  return d;
}
