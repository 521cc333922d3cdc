// Error path -> editor field mapping and JSON pointer helpers (RFC 6901).
import { describe, expect, it } from 'vitest';
import { bestField, getAt, joinPointer, parseErrorBody, setAt, splitPointer } from '../../src/errorpath';

const fields = [
  '/name', '/duration_s', '/formation', '/formation/slots/0', '/formation/slots/0/id',
  '/formation/slots/1', '/formation/slots/1/id', '/formation/slots/1/angle_rad', '/trajectory/type',
  '/trajectory/waypoints', '/wind/gusts/stddev_m_s',
];

describe('bestField', () => {
  it('an exact field wins', () => {
    expect(bestField('/formation/slots/1/id', fields)).toBe('/formation/slots/1/id');
    expect(bestField('/formation/slots/1/angle_rad', fields)).toBe('/formation/slots/1/angle_rad');
  });
  it('otherwise the longest prefix on segment boundaries', () => {
    expect(bestField('/formation/slots/1/offset_m/2', fields)).toBe('/formation/slots/1');
    expect(bestField('/formation/count', fields)).toBe('/formation');
    expect(bestField('/trajectory/waypoints/3/t_s', fields)).toBe('/trajectory/waypoints');
    expect(bestField('/formation/slots/10/id', fields)).toBe('/formation');
  });
  it('the root and unknown sections map to nothing', () => {
    expect(bestField('', fields)).toBeNull();
    expect(bestField('/uncertainty/seed', fields)).toBeNull();
    expect(bestField('/wind/gusts/speed', fields)).toBeNull();
  });
  it('unescapes ~0 and ~1', () => {
    expect(splitPointer('/a~1b/c~0d')).toEqual(['a/b', 'c~d']);
    expect(joinPointer(['a/b', 'c~d', 3])).toBe('/a~1b/c~0d/3');
    expect(bestField('/a~1b/x', ['/a~1b'])).toBe('/a~1b');
  });
});

describe('getAt / setAt', () => {
  it('reads and writes nested values, creating containers', () => {
    const d: Record<string, unknown> = { a: { b: [1, 2] } };
    expect(getAt(d, '/a/b/1')).toBe(2);
    expect(getAt(d, '/a/x/y')).toBeUndefined();
    setAt(d, '/a/b/1', 5);
    setAt(d, '/w/gusts/seed', 7);
    setAt(d, '/v/0', 1);
    expect(d).toEqual({ a: { b: [1, 5] }, w: { gusts: { seed: 7 } }, v: [1] });
    setAt(d, '/a/b/0', undefined);
    setAt(d, '/w', undefined);
    expect(d).toEqual({ a: { b: [5] }, v: [1] });
  });
});

describe('parseErrorBody', () => {
  it('reads the API error shape', () => {
    expect(parseErrorBody({ error: { code: 'duplicate_id', message: 'm', path: '/formation/slots/1/id' } }))
      .toEqual({ code: 'duplicate_id', message: 'm', path: '/formation/slots/1/id' });
    expect(parseErrorBody('x')).toBeNull();
  });
});
