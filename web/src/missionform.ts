// The mission form: its sections in order (mission, leader, trajectory, formation, safety,
// formation events, controller, wind, uncertainty, leader loss), built from the controls of
// formfields.ts; `events` are summarised, not edited (they are kept, and edited in the JSON);
// the trajectory and formation sections are in their own modules. Rendering only: the editor
// (editor.ts) owns the document and re-renders the form when it changes structurally.

import { h } from './dom';
import { FormFields, isObj, type FormHost } from './formfields';
import { formationSection } from './formationform';
import {
  AVOIDANCE_DEFAULTS, CONTROLLERS, DEFAULT_MIN_SEPARATION_M, GAIN_SETS, LEADER_LOSS, SWITCHINGS, WIND_MODELS, eventCount, type JsonObject,
} from './mission';
import { trajectorySection } from './trajectoryform';

/** The sections of the form for host.doc, in order; the first is the root section. */
export function missionForm(fl: FormFields, host: FormHost): HTMLElement[] {
  const d = host.doc;
  return [
    fl.section(
      'Mission',
      '',
      fl.text('Name', '/name', 'mission'),
      fl.text('Description', '/description', '', true),
      fl.num('Duration', '/duration_s', { unit: 's' }),
      fl.num('Steady from', '/steady_from_s', { unit: 's', placeholder: `${(Number(d.duration_s) || 0) / 2} (half)` }),
    ),
    fl.section(
      'Leader',
      '/leader',
      fl.num('Id', '/leader/id', { int: true, placeholder: 0 }),
      fl.vec('Start', '/leader/start_m', [0, 0, 0]),
    ),
    trajectorySection(fl, host),
    formationSection(fl, host),
    safetySection(fl),
    fl.section('Formation events', '/events', h('p', { class: 'note', id: 'events-summary' }, eventsSummary(d))),
    fl.section(
      'Controller',
      '/controller',
      fl.select('Type', '/controller/type', CONTROLLERS, { defaultValue: 'ntstsmc' }),
      fl.select('Switching function', '/controller/switching', SWITCHINGS, { defaultValue: 'sat' }),
      fl.select('Gain set', '/controller/gains', GAIN_SETS, { defaultValue: 'tuned' }),
      fl.num('Gain scale', '/controller/gain_scale', { placeholder: 1 }),
    ),
    windSection(fl, host),
    fl.section(
      'Uncertainty',
      '/uncertainty',
      fl.num('Mass fraction', '/uncertainty/mass_fraction', { placeholder: 0 }),
      fl.num('Inertia fraction', '/uncertainty/inertia_fraction', { placeholder: 0 }),
      fl.num('Seed', '/uncertainty/seed', { int: true, placeholder: 1 }),
    ),
    fl.section(
      'Leader loss',
      '/on_leader_loss',
      fl.select('On leader loss', '/on_leader_loss', LEADER_LOSS, { defaultValue: 'hover' }),
    ),
  ];
}

/** min_separation_m, the collision avoidance filter and the geofence (docs/missions.md "safety"). */
function safetySection(fl: FormFields): HTMLElement {
  const A = '/safety/avoidance';
  const G = '/safety/geofence';
  return fl.section(
    'Safety',
    '/safety',
    fl.num('Min separation', '/safety/min_separation_m', {
      unit: 'm',
      placeholder: DEFAULT_MIN_SEPARATION_M,
      title: 'minimum distance between slots, start points and agents along every formation change',
    }),
    fl.bool('Collision avoidance', `${A}/enabled`, false, {
      title: 'each agent corrects its command to keep min separation to its neighbours (docs/MATH.md §11)',
    }),
    fl.num('Neighbour radius', `${A}/radius_m`, { unit: 'm', placeholder: AVOIDANCE_DEFAULTS.radius_m }),
    fl.num('Max neighbours', `${A}/max_neighbors`, { int: true, placeholder: AVOIDANCE_DEFAULTS.max_neighbors }),
    fl.vec('Geofence min', `${G}/min_m`),
    fl.vec('Geofence max', `${G}/max_m`),
  );
}

function windSection(fl: FormFields, host: FormHost): HTMLElement {
  const P = '/wind';
  return fl.section(
    'Wind',
    P,
    fl.select('Model', `${P}/model`, WIND_MODELS, { defaultValue: 'drag' }),
    fl.num('Amplitude', `${P}/amplitude_m_s`, { unit: 'm/s', placeholder: 0.5 }),
    fl.num('Frequency', `${P}/frequency_rad_s`, { unit: 'rad/s', placeholder: 0.1 }),
    fl.deg('Phase', `${P}/phase_rad`, -Math.PI),
    fl.num('ρ·Cd·A', `${P}/rho_cd_a_kg_m`, { unit: 'kg/m', placeholder: 0.1225 }),
    h(
      'details',
      { class: 'sub', open: isObj(host.doc.wind?.gusts) },
      h('summary', {}, 'Gusts'),
      h(
        'div',
        { class: 'sub-body', 'data-path': `${P}/gusts` },
        fl.num('Std dev', `${P}/gusts/stddev_m_s`, { unit: 'm/s', placeholder: 0 }),
        fl.num('Correlation time', `${P}/gusts/tau_s`, { unit: 's', placeholder: 2 }),
        fl.num('Seed', `${P}/gusts/seed`, { int: true, placeholder: 1 }),
        h('div', { class: 'field-error', hidden: true }),
      ),
    ),
  );
}

/** One line about the mission's timed formation changes (docs/missions.md "events"). */
export function eventsSummary(m: JsonObject): string {
  const n = eventCount(m);
  if (n === 0) return 'No formation events (timed formation changes go in "events" in the JSON).';
  const at = (m.events as unknown[]).slice(0, 5).map((e) => (isObj(e) && typeof e.at_s === 'number' ? `${e.at_s}` : '?'));
  if (n > 5) at.push('…');
  return `${n} formation event${n === 1 ? '' : 's'} at t = ${at.join(', ')} s; edit them in the JSON (they are kept as they are).`;
}
