// The Trajectory section of the mission form: the type picker with the parameters of that
// type, and the waypoint table for `waypoints`. The type switch and a new waypoint are
// document edits of missionedit.ts.

import { h } from './dom';
import { FormFields, isObj, type FormHost } from './formfields';
import { TRAJECTORY_TYPES, type JsonObject, type TrajectoryType } from './mission';
import { addWaypoint, setTrajectoryType } from './missionedit';

export function trajectorySection(fl: FormFields, host: FormHost): HTMLElement {
  const t = isObj(host.doc.trajectory) ? host.doc.trajectory : {};
  const type = String(t.type ?? '');
  const fields: HTMLElement[] = [
    fl.select('Type', '/trajectory/type', TRAJECTORY_TYPES, {
      onChange: (v) => {
        setTrajectoryType(host.doc, v as TrajectoryType);
        host.changed(true);
      },
    }),
  ];
  const P = '/trajectory';
  const center = () => fl.vec('Center', `${P}/center_m`, [0, 0, 0]);
  const radius = () => fl.num('Radius', `${P}/radius_m`, { unit: 'm', placeholder: 3 });
  const rate = () => fl.num('Angular rate', `${P}/angular_rate_rad_s`, { unit: 'rad/s', placeholder: 1 });
  switch (type) {
    case 'spiral':
      fields.push(center(), radius(), rate(), fl.num('Climb rate', `${P}/climb_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }));
      break;
    case 's_path':
      fields.push(
        center(),
        fl.num('Forward rate', `${P}/forward_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }),
        radius(),
        rate(),
        fl.num('Climb rate', `${P}/climb_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }),
      );
      break;
    case 'line':
      fields.push(fl.vec('Start', `${P}/start_m`, [0, 0, 0]), fl.vec('Velocity', `${P}/velocity_m_s`, [0, 0, 0], 'm/s'));
      break;
    case 'circle':
    case 'figure_eight':
      fields.push(center(), radius(), rate());
      break;
    case 'hover':
      fields.push(center());
      break;
    case 'waypoints':
      fields.push(waypointsEditor(fl, host));
      break;
  }
  return fl.section('Trajectory (leader path)', '/trajectory', ...fields);
}

function waypointsEditor(fl: FormFields, host: FormHost): HTMLElement {
  const path = '/trajectory/waypoints';
  const wps: JsonObject[] = Array.isArray(host.doc.trajectory.waypoints) ? host.doc.trajectory.waypoints : [];
  const rows = wps.map((_w, i) => {
    const row = h(
      'div',
      { class: 'row', 'data-path': `${path}/${i}` },
      fl.num('t', `${path}/${i}/t_s`, { unit: 's' }),
      fl.vec('p', `${path}/${i}/p_m`, [0, 0, 0]),
      h(
        'button',
        {
          class: 'small',
          title: 'remove waypoint',
          onclick: () => {
            wps.splice(i, 1);
            host.changed(true);
          },
        },
        '✕',
      ),
      h('div', { class: 'field-error', hidden: true }),
    );
    return row;
  });
  const add = h(
    'button',
    {
      class: 'small',
      id: 'add-waypoint',
      onclick: () => {
        addWaypoint(host.doc);
        host.changed(true);
      },
    },
    '+ waypoint',
  );
  return h(
    'div',
    { class: 'table', 'data-path': path },
    h('div', { class: 'field-error', hidden: true }),
    ...rows,
    add,
  );
}
