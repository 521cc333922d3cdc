// The mission editor: presets, a form over the mission document (every control bound to a
// JSON pointer), previews of the slots and the path, and the JSON that will be sent,
// editable. The document is the single source of truth: the form writes into it, the JSON
// text is regenerated from it, and editing the text re-renders the form. Server
// validation errors land next to the control whose pointer matches (errorpath.ts).

import { ApiError, submitMission, type MissionSummary } from './api';
import { h, clear, debounce } from './dom';
import { bestField, getAt, parseErrorBody, setAt } from './errorpath';
import {
  CONTROLLERS, GAIN_SETS, LAWS, LEADER_LOSS, MISSION_PRESETS, PRESET_NAMES, SWITCHINGS, TRAJECTORY_TYPES, WIND_MODELS,
  defaultTrajectory, deepCopy, explicitSlots, formationSlots, geometryWarnings, gridDefaultColumns, presetFormation, presetMission,
  presetTakesAngle, presetDefaultAngle, tidy, type JsonObject, type PresetName, type TrajectoryType,
} from './mission';
import { drawPath, drawSlots } from './preview';
import { prettyJson } from './json';

const DEG = 180 / Math.PI;

interface NumOpts {
  unit?: string;
  placeholder?: string | number;
  int?: boolean;
  step?: string;
  title?: string;
}

function isObj(v: unknown): v is JsonObject {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

function parseNum(s: string): number | undefined {
  if (s.trim() === '') return undefined;
  const v = Number(s);
  return Number.isFinite(v) ? v : NaN;
}

export class Editor {
  doc: JsonObject = presetMission('paper1');
  readonly el: HTMLElement;
  private form!: HTMLElement;
  private json!: HTMLTextAreaElement;
  private jsonNote!: HTMLElement;
  private globalErr!: HTMLElement;
  private slotCanvas!: HTMLCanvasElement;
  private pathCanvas!: HTMLCanvasElement;
  private hints!: HTMLElement;
  private submitBtn!: HTMLButtonElement;
  private presetSel!: HTMLSelectElement;
  private redrawPreviews = debounce(() => this.drawPreviews(), 60);

  constructor(
    root: HTMLElement,
    private readonly onSubmitted: (m: MissionSummary) => void,
  ) {
    this.el = root;
    this.build();
    this.load(this.doc, 'paper1');
  }

  private build(): void {
    this.presetSel = h(
      'select',
      { id: 'preset-select', 'aria-label': 'mission preset' },
      ...MISSION_PRESETS.map((p) => h('option', { value: p.key }, p.label)),
      h('option', { value: '' }, '(edited)'),
    );
    this.presetSel.addEventListener('change', () => {
      if (this.presetSel.value) this.load(presetMission(this.presetSel.value), this.presetSel.value);
    });
    this.form = h('div', { class: 'form', id: 'mission-form' });
    this.json = h('textarea', { id: 'mission-json', spellcheck: 'false', 'aria-label': 'mission JSON' });
    this.json.addEventListener('input', debounce(() => this.fromJsonText(), 250));
    this.jsonNote = h('div', { class: 'json-note', id: 'json-note' });
    this.globalErr = h('div', { class: 'error-box', id: 'submit-error', hidden: true });
    this.slotCanvas = h('canvas', { class: 'preview', id: 'slot-preview', 'aria-label': 'formation slots, top-down' });
    this.pathCanvas = h('canvas', { class: 'preview tall', id: 'path-preview', 'aria-label': 'leader path, top-down' });
    this.hints = h('div', { class: 'hints', id: 'geometry-hints' });
    this.submitBtn = h('button', { class: 'primary', id: 'submit-mission', onclick: () => void this.submit() }, 'Submit mission');
    const side = h(
      'div',
      { class: 'editor-side' },
      h('h3', {}, 'Formation (top-down, leader frame)'),
      this.slotCanvas,
      this.hints,
      h('h3', {}, 'Leader path (top-down) and height'),
      this.pathCanvas,
      h('h3', {}, 'The JSON that will be sent'),
      this.json,
      this.jsonNote,
      this.globalErr,
      h('div', { class: 'actions' }, this.submitBtn, h('span', { class: 'submit-status', id: 'submit-status' })),
    );
    clear(this.el);
    this.el.append(
      h('div', { class: 'editor-top' }, h('label', { class: 'inline' }, 'Preset ', this.presetSel)),
      h('div', { class: 'editor-grid' }, this.form, side),
    );
    window.addEventListener('resize', () => this.redrawPreviews());
  }

  /** Replaces the document and re-renders everything. */
  load(doc: JsonObject, presetKey = ''): void {
    this.doc = deepCopy(doc);
    this.presetSel.value = presetKey;
    this.clearErrors();
    this.renderForm();
    this.writeJson();
    this.drawPreviews();
  }

  /** The mission text as it will be sent. */
  text(): string {
    return this.json.value;
  }

  // ---- document <-> views -------------------------------------------------------------

  private changed(structural = false): void {
    this.presetSel.value = '';
    if (structural) this.renderForm();
    this.writeJson();
    this.redrawPreviews();
  }

  private writeJson(): void {
    this.json.value = prettyJson(this.doc);
    this.json.classList.remove('invalid');
    this.jsonNote.textContent = '';
  }

  private fromJsonText(): void {
    let v: unknown;
    try {
      v = JSON.parse(this.json.value);
    } catch (e) {
      this.json.classList.add('invalid');
      this.jsonNote.textContent = `JSON syntax: ${(e as Error).message}`;
      return;
    }
    this.json.classList.remove('invalid');
    this.jsonNote.textContent = isObj(v) ? '' : 'A mission is a JSON object.';
    if (!isObj(v)) return;
    this.doc = v;
    this.presetSel.value = '';
    this.renderForm();
    this.drawPreviews();
  }

  private drawPreviews(): void {
    drawSlots(this.slotCanvas, this.doc);
    drawPath(this.pathCanvas, this.doc);
    const w = geometryWarnings(this.doc);
    this.hints.textContent = w.length ? `Note: ${w.join('; ')} (the server will reject this).` : '';
  }

  // ---- field builders -----------------------------------------------------------------

  private wrap(path: string, label: string, control: HTMLElement, cls = ''): HTMLElement {
    return h(
      'div',
      { class: `field ${cls}`.trim(), 'data-path': path },
      h('label', {}, h('span', { class: 'lbl' }, label), control),
      h('div', { class: 'field-error', hidden: true }),
    );
  }

  private touch(path: string): void {
    const f = this.form.querySelector<HTMLElement>(`[data-path="${CSS.escape(path)}"]`);
    const holder = f ? errorHolder(f) : null;
    if (holder) hideError(holder);
  }

  private num(label: string, path: string, o: NumOpts = {}): HTMLElement {
    const cur = getAt(this.doc, path);
    const input = h('input', {
      type: 'number',
      step: o.step ?? (o.int ? '1' : 'any'),
      value: typeof cur === 'number' ? String(cur) : '',
      placeholder: o.placeholder !== undefined ? String(o.placeholder) : '',
      title: o.title,
    });
    input.addEventListener('input', () => {
      const v = parseNum(input.value);
      if (Number.isNaN(v)) return;
      setAt(this.doc, path, v);
      this.touch(path);
      this.changed();
    });
    return this.wrap(path, o.unit ? `${label} [${o.unit}]` : label, input);
  }

  /** An angle shown in degrees, stored in radians. */
  private deg(label: string, path: string, defaultRad?: number): HTMLElement {
    const cur = getAt(this.doc, path);
    const input = h('input', {
      type: 'number',
      step: 'any',
      value: typeof cur === 'number' ? String(+(cur * DEG).toFixed(6)) : '',
      placeholder: defaultRad !== undefined ? String(+(defaultRad * DEG).toFixed(4)) : '',
    });
    input.addEventListener('input', () => {
      const v = parseNum(input.value);
      if (Number.isNaN(v)) return;
      setAt(this.doc, path, v === undefined ? undefined : v / DEG);
      this.touch(path);
      this.changed();
    });
    return this.wrap(path, `${label} [°]`, input);
  }

  private text_(label: string, path: string, placeholder = '', multiline = false): HTMLElement {
    const cur = getAt(this.doc, path);
    const input = multiline
      ? h('textarea', { rows: 2, placeholder })
      : h('input', { type: 'text', placeholder, value: typeof cur === 'string' ? cur : '' });
    if (multiline) (input as HTMLTextAreaElement).value = typeof cur === 'string' ? cur : '';
    input.addEventListener('input', () => {
      const v = (input as HTMLInputElement).value;
      setAt(this.doc, path, v === '' ? undefined : v);
      this.touch(path);
      this.changed();
    });
    return this.wrap(path, label, input);
  }

  private select(
    label: string,
    path: string,
    options: readonly string[],
    o: { defaultValue?: string; onChange?: (v: string) => void } = {},
  ): HTMLElement {
    const cur = getAt(this.doc, path);
    const sel = h(
      'select',
      {},
      ...(o.defaultValue !== undefined ? [h('option', { value: '' }, `(default: ${o.defaultValue})`)] : []),
      ...options.map((v) => h('option', { value: v }, v)),
    );
    sel.value = typeof cur === 'string' && options.includes(cur) ? cur : o.defaultValue !== undefined ? '' : options[0];
    if (typeof cur === 'string' && !options.includes(cur)) {
      sel.append(h('option', { value: cur }, cur));
      sel.value = cur;
    }
    sel.addEventListener('change', () => {
      this.touch(path);
      if (o.onChange) {
        o.onChange(sel.value);
        return;
      }
      setAt(this.doc, path, sel.value === '' ? undefined : sel.value);
      this.changed();
    });
    return this.wrap(path, label, sel);
  }

  private vec(label: string, path: string, placeholder: number[] = [], unit = 'm', size = 3): HTMLElement {
    const cur = getAt(this.doc, path);
    const inputs: HTMLInputElement[] = [];
    const box = h('span', { class: 'vec' });
    const names = ['x', 'y', 'z'];
    for (let i = 0; i < size; ++i) {
      const input = h('input', {
        type: 'number',
        step: 'any',
        'data-path': `${path}/${i}`,
        'aria-label': `${label} ${names[i]}`,
        value: Array.isArray(cur) && typeof cur[i] === 'number' ? String(cur[i]) : '',
        placeholder: placeholder[i] !== undefined ? `${names[i]} ${placeholder[i]}` : names[i],
      });
      inputs.push(input);
      box.append(input);
    }
    const update = () => {
      const vals = inputs.map((x) => parseNum(x.value));
      if (vals.some((v) => Number.isNaN(v))) return;
      if (vals.every((v) => v === undefined)) setAt(this.doc, path, undefined);
      else setAt(this.doc, path, vals.map((v, i) => v ?? placeholder[i] ?? 0));
      this.touch(path);
      this.changed();
    };
    inputs.forEach((x) => x.addEventListener('input', update));
    return this.wrap(path, `${label} [${unit}]`, box, 'vec-field');
  }

  private section(title: string, path: string, ...children: HTMLElement[]): HTMLElement {
    return h(
      'fieldset',
      { 'data-path': path, class: 'section' },
      h('legend', {}, title),
      h('div', { class: 'field-error', hidden: true }),
      ...children,
    );
  }

  // ---- the form -----------------------------------------------------------------------

  private renderForm(): void {
    const d = this.doc;
    clear(this.form);
    this.form.append(
      this.section(
        'Mission',
        '',
        this.text_('Name', '/name', 'mission'),
        this.text_('Description', '/description', '', true),
        this.num('Duration', '/duration_s', { unit: 's' }),
        this.num('Steady from', '/steady_from_s', { unit: 's', placeholder: `${(Number(d.duration_s) || 0) / 2} (half)` }),
      ),
      this.section(
        'Leader',
        '/leader',
        this.num('Id', '/leader/id', { int: true, placeholder: 0 }),
        this.vec('Start', '/leader/start_m', [0, 0, 0]),
      ),
      this.trajectorySection(),
      this.formationSection(),
      this.section(
        'Controller',
        '/controller',
        this.select('Type', '/controller/type', CONTROLLERS, { defaultValue: 'ntstsmc' }),
        this.select('Switching function', '/controller/switching', SWITCHINGS, { defaultValue: 'sat' }),
        this.select('Gain set', '/controller/gains', GAIN_SETS, { defaultValue: 'tuned' }),
        this.num('Gain scale', '/controller/gain_scale', { placeholder: 1 }),
      ),
      this.windSection(),
      this.section(
        'Uncertainty',
        '/uncertainty',
        this.num('Mass fraction', '/uncertainty/mass_fraction', { placeholder: 0 }),
        this.num('Inertia fraction', '/uncertainty/inertia_fraction', { placeholder: 0 }),
        this.num('Seed', '/uncertainty/seed', { int: true, placeholder: 1 }),
      ),
      this.section(
        'Leader loss',
        '/on_leader_loss',
        this.select('On leader loss', '/on_leader_loss', LEADER_LOSS, { defaultValue: 'hover' }),
      ),
    );
    // The root section keeps no data-path so that "" errors go to the global box.
    this.form.querySelector('fieldset')!.removeAttribute('data-path');
  }

  private trajectorySection(): HTMLElement {
    const t = isObj(this.doc.trajectory) ? this.doc.trajectory : {};
    const type = String(t.type ?? '');
    const fields: HTMLElement[] = [
      this.select('Type', '/trajectory/type', TRAJECTORY_TYPES, {
        onChange: (v) => {
          const prev = isObj(this.doc.trajectory) ? this.doc.trajectory : {};
          const next = defaultTrajectory(v as TrajectoryType);
          if (Array.isArray(prev.center_m) && 'center_m' in next) next.center_m = prev.center_m;
          this.doc.trajectory = next;
          this.changed(true);
        },
      }),
    ];
    const P = '/trajectory';
    const center = () => this.vec('Center', `${P}/center_m`, [0, 0, 0]);
    const radius = () => this.num('Radius', `${P}/radius_m`, { unit: 'm', placeholder: 3 });
    const rate = () => this.num('Angular rate', `${P}/angular_rate_rad_s`, { unit: 'rad/s', placeholder: 1 });
    switch (type) {
      case 'spiral':
        fields.push(center(), radius(), rate(), this.num('Climb rate', `${P}/climb_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }));
        break;
      case 's_path':
        fields.push(
          center(),
          this.num('Forward rate', `${P}/forward_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }),
          radius(),
          rate(),
          this.num('Climb rate', `${P}/climb_rate_m_s`, { unit: 'm/s', placeholder: 0.25 }),
        );
        break;
      case 'line':
        fields.push(this.vec('Start', `${P}/start_m`, [0, 0, 0]), this.vec('Velocity', `${P}/velocity_m_s`, [0, 0, 0], 'm/s'));
        break;
      case 'circle':
      case 'figure_eight':
        fields.push(center(), radius(), rate());
        break;
      case 'hover':
        fields.push(center());
        break;
      case 'waypoints':
        fields.push(this.waypointsEditor());
        break;
    }
    return this.section('Trajectory (leader path)', '/trajectory', ...fields);
  }

  private waypointsEditor(): HTMLElement {
    const path = '/trajectory/waypoints';
    const wps: JsonObject[] = Array.isArray(this.doc.trajectory.waypoints) ? this.doc.trajectory.waypoints : [];
    const rows = wps.map((_w, i) => {
      const row = h(
        'div',
        { class: 'row', 'data-path': `${path}/${i}` },
        this.num('t', `${path}/${i}/t_s`, { unit: 's' }),
        this.vec('p', `${path}/${i}/p_m`, [0, 0, 0]),
        h(
          'button',
          {
            class: 'small',
            title: 'remove waypoint',
            onclick: () => {
              wps.splice(i, 1);
              this.changed(true);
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
          const last = wps[wps.length - 1];
          const t = last && typeof last.t_s === 'number' ? last.t_s + 5 : 0;
          const p = last && Array.isArray(last.p_m) ? [...last.p_m] : [0, 0, 1];
          if (!Array.isArray(this.doc.trajectory.waypoints)) this.doc.trajectory.waypoints = [];
          this.doc.trajectory.waypoints.push({ t_s: t, p_m: p });
          this.changed(true);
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

  private formationSection(): HTMLElement {
    const f = isObj(this.doc.formation) ? this.doc.formation : undefined;
    const shape = !f ? 'none' : typeof f.preset === 'string' ? f.preset : 'custom';
    const shapeSel = h(
      'select',
      { id: 'formation-shape' },
      h('option', { value: 'none' }, 'none (single quadrotor)'),
      ...PRESET_NAMES.map((p) => h('option', { value: p }, p === 'v' ? 'V' : p)),
      h('option', { value: 'custom' }, 'custom slots'),
    );
    shapeSel.value = shape;
    shapeSel.addEventListener('change', () => this.setShape(shapeSel.value));
    const fields: HTMLElement[] = [this.wrap('/formation/preset', 'Shape', shapeSel)];
    const P = '/formation';
    if (f && typeof f.preset === 'string') {
      const preset = f.preset as PresetName;
      fields.push(this.num('Spacing', `${P}/spacing_m`, { unit: 'm', placeholder: 2 }));
      const ids = this.idsField();
      const count = this.num('Followers', `${P}/count`, { int: true });
      if (Array.isArray(f.follower_ids)) count.querySelector('input')!.disabled = true;
      fields.push(count, ids);
      if (presetTakesAngle(preset)) fields.push(this.deg(preset === 'v' ? 'Half-angle' : 'Angle', `${P}/angle_rad`, presetDefaultAngle(preset)));
      if (preset === 'grid') {
        const n = formationSlots(this.doc).length;
        fields.push(this.num('Columns', `${P}/columns`, { int: true, placeholder: gridDefaultColumns(n), title: 'followers per row; default ceil(sqrt(followers))' }));
      }
    } else if (f) {
      fields.push(this.slotsEditor());
    }
    if (f) {
      fields.push(
        this.select('Formation law', `${P}/law`, LAWS, { defaultValue: 'ismc' }),
        h(
          'details',
          { class: 'sub' },
          h('summary', {}, 'Formation-law gains'),
          h(
            'div',
            { class: 'sub-body', 'data-path': `${P}/gains` },
            this.num('k_f', `${P}/gains/k_f_1_s`, { unit: '1/s', placeholder: 1 }),
            this.num('L', `${P}/gains/L_m_s`, { unit: 'm/s', placeholder: 0.2 }),
            this.num('delta_f', `${P}/gains/delta_f`, { placeholder: 0.05 }),
            this.num('Leader filter tau', `${P}/gains/leader_filter_tau_s`, { unit: 's', placeholder: 0.1 }),
            h('div', { class: 'field-error', hidden: true }),
          ),
        ),
      );
    }
    return this.section('Formation', '/formation', ...fields);
  }

  private idsField(): HTMLElement {
    const path = '/formation/follower_ids';
    const cur = getAt(this.doc, path);
    const input = h('input', {
      type: 'text',
      placeholder: 'e.g. 11, 12, 13 (instead of a count)',
      value: Array.isArray(cur) ? cur.join(', ') : '',
    });
    input.addEventListener('change', () => {
      const f = this.doc.formation;
      const s = input.value.trim();
      if (s === '') {
        const n = Array.isArray(f.follower_ids) ? f.follower_ids.length : 2;
        delete f.follower_ids;
        f.count = n || 2;
      } else {
        f.follower_ids = s.split(/[\s,;]+/).filter(Boolean).map((x) => (/^-?\d+(\.\d+)?$/.test(x) ? Number(x) : x));
        delete f.count;
      }
      this.changed(true);
    });
    return this.wrap(path, 'Follower ids', input);
  }

  private setShape(shape: string): void {
    const prev = isObj(this.doc.formation) ? this.doc.formation : undefined;
    if (shape === 'none') delete this.doc.formation;
    else if (shape === 'custom') {
      const slots = prev ? explicitSlots(this.doc, 'polar') : explicitSlots({ formation: { preset: 'triangle', count: 2 } }, 'polar');
      const f: JsonObject = {};
      if (prev?.law) f.law = prev.law;
      if (prev?.gains) f.gains = prev.gains;
      if (prev?.frame) f.frame = prev.frame;
      f.slots = slots;
      this.doc.formation = f;
    } else {
      const count = prev ? formationSlots(this.doc).length || 2 : 2;
      const base = prev && typeof prev.preset === 'string' ? prev : { law: prev?.law, gains: prev?.gains, frame: prev?.frame, count };
      const f = presetFormation(shape as PresetName, base);
      if (!f.law) delete f.law;
      if (!f.gains) delete f.gains;
      if (!f.frame) delete f.frame;
      this.doc.formation = f;
    }
    this.changed(true);
  }

  private slotsEditor(): HTMLElement {
    const path = '/formation/slots';
    const slots: JsonObject[] = Array.isArray(this.doc.formation.slots) ? this.doc.formation.slots : [];
    const rows = slots.map((s, i) => {
      const p = `${path}/${i}`;
      const polar = !Array.isArray(s.offset_m) && ('distance_m' in s || 'angle_rad' in s || !('offset_m' in s));
      const form = h('select', { 'aria-label': 'slot form' }, h('option', { value: 'polar' }, 'distance + angle'), h('option', { value: 'offset' }, 'offset x, y'));
      form.value = polar ? 'polar' : 'offset';
      form.addEventListener('change', () => {
        const geo = formationSlots({ formation: { slots: [s] } })[0];
        const [x, y] = geo ? geo.offset : [2, 0];
        const three = Array.isArray(s.offset_m) && s.offset_m.length === 3;
        delete s.distance_m;
        delete s.angle_rad;
        delete s.offset_m;
        if (three && geo && geo.dz !== 0) s.dz_m = geo.dz;
        if (form.value === 'polar') {
          s.distance_m = tidy(Math.hypot(x, y));
          s.angle_rad = tidy(Math.atan2(y, x));
        } else s.offset_m = [tidy(x), tidy(y)];
        this.changed(true);
      });
      const geom = polar
        ? [this.num('Distance', `${p}/distance_m`, { unit: 'm' }), this.deg('Angle', `${p}/angle_rad`)]
        : [this.vec('Offset', `${p}/offset_m`, [0, 0], 'm', Array.isArray(s.offset_m) && s.offset_m.length === 3 ? 3 : 2)];
      return h(
        'div',
        { class: 'row slot-row', 'data-path': p },
        this.num('Id', `${p}/id`, { int: true }),
        this.wrap(`${p}/form`, 'Form', form),
        ...geom,
        this.num('dz', `${p}/dz_m`, { unit: 'm', placeholder: 0 }),
        h(
          'details',
          { class: 'sub inline-details' },
          h('summary', {}, 'start'),
          this.vec('Start', `${p}/start_m`, []),
        ),
        h(
          'button',
          {
            class: 'small',
            title: 'remove slot',
            onclick: () => {
              slots.splice(i, 1);
              this.changed(true);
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
          const ids = [Number(this.doc.leader?.id ?? 0), ...slots.map((s) => Number(s.id))].filter(Number.isFinite);
          const id = Math.max(...ids) + 1;
          const k = slots.length;
          if (!Array.isArray(this.doc.formation.slots)) this.doc.formation.slots = [];
          this.doc.formation.slots.push({ id, distance_m: 2 * (1 + Math.floor(k / 6)), angle_rad: ((k % 6) * Math.PI) / 3 + Math.PI / 3 });
          this.changed(true);
        },
      },
      '+ slot',
    );
    return h('div', { class: 'table', 'data-path': path }, h('div', { class: 'field-error', hidden: true }), ...rows, add);
  }

  private windSection(): HTMLElement {
    const P = '/wind';
    return this.section(
      'Wind',
      P,
      this.select('Model', `${P}/model`, WIND_MODELS, { defaultValue: 'drag' }),
      this.num('Amplitude', `${P}/amplitude_m_s`, { unit: 'm/s', placeholder: 0.5 }),
      this.num('Frequency', `${P}/frequency_rad_s`, { unit: 'rad/s', placeholder: 0.1 }),
      this.deg('Phase', `${P}/phase_rad`, -Math.PI),
      this.num('ρ·Cd·A', `${P}/rho_cd_a_kg_m`, { unit: 'kg/m', placeholder: 0.1225 }),
      h(
        'details',
        { class: 'sub', open: isObj(this.doc.wind?.gusts) },
        h('summary', {}, 'Gusts'),
        h(
          'div',
          { class: 'sub-body', 'data-path': `${P}/gusts` },
          this.num('Std dev', `${P}/gusts/stddev_m_s`, { unit: 'm/s', placeholder: 0 }),
          this.num('Correlation time', `${P}/gusts/tau_s`, { unit: 's', placeholder: 2 }),
          this.num('Seed', `${P}/gusts/seed`, { int: true, placeholder: 1 }),
          h('div', { class: 'field-error', hidden: true }),
        ),
      ),
    );
  }

  // ---- errors and submission ----------------------------------------------------------

  clearErrors(): void {
    this.el.querySelectorAll<HTMLElement>('.field-error').forEach(hideError);
    this.el.querySelectorAll('.has-error').forEach((e) => e.classList.remove('has-error'));
    this.globalErr.hidden = true;
    this.globalErr.textContent = '';
  }

  /** Shows an error next to the field its pointer names; returns that field's pointer. */
  showError(path: string | undefined, code: string, message: string): string | null {
    const els = Array.from(this.form.querySelectorAll<HTMLElement>('[data-path]'));
    const target = path !== undefined ? bestField(path, els.map((e) => e.dataset.path!)) : null;
    const text = `${message}${code ? ` (${code})` : ''}`;
    if (target !== null) {
      const el = els.filter((e) => e.dataset.path === target).pop()!;
      const holder = errorHolder(el);
      if (holder) {
        const box = holder.querySelector<HTMLElement>(':scope > .field-error')!;
        box.textContent = text;
        box.hidden = false;
        box.dataset.errorPath = path ?? '';
        holder.classList.add('has-error');
        // Open collapsed parents so the message is visible.
        for (let p: HTMLElement | null = holder; p; p = p.parentElement) if (p instanceof HTMLDetailsElement) p.open = true;
        holder.scrollIntoView({ block: 'center', behavior: 'smooth' });
        return target;
      }
    }
    this.globalErr.hidden = false;
    this.globalErr.textContent = path !== undefined && path !== '' ? `${path}: ${text}` : text;
    return null;
  }

  private status(msg: string): void {
    this.el.querySelector('#submit-status')!.textContent = msg;
  }

  async submit(): Promise<void> {
    this.clearErrors();
    const text = this.json.value;
    try {
      JSON.parse(text);
    } catch (e) {
      this.showError('', 'invalid_json', `JSON syntax: ${(e as Error).message}`);
      return;
    }
    this.submitBtn.disabled = true;
    this.status('submitting…');
    try {
      const m = await submitMission(text);
      this.status(`submitted ${m.id ?? ''}`);
      this.onSubmitted(m);
    } catch (e) {
      this.status('');
      if (e instanceof ApiError) {
        if (e.status === 409) this.showError('', e.code, `The swarm is not ready: ${e.message}`);
        else if (e.status === 401) this.showError('', e.code, `Not authorized: ${e.message}`);
        else this.showError(e.path, e.code, e.message);
      } else {
        const b = parseErrorBody(e);
        this.showError('', b?.code ?? 'network', `Could not submit: ${(e as Error).message ?? String(e)}`);
      }
    } finally {
      this.submitBtn.disabled = false;
    }
  }
}

/** The element (self or ancestor) that owns a direct .field-error child. */
function errorHolder(el: HTMLElement): HTMLElement | null {
  for (let p: HTMLElement | null = el; p; p = p.parentElement) {
    if (p.querySelector(':scope > .field-error')) return p;
  }
  return null;
}

function hideError(el: HTMLElement): void {
  const box = el.classList.contains('field-error') ? el : el.querySelector<HTMLElement>(':scope > .field-error');
  if (!box) return;
  box.hidden = true;
  box.textContent = '';
  (box.parentElement as HTMLElement | null)?.classList.remove('has-error');
}
