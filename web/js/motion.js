// Motion requests: plan (the preview, approach included, in the plots and the 3D view), execute,
// and open a recorded motion into the plots. "Planned: ..." describes the request in the editor
// and nothing else: it goes while a request is under way, when a plan fails, and on an edit.

import { api } from './api.js';
import { show_error, clear_error, hide_banner } from './errors.js';
import { rows_named, field_named } from './words.js';
import { static_dataset } from './telemetry.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const FIELD_INPUTS = { velocity: 'velocity-input', allowance: 'allowance-input', increment: 'increment-input', joint_acceleration_limit: 'accel-input' };

function f(v, d) { return Number.isFinite(v) ? v.toFixed(d) : '?'; }

export class MotionPanel {
  constructor(app) {
    this.app = app;
    this.last_plan = null;
    $('plan-button').addEventListener('click', () => this.plan());
    $('execute-button').addEventListener('click', () => this.execute());
  }

  info(state, text, duration = '') {
    const el = $('plan-info');
    el.dataset.state = state;
    el.dataset.duration = String(duration);
    el.textContent = text;
  }

  /** The editor changed: a plan shown is no longer the plan of what the editor holds. */
  edited() {
    if (this.last_plan) {
      this.last_plan = null;
      this.info('outdated', 'The request changed since the last plan: Plan again to see it.');
      if (this.app.view.path_meta?.source === 'plan') this.app.view.set_path([], [], { source: 'none' });
      if (this.app.plots.static?.label === 'plan') this.app.to_live();
    }
  }

  request_or_error() {
    clear_error($('motion-error'));
    clear_error($('editor-error'));
    this.app.editor.mark_rows([]);
    try { return this.app.editor.request(); } catch (e) {
      show_error($('editor-error'), 'Motion request', e);
      if (e.row >= 0) this.app.editor.mark_rows([e.row]);
      e.input?.focus();
      return null;
    }
  }

  show_request_error(context, e) {
    show_error($('motion-error'), context, e);
    const d = e.details ?? {};
    const i = d.index ?? d.waypoint ?? d.waypoint_index;
    const rows = Number.isInteger(i) ? [i] : rows_named(e.message);
    this.app.editor.mark_rows(rows);
    const field = FIELD_INPUTS[field_named(e.message)];
    if (field) $(field).setAttribute('aria-invalid', 'true');
  }

  plan_text(p, verb = 'Planned') {
    const approach = p.approach_duration_s > 0 ? ` (+ ${f(p.approach_duration_s, 2)} s approach at up to ${f(p.approach_peak_speed_m_s, 3)} m/s)` : '';
    const incs = Array.isArray(p.increments) ? `, increments ${p.increments.join(' / ')}` : '';
    return `${verb}: ${f(p.planned_duration_s, 2)} s${approach}, path ${f(p.path_length_m, 3)} m, ${p.samples ?? '?'} samples${incs}.`;
  }

  async plan() {
    const req = this.request_or_error();
    if (!req) return;
    this.last_plan = null;
    this.info('busy', 'Planning…');
    this.app.planning = true;
    this.app.update_controls();
    try {
      const p = await api.plan(req);
      this.last_plan = p;
      this.info('ok', this.plan_text(p), p.planned_duration_s ?? '');
      this.show_preview(p.preview);
      hide_banner();
    } catch (e) {
      this.info('failed', 'Not planned: see the message above.');
      this.app.view.set_path([], [], { source: 'none' });
      if (this.app.plots.static?.label === 'plan') this.app.to_live();
      this.show_request_error('Plan', e);
    } finally {
      this.app.planning = false;
      this.app.update_controls();
    }
  }

  show_preview(pv) {
    if (!pv || !Array.isArray(pv.t) || !Array.isArray(pv.x)) { this.app.view.set_path([], [], { source: 'none' }); return; }
    const ap = pv.approach && Array.isArray(pv.approach.t) && Array.isArray(pv.approach.x) ? pv.approach : { t: [], x: [], q: [] };
    this.app.view.set_path(pv.x, ap.x, { source: 'plan' });
    const n = this.app.telemetry.L.n;
    // The approach (t <= 0) first, then the motion from t = 0 (without repeating the joint sample at 0).
    const rows = [];
    const add = (part, skip_first) => {
      const count = Math.min(part.t.length, part.x.length);
      for (let i = skip_first ? 1 : 0; i < count; i++) rows.push({ t: part.t[i], x: part.x[i], q: Array.isArray(part.q) ? part.q[i] : null });
    };
    add(ap, false);
    add(pv, rows.length > 0 && pv.t[0] <= rows[rows.length - 1].t);
    const none = new Array(n).fill(NaN), nox = [NaN, NaN, NaN];
    // A plan is reference only: the measured columns stay empty (NaN), so nothing measured is drawn.
    const ds = static_dataset(n, (i) => ({ t: rows[i].t, q: none, q_ref: rows[i].q ?? none, x: nox, x_ref: rows[i].x }), rows.length, 'plan');
    this.app.plots.set_static(ds);
    this.app.show_paused();
    const el = $('plot-source');
    el.textContent = 'plan preview'; el.dataset.source = 'plan';
    this.app.show_timebase();
  }

  async execute() {
    const req = this.request_or_error();
    if (!req) return;
    const btn = $('execute-button');
    btn.disabled = true;
    this.info('busy', 'Planning and starting…');
    try {
      await this.app.ensure_lock();
      const res = await api.execute(req);
      this.last_plan = res;
      this.info('ok', this.plan_text(res, `Started ${res.id}`), res.planned_duration_s ?? '');
      this.app.jog.forget();
      this.app.to_live();
      this.app.running.begin(res.id);
      hide_banner();
      this.app.history.refresh();
    } catch (e) {
      this.info('failed', 'Not started: see the message above.');
      this.show_request_error('Execute', e);
    } finally {
      this.app.update_controls();
    }
  }

  open_record(id, csv) {
    const n = this.app.telemetry.L.n, c = csv.cols;
    const need = ['t', 'x', 'y', 'z'];
    for (const k of need) if (!c[k]) throw new Error(`The record has no "${k}" column.`);
    const col = (name, i) => c[`${name}_${i + 1}`];
    const stride = Math.max(1, Math.ceil(csv.rows / 6000));
    const count = Math.floor((csv.rows - 1) / stride) + 1;
    const q = [], qr = [], u = [];
    const has_u = Boolean(col('u', 0));
    // Motion time as in a plan: 0 where the motion proper begins (phase 1), the approach before it.
    let t0 = 0;
    if (c.phase) { const k = c.phase.findIndex((v) => v !== 0); if (k > 0) t0 = c.t[k]; }
    const ds = static_dataset(n, (k) => {
      const i = k * stride;
      for (let j = 0; j < n; j++) { q[j] = col('q', j)?.[i] ?? NaN; qr[j] = col('q_ref', j)?.[i] ?? q[j]; u[j] = col('u', j)?.[i] ?? NaN; }
      const x = [c.x[i], c.y[i], c.z[i]];
      const xr = c.x_ref ? [c.x_ref[i], c.y_ref[i], c.z_ref[i]] : x;
      return { t: c.t[i] - t0, q, q_ref: qr, x, x_ref: xr, u: has_u ? u : null };
    }, count, 'record');
    this.app.plots.set_static(ds);
    this.app.show_paused();
    const el = $('plot-source');
    el.textContent = `record ${id}`; el.dataset.source = 'record';
    this.app.show_timebase(id);
    const pts = [];
    for (let k = 0; k < count; k++) { const i = k * stride; pts.push([c.x[i], c.y[i], c.z[i]]); }
    this.app.view.set_trail(pts);
  }
}
