// Motion requests: plan (preview in the plots and the 3D view), execute, follow the progress,
// and open a recorded motion into the plots.

import { api } from './api.js';
import { show_error, clear_error, hide_banner } from './errors.js';
import { static_dataset } from './telemetry.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const REMEMBERED = 20;

function remember(map, key, value) {
  map.set(key, value);
  if (map.size > REMEMBERED) map.delete(map.keys().next().value);
}

export class MotionPanel {
  constructor(app) {
    this.app = app;
    this.motion = null;       // the motion this page started: {id, planned_duration_s, t0, started, status}
    this.last_plan = null;
    this.started = new Map(); // motion id -> telemetry t of its motion_started event
    this.ended = new Map();   // motion id -> 'done' | 'stopped', for events that beat the POST answer
    $('plan-button').addEventListener('click', () => this.plan());
    $('execute-button').addEventListener('click', () => this.execute());
  }

  /** Stream events about motions. */
  on_event(ev) {
    const m = this.motion;
    const t = this.app.telemetry.latest?.t ?? null;
    switch (ev.event) {
      case 'motion_started':
        // The event may come before the answer to POST /motions: remember when each one started.
        remember(this.started, ev.motion_id, t);
        if (m && (ev.motion_id === m.id || !m.started)) { m.started = true; m.t0 = t; }
        break;
      case 'motion_done':
      case 'stopped': {
        const status = ev.event === 'motion_done' ? 'done' : 'stopped';
        if (ev.motion_id) remember(this.ended, ev.motion_id, status);
        if (m && (!ev.motion_id || ev.motion_id === m.id)) this.finish_motion(status);
        break;
      }
      case 'estop':
      case 'fault':
        if (m) this.finish_motion(ev.event);
        break;
      default: break;
    }
  }

  finish_motion(status) {
    const m = this.motion;
    if (!m) return;
    m.status = status;
    const bar = $('motion-progress');
    if (status === 'done') bar.value = 1;
    $('motion-progress-text').textContent = `${m.id}: ${status}`;
    this.motion = null;
  }

  request_or_error() {
    const err = $('motion-error');
    clear_error(err);
    this.app.editor.mark_row(-1);
    try { return this.app.editor.request(); } catch (e) { show_error($('editor-error'), 'Motion request', e); return null; }
  }

  show_request_error(context, e) {
    show_error($('motion-error'), context, e);
    const d = e.details ?? {};
    const i = d.index ?? d.waypoint ?? d.waypoint_index;
    if (Number.isInteger(i)) this.app.editor.mark_row(i);
  }

  async plan() {
    const req = this.request_or_error();
    if (!req) return;
    clear_error($('editor-error'));
    const btn = $('plan-button');
    btn.disabled = true;
    try {
      const p = await api.plan(req);
      this.last_plan = p;
      const info = $('plan-info');
      const approach = p.approach_duration_s > 0 ? ` (+ ${p.approach_duration_s.toFixed(2)} s approach)` : '';
      const incs = Array.isArray(p.increments) ? `, increments ${p.increments.join(' / ')}` : '';
      info.textContent = `Planned: ${p.planned_duration_s?.toFixed?.(2) ?? '?'} s${approach}, path ${p.path_length_m?.toFixed?.(3) ?? '?'} m, ${p.samples ?? '?'} samples${incs}.`;
      info.dataset.duration = String(p.planned_duration_s ?? '');
      this.show_preview(p.preview);
      hide_banner();
    } catch (e) {
      this.show_request_error('Plan', e);
    } finally {
      btn.disabled = this.app.role === 'observer';
    }
  }

  show_preview(pv) {
    if (!pv || !Array.isArray(pv.t) || !Array.isArray(pv.x)) { this.app.view.set_path([]); return; }
    this.app.view.set_path(pv.x);
    const n = this.app.telemetry.L.n;
    const count = Math.min(pv.t.length, pv.x.length);
    const q = Array.isArray(pv.q) && pv.q.length >= count ? pv.q : null;
    const zeros = new Array(n).fill(NaN);
    const ds = static_dataset(n, (i) => ({ t: pv.t[i], q: q ? q[i] : zeros, q_ref: q ? q[i] : zeros, x: pv.x[i], x_ref: pv.x[i] }), count, 'plan');
    this.app.plots.set_static(ds);
    this.app.show_paused();
    const el = $('plot-source');
    el.textContent = 'plan preview'; el.dataset.source = 'plan';
  }

  async execute() {
    const req = this.request_or_error();
    if (!req) return;
    clear_error($('editor-error'));
    const btn = $('execute-button');
    btn.disabled = true;
    try {
      await this.app.ensure_lock();
      if (req.mode === 'low') this.app.jog.keep_alive();
      const res = await api.execute(req);
      if (req.mode === 'low') this.app.jog.keep_alive();
      const seen = this.started.has(res.id);
      this.motion = { id: res.id, planned_duration_s: (res.planned_duration_s ?? this.last_plan?.planned_duration_s ?? 0) + (res.approach_duration_s ?? 0) || null,
        t0: seen ? this.started.get(res.id) : null, started: seen };
      $('motion-progress').value = 0;
      $('motion-progress-text').textContent = `${res.id}: starting`;
      if (this.ended.has(res.id)) this.finish_motion(this.ended.get(res.id));
      this.app.jog.forget();
      this.app.to_live();
      hide_banner();
      this.app.history.refresh();
    } catch (e) {
      this.show_request_error('Execute', e);
    } finally {
      btn.disabled = this.app.why_not_command() !== null;
    }
  }

  open_record(id, csv) {
    const n = this.app.telemetry.L.n, c = csv.cols;
    const need = ['t', 'x', 'y', 'z'];
    for (const k of need) if (!c[k]) throw new Error(`The record has no "${k}" column.`);
    const col = (name, i) => c[`${name}_${i + 1}`];
    const stride = Math.max(1, Math.ceil(csv.rows / 6000));
    const count = Math.floor((csv.rows - 1) / stride) + 1;
    const q = [], qr = [];
    const ds = static_dataset(n, (k) => {
      const i = k * stride;
      for (let j = 0; j < n; j++) { q[j] = col('q', j)?.[i] ?? NaN; qr[j] = col('q_ref', j)?.[i] ?? q[j]; }
      const x = [c.x[i], c.y[i], c.z[i]];
      const xr = c.x_ref ? [c.x_ref[i], c.y_ref[i], c.z_ref[i]] : x;
      return { t: c.t[i], q, q_ref: qr, x, x_ref: xr };
    }, count, 'record');
    this.app.plots.set_static(ds);
    this.app.show_paused();
    const el = $('plot-source');
    el.textContent = `record ${id}`; el.dataset.source = 'record';
    const pts = [];
    for (let k = 0; k < count; k++) { const i = k * stride; pts.push([c.x[i], c.y[i], c.z[i]]); }
    this.app.view.set_trail(pts);
  }

  update_progress(t) {
    const m = this.motion;
    if (!m || m.t0 === null || !(m.planned_duration_s > 0)) return;
    const p = Math.min(1, Math.max(0, (t - m.t0) / m.planned_duration_s));
    $('motion-progress').value = p;
    $('motion-progress-text').textContent = `${m.id}: ${(p * 100).toFixed(0)} %`;
  }
}
