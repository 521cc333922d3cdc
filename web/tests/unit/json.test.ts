// The editor's JSON text: round trip, vectors and small objects inline.
import { describe, expect, it } from 'vitest';
import { prettyJson } from '../../src/json';
import { MISSION_PRESETS } from '../../src/mission';

describe('prettyJson', () => {
  it('round-trips every preset mission exactly', () => {
    for (const p of MISSION_PRESETS) expect(JSON.parse(prettyJson(p.mission))).toEqual(p.mission);
  });
  it('keeps vectors and short objects on one line', () => {
    const t = prettyJson({ leader: { id: 0, start_m: [0, 0, 0] }, w: [{ t_s: 0, p_m: [1, 2, 3] }] });
    expect(t).toContain('"leader": { "id": 0, "start_m": [0, 0, 0] }');
    expect(t).toContain('{ "t_s": 0, "p_m": [1, 2, 3] }');
  });
  it('escapes strings with commas correctly', () => {
    const v = { description: 'a, b, "c"', x: ['p,q'] };
    expect(JSON.parse(prettyJson(v))).toEqual(v);
  });
});
