// The mission editor: presets, a form over the mission document (every control bound to a
// JSON pointer), previews of the slots and the path, and the JSON that will be sent,
// editable. The document is the single source of truth: the form writes into it, the JSON
// text is regenerated from it, and editing the text re-renders the form. Server
// validation errors land next to the control whose pointer matches (errorpath.ts).
// This module is the DOM wiring: layout, document <-> views, errors, submission; the form's
// sections are missionform.ts (with formationform.ts, trajectoryform.ts), its controls
// formfields.ts, and the document edits behind them missionedit.ts.

import { ApiError, submitMission, type MissionSummary } from './api';
import { h, clear, debounce } from './dom';
import { bestField, parseErrorBody } from './errorpath';
import { FormFields, errorHolder, hideError, showFieldError, type FormHost } from './formfields';
import { MISSION_PRESETS, deepCopy, geometryWarnings, presetMission, type JsonObject } from './mission';
import { parseMissionText } from './missionedit';
import { missionForm } from './missionform';
import { drawPath, drawSlots } from './preview';
import { prettyJson } from './json';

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
  /** What the form's controls see of the editor: the document and two callbacks. */
  private readonly host: FormHost;
  private readonly fields: FormFields;

  constructor(
    root: HTMLElement,
    private readonly onSubmitted: (m: MissionSummary) => void,
  ) {
    this.el = root;
    const editor = this;
    this.host = {
      get doc() {
        return editor.doc;
      },
      changed: (structural) => this.changed(structural),
      touch: (path) => this.touch(path),
    };
    this.fields = new FormFields(this.host);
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
    const r = parseMissionText(this.json.value);
    this.json.classList.toggle('invalid', 'error' in r && r.syntax);
    this.jsonNote.textContent = 'error' in r ? r.error : '';
    if ('error' in r) return;
    this.doc = r.doc;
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

  // ---- the form -----------------------------------------------------------------------

  private touch(path: string): void {
    const f = this.form.querySelector<HTMLElement>(`[data-path="${CSS.escape(path)}"]`);
    const holder = f ? errorHolder(f) : null;
    if (holder) hideError(holder);
  }

  private renderForm(): void {
    clear(this.form);
    this.form.append(...missionForm(this.fields, this.host));
    // The root section keeps no data-path so that "" errors go to the global box.
    this.form.querySelector('fieldset')!.removeAttribute('data-path');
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
        showFieldError(holder, text, path);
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
