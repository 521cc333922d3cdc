// The UI's enum lists (src/mission.ts) against the mission schema the server serves
// (docs/mission.schema.json, GET /api/v1/schema/mission): the same values, the schema's
// default first (the forms offer it first). The schema itself is held to the C++ name
// tables by tests/core/test_mission_schema_enums.cpp.
import { describe, expect, it } from 'vitest';
import schema from '../../../docs/mission.schema.json';
import {
  CONTROLLERS, GAIN_SETS, LAWS, LEADER_LOSS, PRESET_NAMES, SWITCHINGS, TRAJECTORY_TYPES, WIND_MODELS,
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
