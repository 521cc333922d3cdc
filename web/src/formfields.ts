// The mission form's controls: each one bound to a JSON pointer into the mission document
// (number, angle in degrees, text, select, boolean, vector, section), with the hidden .field-error box
// that shows a server validation error for that pointer, and the helpers that find and hide
// those boxes. The controls write into the document and tell their host; they know nothing
// about which sections exist (missionform.ts) or where the errors come from (editor.ts).

import { h } from './dom';
import { getAt, setAt } from './errorpath';
import type { JsonObject } from './mission';

const DEG = 180 / Math.PI;

/** What a control needs from the editor: the current document and two callbacks. */
export interface FormHost {
  /** The mission document (replaced on load, so read it every time). */
  readonly doc: JsonObject;
  /** The document changed; structural: the form must be re-rendered. */
  changed(structural?: boolean): void;
  /** Hides the error shown on the field of this pointer (the user is editing it). */
  touch(path: string): void;
}

export interface NumOpts {
  unit?: string;
  placeholder?: string | number;
  int?: boolean;
  step?: string;
  title?: string;
}

export function isObj(v: unknown): v is JsonObject {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

function parseNum(s: string): number | undefined {
  if (s.trim() === '') return undefined;
  const v = Number(s);
  return Number.isFinite(v) ? v : NaN;
}

/** Builds controls bound to pointers of host.doc. */
export class FormFields {
  constructor(private readonly host: FormHost) {}

  private get doc(): JsonObject {
    return this.host.doc;
  }

  private changed(structural = false): void {
    this.host.changed(structural);
  }

  private touch(path: string): void {
    this.host.touch(path);
  }

  wrap(path: string, label: string, control: HTMLElement, cls = ''): HTMLElement {
    return h(
      'div',
      { class: `field ${cls}`.trim(), 'data-path': path },
      h('label', {}, h('span', { class: 'lbl' }, label), control),
      h('div', { class: 'field-error', hidden: true }),
    );
  }

  num(label: string, path: string, o: NumOpts = {}): HTMLElement {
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
  deg(label: string, path: string, defaultRad?: number): HTMLElement {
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

  text(label: string, path: string, placeholder = '', multiline = false): HTMLElement {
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

  select(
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

  /** A boolean as a select: the default (the key absent), on (true) or off (false). */
  bool(label: string, path: string, defaultValue: boolean, o: { title?: string } = {}): HTMLElement {
    const cur = getAt(this.doc, path);
    const sel = h(
      'select',
      { title: o.title },
      h('option', { value: '' }, `(default: ${defaultValue ? 'on' : 'off'})`),
      h('option', { value: 'on' }, 'on'),
      h('option', { value: 'off' }, 'off'),
    );
    sel.value = cur === true ? 'on' : cur === false ? 'off' : '';
    sel.addEventListener('change', () => {
      this.touch(path);
      setAt(this.doc, path, sel.value === '' ? undefined : sel.value === 'on');
      this.changed();
    });
    return this.wrap(path, label, sel);
  }

  vec(label: string, path: string, placeholder: number[] = [], unit = 'm', size = 3): HTMLElement {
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

  section(title: string, path: string, ...children: HTMLElement[]): HTMLElement {
    return h(
      'fieldset',
      { 'data-path': path, class: 'section' },
      h('legend', {}, title),
      h('div', { class: 'field-error', hidden: true }),
      ...children,
    );
  }
}

/** The element (self or ancestor) that owns a direct .field-error child. */
export function errorHolder(el: HTMLElement): HTMLElement | null {
  for (let p: HTMLElement | null = el; p; p = p.parentElement) {
    if (p.querySelector(':scope > .field-error')) return p;
  }
  return null;
}

/** Shows `text` in the `.field-error` box of `holder` (see errorHolder), for the error's `path`. */
export function showFieldError(holder: HTMLElement, text: string, path: string | undefined): void {
  const box = holder.querySelector<HTMLElement>(':scope > .field-error')!;
  box.textContent = text;
  box.hidden = false;
  box.dataset.errorPath = path ?? '';
  holder.classList.add('has-error');
}

export function hideError(el: HTMLElement): void {
  const box = el.classList.contains('field-error') ? el : el.querySelector<HTMLElement>(':scope > .field-error');
  if (!box) return;
  box.hidden = true;
  box.textContent = '';
  (box.parentElement as HTMLElement | null)?.classList.remove('has-error');
}
