// The motion running now, whoever started it: its planned path in the 3D view (GET /motions/{id}
// has `path` while it runs) and its progress from the server's `progress` events, for every viewer.
// After it ends the panel says how it ended; a new motion replaces it at once.

import { api } from './api.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const FINAL = { motion_done: 'done', stopped: 'stopped', estop: 'estop', fault: 'fault', watchdog: 'stopped' };

function pct(p) { return `${Math.floor(p * 100)} %`; }

export class Running {
  constructor(app) {
    this.app = app;
    this.id = null;
    this.status = null;     // running | done | stopped | estop | fault | failed
    this.source = null;     // request | live
    this.mode = null;
    this.progress = 0;
    this.info = null;       // the motion object
  }

  on_event(ev) {
    if (ev.event === 'motion_started' && ev.motion_id) { this.begin(ev.motion_id); return; }
    if (ev.event === 'progress' && ev.motion_id) {
      if (ev.motion_id !== this.id) this.begin(ev.motion_id);
      if (this.status === 'running' && Number.isFinite(ev.progress)) { this.progress = Math.max(this.progress, ev.progress); this.render(); }
      return;
    }
    const end = FINAL[ev.event];
    if (end && this.status === 'running' && (!ev.motion_id || ev.motion_id === this.id)) this.finish(end);
  }

  /** From each state poll: a motion this page has not heard of (the page opened while it ran). */
  on_state(st) {
    if (st.motion_id && st.motion_id !== this.id) this.begin(st.motion_id);
    else if (!st.motion_id && this.status === 'running' && this.id) this.refresh_final();
  }

  async begin(id) {
    if (this.id === id && this.info) return;
    const first = this.id !== id;
    this.id = id;
    if (first) { this.status = 'running'; this.progress = 0; this.source = null; this.mode = null; this.info = null; this.render(); }
    try {
      const m = await api.motion(id);
      if (this.id !== id) return;
      this.info = m;
      this.source = m.source ?? null;
      this.mode = m.mode ?? null;
      if (Number.isFinite(m.progress)) this.progress = Math.max(this.progress, m.progress);
      if (m.status && m.status !== 'running' && m.status !== 'queued') this.status = m.status;
      // The motion may have ended while its path was fetched: the label says how it stands now.
      if (Array.isArray(m.path) && m.path.length > 1) this.app.view.set_path(m.path, [], { source: 'running', id, status: this.status });
      this.app.show_waypoints();
      this.render();
      this.app.update_controls();
    } catch { /* the events still drive the progress */ }
  }

  async refresh_final() {
    try {
      const m = await api.motion(this.id);
      if (m.status && m.status !== 'running' && m.status !== 'queued') this.finish(m.status);
    } catch (e) {
      if (e.status === 404) this.finish('lost'); // a restarted server does not know it: how it ended is unknown
    }
  }

  finish(status) {
    this.status = status;
    if (status === 'done') this.progress = 1;
    this.render();
    this.app.view.path_status?.(this.id, status);
    this.app.show_waypoints();
    this.app.update_controls();
  }

  render() {
    const bar = $('motion-progress'), text = $('motion-progress-text'), now = $('motion-now');
    bar.value = this.progress;
    bar.dataset.motionId = this.id ?? '';
    text.dataset.motionId = this.id ?? '';
    text.dataset.status = this.status ?? '';
    if (!this.id) { text.textContent = '–'; return; }
    const live = this.source === 'live';
    text.textContent = this.status === 'running' ? `${this.id}: ${live ? 'jogging' : pct(this.progress)}` : `${this.id}: ${this.status}`;
    const m = this.info ?? {};
    const what = live ? 'jog session (live increments)' : `${this.mode ?? ''} motion${m.source === 'request' ? ' (planned request)' : ''}`;
    const planned = !live && Number.isFinite(m.planned_duration_s) ? `, planned ${m.planned_duration_s.toFixed(2)} s` : '';
    const length = Number.isFinite(m.path_length_m) ? `, path ${m.path_length_m.toFixed(3)} m` : '';
    now.textContent = this.status === 'running'
      ? `Running: ${this.id}, ${what}${planned}${length}.`
      : this.status === 'lost' ? `No motion running. How ${this.id} ended is not known: the server no longer has it (it restarted).`
        : `No motion running. Last: ${this.id}, ${what}, ${this.status}.`;
  }
}
