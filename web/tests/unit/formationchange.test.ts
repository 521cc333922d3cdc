import { describe, expect, it } from 'vitest';
import { formationRequest } from '../../src/formationchange';

describe('formationRequest', () => {
  it('drops the mission-wide keys and keeps the rest', () => {
    const doc = { formation: { law: 'ismc', frame: 'reference', gains: {}, preset: 'ring', spacing_m: 3, count: 4 } };
    expect(formationRequest(doc, 4, 'optimal', null)).toEqual({
      formation: { preset: 'ring', spacing_m: 3, count: 4 },
      transition_s: 4,
      assign: 'optimal',
    });
    expect(doc.formation.law).toBe('ismc'); // the form's document is not changed
  });
  it('passes at_s when given', () => {
    expect(formationRequest({ formation: { slots: [] } }, 2, 'ids', 12.5).at_s).toBe(12.5);
  });
});
