// "Change formation" on the live view of a running mission: the editor's formation form
// (formationform.ts) over a copy of the mission's document, a transition time, the slot
// assignment (optimal or by id) and an optional mission time, posted to
// POST /missions/{id}/formation (docs/api.md). Shows the 202 answer (revision, when, the
// assignment) or the error next to the field its path names (docs/api.md "Errors").

import { ApiError, postJson } from './api';
import { clear, fmt, h } from './dom';
import { bestField, parseErrorBody } from './errorpath';
import { formationSection } from './formationform';
import { FormFields, errorHolder, hideError, isObj, showFieldError, type FormHost } from './formfields';
import { deepCopy, type JsonObject } from './mission';

// eslint-disable-next-line @typescript-eslint/no-explicit-any
type Any = any;

/** One revision of a mission (a 202 answer or an entry of the mission's `revisions`), in words. */
export function revisionText(r: JsonObject): string {
  const n = (v: unknown) => (typeof v === 'number' && Number.isFinite(v) ? v.toFixed(1) : '–');
  const f = isObj(r.formation) ? r.formation : {};
  const shape = typeof f.preset === 'string' ? f.preset : Array.isArray(f.slots) ? `${f.slots.length} slots` : 'formation';
  return `Formation revision ${r.revision ?? '–'}: ${shape} from t = ${n(r.at_s)} s over ${n(r.transition_s)} s (${r.assign ?? 'optimal'})`;
}

/** Keys of a mission's formation that hold for the whole mission, not per change. */
const MISSION_WIDE = ['law', 'frame', 'gains'];

/** The request body (docs/api.md "Change the formation in flight"): the form's formation
 *  without the mission-wide keys the editor's form also carries. */
export function formationRequest(doc: JsonObject, transitionS: number, assign: string, atS: number | null): JsonObject {
  const formation = deepCopy(isObj(doc.formation) ? doc.formation : {}) as JsonObject;
  for (const k of MISSION_WIDE) delete formation[k];
  const body: JsonObject = { formation, transition_s: transitionS, assign };
  if (atS !== null) body.at_s = atS;
  return body;
}

export class FormationChange {
  readonly el: HTMLElement;
  private form: HTMLElement;
  private result: HTMLElement;
  private transition: HTMLInputElement;
  private assign: HTMLSelectElement;
  private at: HTMLInputElement;
  private submitBtn: HTMLButtonElement;
  private missionId: string | null = null;
  private doc: JsonObject = {};
  private fields: FormFields;
  private host: FormHost;

  constructor() {
    const self = this;
    this.host = {
      get doc() {
        return self.doc;
      },
      changed: (structural) => {
        if (structural) this.renderForm();
      },
      touch: (path) => {
        const f = this.form.querySelector<HTMLElement>(`[data-path="${CSS.escape(path)}"]`);
        const holder = f ? errorHolder(f) : null;
        if (holder) hideError(holder);
      },
    };
    this.fields = new FormFields(this.host);
    this.form = h('div', { class: 'fc-form' });
    this.transition = h('input', { type: 'number', id: 'fc-transition', min: '0', step: 'any', value: '4' });
    this.assign = h('select', { id: 'fc-assign' }, h('option', { value: 'optimal' }, 'optimal (shortest total move)'), h('option', { value: 'ids' }, 'by id'));
    this.at = h('input', { type: 'number', id: 'fc-at', min: '0', step: 'any', placeholder: 'now' });
    this.submitBtn = h('button', { class: 'primary', id: 'fc-submit', onclick: () => void this.submit() }, 'Change formation');
    this.result = h('div', { id: 'fc-result', class: 'small-text' });
    this.el = h(
      'details',
      { class: 'formation-change', id: 'formation-change', hidden: true },
      h('summary', {}, 'Change formation'),
      this.form,
      h(
        'div',
        { class: 'fc-bar' },
        h('label', { class: 'inline', 'data-path': '/transition_s' }, 'Transition ', this.transition, ' s'),
        h('label', { class: 'inline', 'data-path': '/assign' }, 'Assign ', this.assign),
        h('label', { class: 'inline', 'data-path': '/at_s' }, 'At mission time ', this.at, ' s'),
        this.submitBtn,
      ),
      this.result,
    );
  }

  /** Shown for a running mission only; `doc` is its document (the form starts from it). */
  setMission(id: string | null, doc: JsonObject | null, status: string): void {
    const running = status === 'running';
    this.el.hidden = !running || !doc;
    if (!running || !doc) return;
    if (id === this.missionId) return;
    this.missionId = id;
    this.doc = deepCopy(doc);
    if (!isObj(this.doc.formation)) this.doc.formation = { preset: 'line', spacing_m: 2, count: 2 };
    this.result.replaceChildren();
    this.renderForm();
  }

  private renderForm(): void {
    clear(this.form);
    this.form.append(formationSection(this.fields, this.host));
    // The editor's form uses the same ids: keep this copy's unique.
    this.form.querySelectorAll<HTMLElement>('[id]').forEach((e) => (e.id = `fc-${e.id}`));
  }

  private showError(path: string | undefined, code: string, message: string): void {
    const text = `${message}${code ? ` (${code})` : ''}`;
    const els = Array.from(this.el.querySelectorAll<HTMLElement>('[data-path]'));
    const target = path ? bestField(path, els.map((e) => e.dataset.path!)) : null;
    const el = target !== null ? els.filter((e) => e.dataset.path === target).pop() : undefined;
    const holder = el ? errorHolder(el) : null;
    if (holder) showFieldError(holder, text, path);
    this.result.replaceChildren(h('div', { class: 'error-box', id: 'fc-error', 'data-path': path ?? '', 'data-code': code }, path ? `${path}: ${text}` : text));
  }

  private async submit(): Promise<void> {
    if (!this.missionId) return;
    this.el.querySelectorAll<HTMLElement>('.field-error').forEach(hideError);
    this.el.querySelectorAll('.has-error').forEach((e) => e.classList.remove('has-error'));
    const tr = Number(this.transition.value);
    const at = this.at.value.trim() === '' ? null : Number(this.at.value);
    const body = formationRequest(this.doc, tr, this.assign.value, at);
    this.submitBtn.disabled = true;
    this.result.textContent = 'sending…';
    try {
      const r = await postJson<Any>(`/missions/${encodeURIComponent(this.missionId)}/formation`, body);
      const a: Any[] = Array.isArray(r.assignment) ? r.assignment : [];
      this.result.replaceChildren(
        h(
          'div',
          { class: 'ok-box', id: 'fc-accepted', 'data-revision': String(r.revision ?? '') },
          `Accepted: revision ${r.revision ?? '–'}, from ${fmt(r.at_s, 1)} s over ${fmt(r.transition_s, 1)} s, assignment ${r.assign ?? ''}` +
            (a.length ? ` (${a.length} agents)` : ''),
        ),
        a.length
          ? h('div', { class: 'mono small-text', id: 'fc-assignment' }, a.map((x) => `${x.id}: (${(x.offset_m ?? []).map((v: number) => fmt(v, 2)).join(', ')})`).join(' · '))
          : '',
      );
    } catch (e) {
      if (e instanceof ApiError) {
        if (e.status === 409) this.showError('', e.code, `Not running: ${e.message}`);
        else this.showError(e.path, e.code, e.message);
      } else {
        const b = parseErrorBody((e as Any)?.body);
        this.showError('', b?.code ?? 'network', `Could not send: ${(e as Error).message ?? String(e)}`);
      }
    } finally {
      this.submitBtn.disabled = false;
    }
  }
}
