// STOP, E-STOP and Reset, and the banner across the page while the controller is in E-STOP or
// fault: what happened, since when, and that Reset leaves it. Errors shown while it held are
// cleared once Reset succeeds.

import { api } from './api.js';
import { show_error, clear_error, clear_errors_since } from './errors.js';
import { clock } from './words.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const ESTOP_STREAM_WAIT_MS = 250;  // then E-STOP goes by POST too

export class Safety {
  constructor(app) {
    this.app = app;
    this.since = null;        // Date.now() when E-STOP or fault began, as this page saw it
    this.kind = null;         // 'estop' | 'fault' | null
    this.fault_message = '';
    this.stopped_motion = null;
    this.banner = $('safety-banner');
    $('stop-button').addEventListener('click', () => this.stop());
    $('estop-button').addEventListener('click', () => this.estop());
    $('reset-button').addEventListener('click', () => this.reset());
    $('banner-reset').addEventListener('click', () => this.reset());
  }

  get err() { return $('safety-error'); }

  /** The controller state changed (telemetry, poll or event). */
  on_controller(c) {
    const kind = c === 'estop' || c === 'fault' ? c : null;
    if (kind && this.kind !== kind) {
      this.since ??= Date.now();
      this.kind = kind;
      const r = this.app.running;
      if (r?.status === 'running') this.stopped_motion = r.id;
    } else if (!kind && c !== 'unknown') {
      this.kind = null;
      this.since = null;
      this.stopped_motion = null;
    }
    this.render();
  }

  /** Called before the running motion hears of the same event, so it still knows what ran. */
  on_event(ev) {
    if (ev.event !== 'estop' && ev.event !== 'fault') return;
    if (ev.event === 'fault') this.fault_message = ev.message ?? '';
    const r = this.app.running;
    if (ev.motion_id) this.stopped_motion = ev.motion_id;
    else if (r?.status === 'running' && this.kind === null) this.stopped_motion = r.id;
    this.render();
  }

  render() {
    const b = this.banner;
    // Only a live picture may claim E-STOP; when stale, the link banner says what is known.
    const show = this.kind !== null && this.app.link.live;
    document.body.dataset.safety = show ? this.kind : '';
    b.hidden = !show;
    if (!show) return;
    const at = this.since ? ` since ${clock(this.since)}` : '';
    const motion = this.stopped_motion ? ` Motion ${this.stopped_motion} was stopped.` : '';
    const who = this.app.role === 'observer' ? 'An operator must press Reset to leave it.' : 'Press Reset to leave it (it takes the lock if nobody holds it).';
    b.dataset.kind = this.kind;
    if (this.kind === 'estop') {
      b.querySelector('.banner-title').textContent = `E-STOP${at}.`;
      b.querySelector('.banner-text').textContent = `The servo commands are at zero: no motion, plan or jog runs until Reset.${motion} ${who}`;
    } else {
      const why = this.fault_message ? ` (${this.fault_message})` : '';
      b.querySelector('.banner-title').textContent = `Fault${at}.`;
      b.querySelector('.banner-text').textContent = `The controller stopped${why}: no motion, plan or jog runs until Reset.${motion} ${who}`;
    }
    const r = $('banner-reset');
    r.hidden = this.app.role === 'observer';
    r.disabled = $('reset-button').disabled;
  }

  async stop() {
    const err = this.err;
    clear_error(err);
    const app = this.app;
    app.jog.forget();
    if (app.link.logged_out) { app.need_login('STOP'); return; }
    if (app.role === 'observer') { show_error(err, 'STOP', new Error(app.why_not_command())); return; }
    try {
      try { await api.stop(); } catch (e) {
        if (e.status !== 409 || app.lock.holder !== null) throw e;
        await app.take_lock(); // nobody held the lock: take it and stop
        await api.stop();
      }
    } catch (e) { show_error(err, 'STOP', e); }
    app.poll_state();
  }

  async estop() {
    const err = this.err;
    clear_error(err);
    const app = this.app;
    app.jog.forget();
    app.estop_sent_ms = performance.now();
    if (app.link.logged_out) { app.need_login('E-STOP'); return; }
    if (app.role === 'observer') { show_error(err, 'E-STOP', new Error(app.why_not_command())); return; }
    // Over the open stream first: no new connection, no TLS handshake on the way to the
    // loop. Should the `estop` event not come back at once, POST it as well.
    if (app.stream.send({ type: 'estop' })) {
      const confirmed = await new Promise((resolve) => {
        const timer = setTimeout(() => { this.confirm = null; resolve(false); }, ESTOP_STREAM_WAIT_MS);
        this.confirm = () => { clearTimeout(timer); this.confirm = null; resolve(true); };
      });
      if (confirmed) { document.body.dataset.estopVia = 'stream'; app.expect_controller(['estop']); app.set_controller('estop'); app.poll_state(); return; }
    }
    try {
      const res = await api.estop();
      document.body.dataset.estopVia = 'post';
      app.estop_cycle = res?.requested_at_cycle;
      app.expect_controller(['estop']);
      app.set_controller('estop');
    } catch (e) {
      const why = e.status === 0 ? new Error('E-STOP did not reach the server (no connection): stop the arm on site.') : e;
      show_error(err, 'E-STOP', why);
    }
    app.poll_state();
  }

  /** The `estop` event came back over the stream. */
  confirmed() { this.confirm?.(); }

  async reset() {
    const err = this.err;
    clear_error(err);
    const since = this.since ?? Date.now();
    try {
      await this.app.ensure_lock();
      const st = await api.reset();
      if (st?.controller) { this.app.expect_controller([st.controller, 'holding', 'running']); this.app.set_controller(st.controller); }
      clear_errors_since(since - 1000); // what the E-STOP caused (and what was tried while it held)
      this.since = null;
    } catch (e) { show_error(err, 'Reset', e); }
    this.app.poll_state();
  }
}
