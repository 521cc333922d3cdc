// The Formation section of the mission form: the shape picker (none, a preset, custom
// slots), a preset's spacing, count or follower ids, angle and grid columns, the custom
// slots table, and the formation law and its gains. The document edits behind the picker,
// the ids and the slot rows are in missionedit.ts.

import { h } from './dom';
import { getAt } from './errorpath';
import { FormFields, isObj, type FormHost } from './formfields';
import {
  LAWS, PRESET_NAMES, formationSlots, gridDefaultColumns, presetDefaultAngle, presetTakesAngle,
  type JsonObject, type PresetName,
} from './mission';
import { addSlot, formationShape, setFollowerIds, setFormationShape, setSlotForm, slotIsPolar } from './missionedit';

export function formationSection(fl: FormFields, host: FormHost): HTMLElement {
  const f = isObj(host.doc.formation) ? host.doc.formation : undefined;
  const shapeSel = h(
    'select',
    { id: 'formation-shape' },
    h('option', { value: 'none' }, 'none (single quadrotor)'),
    ...PRESET_NAMES.map((p) => h('option', { value: p }, p === 'v' ? 'V' : p)),
    h('option', { value: 'custom' }, 'custom slots'),
  );
  shapeSel.value = formationShape(host.doc);
  shapeSel.addEventListener('change', () => {
    setFormationShape(host.doc, shapeSel.value);
    host.changed(true);
  });
  const fields: HTMLElement[] = [fl.wrap('/formation/preset', 'Shape', shapeSel)];
  const P = '/formation';
  if (f && typeof f.preset === 'string') {
    const preset = f.preset as PresetName;
    fields.push(fl.num('Spacing', `${P}/spacing_m`, { unit: 'm', placeholder: 2 }));
    const ids = idsField(fl, host);
    const count = fl.num('Followers', `${P}/count`, { int: true });
    if (Array.isArray(f.follower_ids)) count.querySelector('input')!.disabled = true;
    fields.push(count, ids);
    if (presetTakesAngle(preset)) fields.push(fl.deg(preset === 'v' ? 'Half-angle' : 'Angle', `${P}/angle_rad`, presetDefaultAngle(preset)));
    if (preset === 'grid') {
      const n = formationSlots(host.doc).length;
      fields.push(fl.num('Columns', `${P}/columns`, { int: true, placeholder: gridDefaultColumns(n), title: 'followers per row; default ceil(sqrt(followers))' }));
    }
  } else if (f) {
    fields.push(slotsEditor(fl, host));
  }
  if (f) {
    fields.push(
      fl.select('Formation law', `${P}/law`, LAWS, { defaultValue: 'ismc' }),
      h(
        'details',
        { class: 'sub' },
        h('summary', {}, 'Formation-law gains'),
        h(
          'div',
          { class: 'sub-body', 'data-path': `${P}/gains` },
          fl.num('k_f', `${P}/gains/k_f_1_s`, { unit: '1/s', placeholder: 1 }),
          fl.num('L', `${P}/gains/L_m_s`, { unit: 'm/s', placeholder: 0.2 }),
          fl.num('delta_f', `${P}/gains/delta_f`, { placeholder: 0.05 }),
          fl.num('Leader filter tau', `${P}/gains/leader_filter_tau_s`, { unit: 's', placeholder: 0.1 }),
          h('div', { class: 'field-error', hidden: true }),
        ),
      ),
    );
  }
  return fl.section('Formation', '/formation', ...fields);
}

function idsField(fl: FormFields, host: FormHost): HTMLElement {
  const path = '/formation/follower_ids';
  const cur = getAt(host.doc, path);
  const input = h('input', {
    type: 'text',
    placeholder: 'e.g. 11, 12, 13 (instead of a count)',
    value: Array.isArray(cur) ? cur.join(', ') : '',
  });
  input.addEventListener('change', () => {
    setFollowerIds(host.doc, input.value);
    host.changed(true);
  });
  return fl.wrap(path, 'Follower ids', input);
}

function slotsEditor(fl: FormFields, host: FormHost): HTMLElement {
  const path = '/formation/slots';
  const slots: JsonObject[] = Array.isArray(host.doc.formation.slots) ? host.doc.formation.slots : [];
  const rows = slots.map((s, i) => {
    const p = `${path}/${i}`;
    const polar = slotIsPolar(s);
    const form = h('select', { 'aria-label': 'slot form' }, h('option', { value: 'polar' }, 'distance + angle'), h('option', { value: 'offset' }, 'offset x, y'));
    form.value = polar ? 'polar' : 'offset';
    form.addEventListener('change', () => {
      setSlotForm(s, form.value === 'polar' ? 'polar' : 'offset');
      host.changed(true);
    });
    const geom = polar
      ? [fl.num('Distance', `${p}/distance_m`, { unit: 'm' }), fl.deg('Angle', `${p}/angle_rad`)]
      : [fl.vec('Offset', `${p}/offset_m`, [0, 0], 'm', Array.isArray(s.offset_m) && s.offset_m.length === 3 ? 3 : 2)];
    return h(
      'div',
      { class: 'row slot-row', 'data-path': p },
      fl.num('Id', `${p}/id`, { int: true }),
      fl.wrap(`${p}/form`, 'Form', form),
      ...geom,
      fl.num('dz', `${p}/dz_m`, { unit: 'm', placeholder: 0 }),
      h(
        'details',
        { class: 'sub inline-details' },
        h('summary', {}, 'start'),
        fl.vec('Start', `${p}/start_m`, []),
      ),
      h(
        'button',
        {
          class: 'small',
          title: 'remove slot',
          onclick: () => {
            slots.splice(i, 1);
            host.changed(true);
          },
        },
        '✕',
      ),
      h('div', { class: 'field-error', hidden: true }),
    );
  });
  const add = h(
    'button',
    {
      class: 'small',
      id: 'add-slot',
      onclick: () => {
        addSlot(host.doc);
        host.changed(true);
      },
    },
    '+ slot',
  );
  return h('div', { class: 'table', 'data-path': path }, h('div', { class: 'field-error', hidden: true }), ...rows, add);
}
