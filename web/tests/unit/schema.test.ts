// The UI's enum lists (src/mission.ts) against the mission schema the server serves
// (docs/mission.schema.json, GET /api/v1/schema/mission): the same values, the schema's
// default first (the forms offer it first). The schema itself is held to the C++ name
// tables by tests/core/test_mission_schema_enums.cpp.
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import schema from '../../../docs/mission.schema.json';
import {
  AVOIDANCE_DEFAULTS, AVOIDANCE_DOWNWASH_E, AVOIDANCE_MARGIN_M, CONTROLLERS, GAIN_SETS, LAWS, LEADER_LOSS, PRESET_NAMES,
  SWITCHINGS, TRAJECTORY_TYPES, WIND_MODELS, geometryWarnings,
} from '../../src/mission';

// eslint-disable-next-line @typescript-eslint/no-explicit-any
const defs = (schema as any).$defs;
// eslint-disable-next-line @typescript-eslint/no-explicit-any
const top = (schema as any).properties;

function expectSameEnum(ui: readonly string[], prop: { enum: string[]; default?: string }) {
  expect([...ui].sort()).toEqual([...prop.enum].sort());
  if (prop.default !== undefined) expect(ui[0]).toBe(prop.default);
}

describe('enum lists are the schema\'s', () => {
  it('controller type, switching, gains', () => {
    expectSameEnum(CONTROLLERS, defs.controller.properties.type);
    expectSameEnum(SWITCHINGS, defs.controller.properties.switching);
    expectSameEnum(GAIN_SETS, defs.controller.properties.gains);
  });
  it('wind model, leader-loss policy, formation law', () => {
    expectSameEnum(WIND_MODELS, defs.wind.properties.model);
    expectSameEnum(LEADER_LOSS, top.on_leader_loss);
    expectSameEnum(LAWS, defs.formation_slots.properties.law);
  });
  it('trajectory types', () => {
    expectSameEnum(TRAJECTORY_TYPES, defs.trajectory.properties.type);
    // One definition per type, named trajectory_<type>.
    expect(TRAJECTORY_TYPES.every((t) => defs[`trajectory_${t}`] !== undefined)).toBe(true);
  });
  it('formation presets: one definition each, formation_preset_<name>', () => {
    const inSchema = Object.keys(defs)
      .filter((k) => k.startsWith('formation_preset_'))
      .map((k) => k.slice('formation_preset_'.length));
    expect([...PRESET_NAMES].sort()).toEqual(inSchema.sort());
  });
});

describe('the avoidance figures are core\'s', () => {
  it('defaults of safety.avoidance are the schema\'s', () => {
    const p = defs.avoidance.properties;
    expect(AVOIDANCE_DEFAULTS).toEqual({ enabled: p.enabled.default, radius_m: p.radius_m.default, max_neighbors: p.max_neighbors.default });
    expect(p.max_neighbors.maximum).toBe(AVOIDANCE_DEFAULTS.max_neighbors);
  });
  it('the keep-out margin and downwash factor are SafetyFilterParams\' defaults', () => {
    const header = readFileSync(new URL('../../../core/include/swarm/core/safety_filter.hpp', import.meta.url), 'utf8');
    const params = header.slice(header.indexOf('struct SafetyFilterParams'), header.indexOf('};', header.indexOf('struct SafetyFilterParams')));
    const value = (name: string) => Number(new RegExp(`double ${name} = ([0-9.]+);`).exec(params)?.[1]);
    expect(value('margin_m')).toBe(AVOIDANCE_MARGIN_M);
    expect(value('downwash_e')).toBe(AVOIDANCE_DOWNWASH_E);
  });
  it('with avoidance on, the slot hint uses the keep-out distance, vertical offsets scaled', () => {
    const m = (dx: number, dz: number, enabled: boolean) => ({
      formation: { slots: [{ id: 1, offset_m: [2, 0] }, { id: 2, offset_m: [2 + dx, 0], dz_m: dz }] },
      safety: { min_separation_m: 0.5, avoidance: { enabled } },
    });
    expect(geometryWarnings(m(0.7, 0, false))).toEqual([]);
    expect(geometryWarnings(m(0.7, 0, true))).toEqual(['slots of agents 1 and 2 are closer than 0.8 m']);
    expect(geometryWarnings(m(0.9, 0, true))).toEqual([]);
    // Stacked: 1.2 m above counts 0.6 m (E = 2), 1.7 m counts 0.85 m.
    expect(geometryWarnings(m(0, 1.2, true))).toHaveLength(1);
    expect(geometryWarnings(m(0, 1.7, true))).toEqual([]);
  });
});
