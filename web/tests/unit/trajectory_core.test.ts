// trajectoryFn (src/trajectory.ts) against core itself: the positions core's Trajectory gives
// for every trajectory type (tests/web/trajectory_samples.cpp, non-default parameters, the
// defaults, the missions the UI ships), within 1e-9 m per coordinate, for the trajectory as
// written and for core's effective one (every default filled in). The UI computes only
// positions, so core's v and a in the file are not compared. ctest web_unit sets
// SWARM_TRAJECTORY_SAMPLES after its fixture web_trajectory_samples wrote the file; without
// it (`npm test` by hand) the comparison is skipped, saying so.
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { TRAJECTORY_TYPES, type Vec3 } from '../../src/mission';
import { trajectoryFn } from '../../src/trajectory';

const TOL_M = 1e-9;

interface Sample {
  t_s: number;
  p_m: Vec3;
}

interface Case {
  name: string;
  type: string;
  duration_s: number;
  trajectory: unknown;
  effective: unknown;
  samples: Sample[];
}

interface Samples {
  types: string[];
  cases: Case[];
}

/** The largest coordinate difference of TS from C++ over a case's samples, described. */
function worstDifference(c: Case, which: 'trajectory' | 'effective'): { diff: number; text: string } {
  const f = trajectoryFn(c[which]);
  if (!f) return { diff: Infinity, text: `${c.name} (type ${c.type}, ${which}): trajectoryFn gave null` };
  let worst = { diff: -1, text: '' };
  for (const s of c.samples) {
    const p = f(s.t_s);
    for (let ax = 0; ax < 3; ++ax) {
      const diff = Math.abs(p[ax] - s.p_m[ax]);
      if (!(diff <= worst.diff)) {
        worst = {
          diff,
          text:
            `${c.name} (type ${c.type}, ${which}): at t = ${s.t_s} s, p_m[${'xyz'[ax]}] is ${p[ax]} in TS, ` +
            `${s.p_m[ax]} in C++: difference ${diff} m (tolerance ${TOL_M} m)`,
        };
      }
    }
  }
  return worst;
}

const samplesFile = process.env.SWARM_TRAJECTORY_SAMPLES;
const SKIP_REASON =
  'SWARM_TRAJECTORY_SAMPLES is not set: no C++ samples to compare with ' +
  '(ctest -R web_unit writes them first and sets it; docs/ui.md "Tests")';

describe('trajectoryFn against core (C++ samples)', () => {
  if (!samplesFile) {
    console.warn(`trajectory_core.test.ts skipped: ${SKIP_REASON}`);
    it.skip(`skipped: ${SKIP_REASON}`, () => {});
    return;
  }
  const data = JSON.parse(readFileSync(samplesFile, 'utf8')) as Samples;

  it("core's trajectory types are the UI's, each with a case", () => {
    expect([...data.types].sort()).toEqual([...TRAJECTORY_TYPES].sort());
    for (const type of data.types) expect(data.cases.some((c) => c.type === type), type).toBe(true);
  });

  for (const c of data.cases) {
    it(`${c.name} (${c.type}): ${c.samples.length} samples within ${TOL_M} m`, () => {
      expect(c.samples.length).toBeGreaterThan(100);
      for (const which of ['trajectory', 'effective'] as const) {
        const w = worstDifference(c, which);
        expect(w.diff, w.text).toBeLessThanOrEqual(TOL_M);
      }
    });
  }
});
