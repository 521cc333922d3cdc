// SSE parsing (chunk boundaries anywhere, CRLF, comments, multi-line data) and the plot
// column store (alignment, late agents, bounded memory, saturation intervals).
import { describe, expect, it } from 'vitest';
import { parseTelemetry, SseParser, TelemetryStore, type Frame } from '../../src/telemetry';

const frame = (t: number, n = 3, sat = false): Frame => ({
  t_s: t,
  agents: Array.from({ length: n }, (_, i) => ({
    id: i, role: i === 0 ? 'leader' : 'follower', status: 'flying', p_m: [t, i, 1],
    error_m: [0.3, 0.4, 0], u: [9.81, 0, 0, 0] as [number, number, number, number], rotor_saturated: sat && i === 0,
  })),
});

describe('SseParser', () => {
  const text = ': hello\n\nevent: telemetry\ndata: {"t_s":1,\ndata: "agents":[]}\n\nevent: status\r\ndata: {"status":"running"}\r\n\r\n: hb\n\n';
  it('parses a whole stream', () => {
    const ev = new SseParser().push(text);
    expect(ev.map((e) => e.event)).toEqual(['telemetry', 'status']);
    expect(JSON.parse(ev[0].data)).toEqual({ t_s: 1, agents: [] });
  });
  it('gives the same events for every split into two chunks', () => {
    for (let i = 0; i <= text.length; ++i) {
      const p = new SseParser();
      const ev = [...p.push(text.slice(0, i)), ...p.push(text.slice(i))];
      expect(ev.map((e) => e.data)).toEqual(['{"t_s":1,\n"agents":[]}', '{"status":"running"}']);
    }
  });
  it('dispatches "message" without an event line and keeps the id', () => {
    expect(new SseParser().push('id: 7\ndata: x\n\n')).toEqual([{ event: 'message', data: 'x', id: '7' }]);
  });
});

describe('parseTelemetry', () => {
  const one = { t_s: 0.5, mission_id: 3, agents: [{ id: 1, role: 'follower', status: 'flying', p_m: [1, 2, 3], u: [1, 2, 3, 4], error_m: [0, 0, 0.1] }] };
  it('reads a single frame, an array and a {frames} batch', () => {
    expect(parseTelemetry(JSON.stringify(one))).toHaveLength(1);
    expect(parseTelemetry(JSON.stringify([one, one]))).toHaveLength(2);
    expect(parseTelemetry(JSON.stringify({ frames: [one, one, one] }))).toHaveLength(3);
    expect(parseTelemetry(JSON.stringify(one))[0].agents[0].u).toEqual([1, 2, 3, 4]);
  });
  it('keeps the batch build time (built_ns) when there is one', () => {
    expect(parseTelemetry('{"t_s":1,"built_ns":1736942403264000000,"agents":[]}')[0].built_ns).toBeCloseTo(1736942403264000000, -4);
    expect(parseTelemetry(JSON.stringify(one))[0].built_ns).toBeUndefined();
  });
  it('reads the error as the norm the server sends, or null', () => {
    const f = parseTelemetry('{"t_s":1,"agents":[{"id":1,"p_m":[0,0,0],"error_m":0.25},{"id":2,"p_m":[0,0,0],"error_m":null}]}')[0];
    expect(f.agents[0].error_norm_m).toBe(0.25);
    expect(f.agents[1].error_norm_m).toBeNull();
    const s = new TelemetryStore();
    s.add(f);
    expect(s.err.get(1)).toEqual([0.25]);
    expect(s.err.get(2)).toEqual([null]);
  });
  it('reads the safety flags, false when a sample (an older log) has none', () => {
    const f = parseTelemetry(
      '{"t_s":1,"agents":[{"id":1,"p_m":[0,0,0],"safety_active":true,"geofence_limited":false},{"id":2,"p_m":[0,0,0],"geofence_limited":true},{"id":3,"p_m":[0,0,0]}]}',
    )[0];
    expect(f.agents.map((a) => [a.safety_active, a.geofence_limited])).toEqual([[true, false], [false, true], [false, false]]);
  });
  it('drops malformed frames and agents', () => {
    expect(parseTelemetry('not json')).toEqual([]);
    expect(parseTelemetry('{"agents":[]}')).toEqual([]);
    expect(parseTelemetry('{"t_s":1,"agents":[{"id":1},{"id":2,"p_m":[0,0,0]}]}')[0].agents.map((a) => a.id)).toEqual([2]);
  });
});

describe('TelemetryStore', () => {
  it('aligns agents on one time axis and pads late agents with null', () => {
    const s = new TelemetryStore();
    s.add(frame(0, 2));
    s.add(frame(0.1, 3));
    expect(s.t).toEqual([0, 0.1]);
    expect(s.err.get(2)).toEqual([null, 0.5]);
    expect(s.err.get(1)![0]).toBeCloseTo(0.5, 15);
    expect(s.followers()).toEqual([1, 2]);
    expect(s.leaders()).toEqual([0]);
    expect(s.points(1)).toBe(2);
  });
  it('stays bounded and keeps the time span', () => {
    const s = new TelemetryStore(100);
    for (let i = 0; i < 1000; ++i) s.add(frame(i * 0.04, 50));
    expect(s.t.length).toBeLessThanOrEqual(100);
    expect(s.t.length).toBeGreaterThan(40);
    expect(s.t[0]).toBe(0);
    expect(s.t[s.t.length - 1]).toBeGreaterThan(0.9 * 999 * 0.04);
    for (const id of s.ids) expect(s.err.get(id)!.length).toBe(s.t.length);
  });
  it('reports saturation intervals', () => {
    const s = new TelemetryStore();
    [0, 1, 2, 3, 4, 5].forEach((t) => s.add(frame(t, 2, t === 2 || t === 3 || t === 5)));
    expect(s.saturatedIntervals(0)).toEqual([[2, 3], [5, 5]]);
    expect(s.saturatedIntervals(1)).toEqual([]);
  });
});
