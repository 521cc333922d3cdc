// Preset expansion and slot geometry against docs/missions.md "Presets" and the paper
// missions (missions/paper_mission*.json). Tolerance 1e-12 m: the same double formulas as
// core/src/mission_sections.cpp PresetOffset, so only the last bits may differ.
import { describe, expect, it } from 'vitest';
import {
  agentIds, explicitSlots, formationSlots, geometryWarnings, presetFormation, presetMission,
  gridDefaultColumns, presetOffset, ringCapacity, slotWorld, tidy, MAX_AGENTS, MISSION_PRESETS,
} from '../../src/mission';

const TOL = 12;

describe('presetOffset', () => {
  it('triangle of two is paper mission 1: (2, pi/3), (2, 2pi/3)', () => {
    const a = presetOffset('triangle', 1, 2, 2, 0);
    const b = presetOffset('triangle', 2, 2, 2, 0);
    expect(a[0]).toBeCloseTo(2 * Math.cos(Math.PI / 3), TOL);
    expect(a[1]).toBeCloseTo(2 * Math.sin(Math.PI / 3), TOL);
    expect(b[0]).toBeCloseTo(2 * Math.cos((2 * Math.PI) / 3), TOL);
    expect(b[1]).toBeCloseTo(2 * Math.sin((2 * Math.PI) / 3), TOL);
  });
  it('triangle rows extend the two sides: follower 3 and 4 at distance 2s', () => {
    expect(Math.hypot(...presetOffset('triangle', 3, 4, 2, 0))).toBeCloseTo(4, TOL);
    expect(Math.hypot(...presetOffset('triangle', 4, 4, 2, 0))).toBeCloseTo(4, TOL);
  });
  it('line: k s along the angle', () => {
    const p = presetOffset('line', 3, 4, 2, Math.PI / 3);
    expect(p[0]).toBeCloseTo(6 * Math.cos(Math.PI / 3), TOL);
    expect(p[1]).toBeCloseTo(6 * Math.sin(Math.PI / 3), TOL);
  });
  it('v: behind the leader, odd left, even right', () => {
    const a = Math.PI / 6;
    expect(presetOffset('v', 1, 2, 2, a)).toEqual([-2 * Math.cos(a), 2 * Math.sin(a)]);
    expect(presetOffset('v', 2, 2, 2, a)).toEqual([-2 * Math.cos(a), -2 * Math.sin(a)]);
    expect(presetOffset('v', 3, 3, 2, a)[0]).toBeCloseTo(-4 * Math.cos(a), TOL);
  });
  it('ring: n on a circle, the first straight ahead', () => {
    expect(presetOffset('ring', 1, 4, 2.5, 0)).toEqual([2.5, 0]);
    const p = presetOffset('ring', 2, 4, 2.5, 0);
    expect(p[0]).toBeCloseTo(0, TOL);
    expect(p[1]).toBeCloseTo(2.5, TOL);
  });
});

describe('formationSlots', () => {
  it('the triangle preset equals paper mission 1 explicit slots', () => {
    const m1 = presetMission('paper1');
    const explicit = formationSlots(m1);
    const preset = formationSlots({ ...m1, formation: { preset: 'triangle', spacing_m: 2, count: 2 } });
    expect(preset.map((s) => s.id)).toEqual([1, 2]);
    preset.forEach((s, i) => {
      expect(s.offset[0]).toBeCloseTo(explicit[i].offset[0], TOL);
      expect(s.offset[1]).toBeCloseTo(explicit[i].offset[1], TOL);
    });
  });
  it('line presets of 2 and 4 are paper missions 2 and 3', () => {
    for (const [key, count] of [['paper2', 2], ['paper3', 4]] as const) {
      const m = presetMission(key);
      const explicit = formationSlots(m);
      const preset = formationSlots({ ...m, formation: { preset: 'line', count } });
      expect(preset.length).toBe(count);
      preset.forEach((s, i) => {
        expect(s.offset[0]).toBeCloseTo(explicit[i].offset[0], TOL);
        expect(s.offset[1]).toBeCloseTo(explicit[i].offset[1], TOL);
      });
    }
  });
  it('default starts: slot + (-1, -1, 0) from the leader start, explicit start kept', () => {
    const m = {
      leader: { id: 5, start_m: [1, 2, 3] },
      formation: { slots: [{ id: 6, offset_m: [2, 0, 0.5] }, { id: 7, distance_m: 1, angle_rad: 0, start_m: [9, 9, 9] }] },
    };
    const s = formationSlots(m);
    expect(s[0].start).toEqual([2, 1, 3.5]);
    expect(s[0].dz).toBe(0.5);
    expect(s[1].start).toEqual([9, 9, 9]);
    expect(s[1].path).toBe('/formation/slots/1');
  });
  it('follower_ids name the followers; count numbers them from the leader', () => {
    expect(agentIds(presetMission('ring'))).toEqual([10, 11, 12, 13, 14]);
    expect(agentIds({ leader: { id: 3 }, formation: { preset: 'v', count: 2 } })).toEqual([3, 4, 5]);
    expect(agentIds({ trajectory: { type: 'hover' } })).toEqual([0]);
  });
  it('explicit slots round-trip the preset geometry in both forms', () => {
    const m = { formation: { preset: 'v', spacing_m: 2, count: 3 } };
    for (const form of ['polar', 'offset'] as const) {
      const slots = formationSlots({ formation: { slots: explicitSlots(m, form) } });
      formationSlots(m).forEach((s, i) => {
        expect(slots[i].offset[0]).toBeCloseTo(s.offset[0], 8);
        expect(slots[i].offset[1]).toBeCloseTo(s.offset[1], 8);
      });
    }
  });
  it('explicit slots keep full precision but drop rounding noise', () => {
    const polar = explicitSlots(presetMission('paper1'), 'polar');
    // atan2 of the offset gives π/3 back to within an ulp or two.
    expect(polar[0].distance_m).toBe(2);
    expect(Math.abs(polar[0].angle_rad - Math.PI / 3)).toBeLessThan(4 * Number.EPSILON);
    expect(tidy(1.9999999999999998)).toBe(2);
    expect(tidy(0.30000000000000004)).toBe(0.3);
    expect(tidy(Math.PI)).toBe(Math.PI);
  });
  it('geometry warnings flag slots closer than the minimum separation (default 0.5 m)', () => {
    expect(geometryWarnings({ formation: { slots: [{ id: 1, offset_m: [1, 0] }, { id: 2, offset_m: [1.1, 0] }] } })).toHaveLength(1);
    expect(geometryWarnings(presetMission('paper3'))).toHaveLength(0);
  });
  it('presetFormation keeps law, gains and frame and sets the angle only for line and v', () => {
    const f = presetFormation('ring', { law: 'slot', count: 4 });
    expect(f).toEqual({ law: 'slot', preset: 'ring', spacing_m: 2, count: 4 });
    expect(presetFormation('line', { frame: 'world', count: 3 }).frame).toBe('world');
    expect(presetFormation('v', undefined).angle_rad).toBeCloseTo(Math.PI / 6, 15);
  });
});

// The same expected values as tests/core/test_mission_presets.cpp (MATH.md §7 "Presets for
// large formations").
describe('grid and rings presets', () => {
  const near = (a: number[], b: number[]) => Math.hypot(a[0] - b[0], a[1] - b[1]);
  const minSpacing = (p: number[][]) => {
    let d = Infinity;
    p.forEach((a, i) => {
      d = Math.min(d, Math.hypot(a[0], a[1]));
      for (let k = 0; k < i; ++k) d = Math.min(d, near(a, p[k]));
    });
    return d;
  };
  it('grid: rows behind the leader, centred, left to right; columns default ceil(sqrt n)', () => {
    expect([1, 2, 4, 5, 199, 1023].map(gridDefaultColumns)).toEqual([1, 2, 2, 3, 15, 32]);
    const got = formationSlots({ formation: { preset: 'grid', spacing_m: 1.5, count: 5 } }).map((s) => s.offset);
    const want = [[-1.5, 1.5], [-1.5, 0], [-1.5, -1.5], [-3, 0.75], [-3, -0.75]];
    got.forEach((o, i) => expect(near(o, want[i])).toBeLessThan(1e-15));
    const column = formationSlots({ formation: { preset: 'grid', spacing_m: 2, count: 4, columns: 1 } });
    expect(column.map((s) => s.offset)).toEqual([[-2, 0], [-4, 0], [-6, 0], [-8, 0]]);
    const p = formationSlots({ formation: { preset: 'grid', spacing_m: 1.25, count: 199 } }).map((s) => s.offset);
    expect(minSpacing(p)).toBeCloseTo(1.25, TOL);
  });
  it('rings: floor(2πq) on ring q, inner first, the last ring evenly spread', () => {
    expect([1, 2, 3, 4, 18].map(ringCapacity)).toEqual([6, 12, 18, 25, 113]);
    const p = formationSlots({ formation: { preset: 'rings', spacing_m: 2, count: 20 } }).map((s) => s.offset);
    p.forEach((o, i) => expect(Math.hypot(o[0], o[1])).toBeCloseTo(i < 6 ? 2 : i < 18 ? 4 : 6, TOL));
    expect(near(p[7], [4 * Math.cos(Math.PI / 6), 4 * Math.sin(Math.PI / 6)])).toBeLessThan(1e-14);
    expect(near(p[19], [-6, 0])).toBeLessThan(1e-14);
    const big = formationSlots({ formation: { preset: 'rings', spacing_m: 1, count: 1023 } }).map((s) => s.offset);
    expect(big).toHaveLength(1023);
    expect(minSpacing(big)).toBeGreaterThan(1 - 1e-12);
    expect(Math.hypot(...big[1022])).toBeCloseTo(18, TOL);
  });
  it('counts are capped at the agent limit, and the shape picker keeps a grid its columns', () => {
    expect(MAX_AGENTS).toBe(1024);
    expect(formationSlots({ formation: { preset: 'grid', count: 5000 } })).toHaveLength(1023);
    expect(presetFormation('grid', { preset: 'grid', count: 9, columns: 3 }).columns).toBe(3);
    expect(presetFormation('rings', { preset: 'grid', count: 9, columns: 3 }).columns).toBeUndefined();
    expect(presetFormation('grid', { preset: 'v', count: 9 })).toEqual({ preset: 'grid', spacing_m: 2, count: 9 });
  });
  it('the shipped 200-agent grid mission expands to 199 followers', () => {
    const m = presetMission('grid200');
    expect(agentIds(m)).toHaveLength(200);
    expect(geometryWarnings(m)).toHaveLength(0);
  });
});

describe('slotWorld', () => {
  it('rotates the offset by the leader yaw', () => {
    const p = slotWorld([1, 1, 1], Math.PI / 2, { offset: [2, 0], dz: 0.5 });
    expect(p[0]).toBeCloseTo(1, TOL);
    expect(p[1]).toBeCloseTo(3, TOL);
    expect(p[2]).toBe(1.5);
  });
});

describe('mission presets', () => {
  it('ship without $schema and name the paper missions', () => {
    expect(MISSION_PRESETS.map((p) => p.mission.name)).toContain('paper-mission-1');
    for (const p of MISSION_PRESETS) expect(p.mission.$schema).toBeUndefined();
  });
});
