// The console once logged in: status, lock, motion, jog, plots, 3D view, history.
// Message handlers only store data; one requestAnimationFrame loop draws.

import { api, get_text } from './api.js';
import { show_error, clear_error, hide_banner } from './errors.js';
import { Stream } from './stream.js';
import { Telemetry } from './telemetry.js';
import { Plots } from './plots.js';
import { View3D } from './view3d.js';
import { links_of, forward } from './kinematics.js';
import { WaypointEditor } from './waypoints.js';
import { Jog } from './jog.js';
import { History } from './history.js';
import { bind_keys } from './keys.js';
import { MotionPanel } from './motion.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const LEASE_S = 30;
const READOUT_MS = 100;
const ESTOP_STREAM_WAIT_MS = 250;  // then E-STOP goes by POST too

function fmt_m(v) { return Number.isFinite(v) ? v.toFixed(4) : '–'; }

export class Console {
  constructor(session) {
    this.role = session.role;
    this.identity = session.identity;
    this.controller = 'unknown';
    this.lock = { holder: null, expires_in_s: 0 };
    this.rtts = [];
    this.dropped = 0;
    this.gaps = 0;
    this.readout_ms = 0;
    this.shown_version = -1;
    this.frames = 0;
  }

  async start() {
    this.show_role();
    const params = new URLSearchParams(location.search);
    this.robot = await api.robot().catch((e) => { show_error($('motion-error'), 'Robot description', e); return null; });
    const n = this.robot?.joints?.length || 3;
    this.links = links_of(this.robot);
    this.joint_names = (this.robot?.joints ?? []).map((j) => j.name);
    this.telemetry = new Telemetry(n);
    this.live = { ring: this.telemetry.ring, label: 'live' };
    this.view = new View3D($('view-3d'), this.links);
    this.plots = new Plots({ joints: $('plot-joints'), cartesian: $('plot-cartesian'), speed: $('plot-speed'), error: $('plot-error') },
      this.telemetry.L, this.joint_names, { on_user_zoom: () => this.show_paused() });
    this.build_joint_readout(n);

    this.editor = new WaypointEditor({
      on_change: (ed) => this.view.set_waypoints(ed.points),
      get_current_x: () => this.measured_x(),
      on_error: (where, ctx, e) => show_error(where, ctx, e),
      on_ok: () => hide_banner(),
    });
    this.editor.set_points(this.default_points());

    this.stream = new Stream({
      on_state: (s) => this.set_link(s),
      on_telemetry: (m) => this.on_telemetry(m),
      on_event: (m) => this.on_event(m),
      on_dropped: (k) => { this.dropped += k; $('dropped').textContent = `dropped: ${this.dropped}`; },
      on_gap: (k) => { this.gaps += k; },
      on_reply: (m) => {
        if (m.type === 'error' && !this.jog.pending.has(m.seq)) show_error(null, 'Stream', m.error ?? new Error('the server refused a message'));
        else this.jog.on_reply(m);
      },
      on_hello: (m) => {
        if (m.identity) this.identity = m.identity;
        if (m.role) this.role = m.role;
        this.show_role();
        if (m.lock) { this.lock = { holder: m.lock.holder ?? null, expires_in_s: m.lock.expires_in_s ?? 0 }; this.show_lock(); }
      },
    });
    const rate = Number(params.get('rate'));
    if (rate > 0) {
      const sel = $('telemetry-rate');
      if (![...sel.options].some((o) => o.value === String(rate))) sel.add(new Option(`${rate} Hz`, String(rate)));
      sel.value = String(rate);
    }
    this.stream.rate_hz = Number($('telemetry-rate').value);

    this.jog = new Jog({
      stream: this.stream, api,
      get_measured_x: () => this.measured_x(),
      can_command: () => this.why_not_command(),
      ensure_lock: () => this.ensure_lock(),
      is_moving: () => this.controller === 'running' || this.controller === 'stopping',
      on_error: (e) => show_error($('jog-error'), 'Jog', e),
      on_ok: () => clear_error($('jog-error')),
      on_target: (t) => { $('jog-target').textContent = t.map(fmt_m).join(', '); },
      on_gamepad: (name) => { $('gamepad-state').textContent = 'Gamepad: ' + (name || 'none'); },
      on_stop: () => this.stop(),
      on_estop: () => this.estop(),
    });

    this.history = new History({
      api: { ...api, get_text }, tbody: $('motion-list').querySelector('tbody'),
      on_error: (where, ctx, e) => show_error(where, ctx, e),
      on_open: (id, csv) => this.motions.open_record(id, csv), err_el: $('history-error'),
    });

    this.motions = new MotionPanel(this);
    this.bind_controls();
    bind_keys(this);
    this.update_controls();
    this.stream.open();
    await this.poll_state();
    this.history.refresh();
    this.state_timer = setInterval(() => this.poll_state(), 1000);
    this.rtt_timer = setInterval(() => this.measure_rtt(), 2000);
    this.measure_rtt();
    requestAnimationFrame((t) => this.frame(t));
  }

  default_points() {
    // A small square in front of the home pose, so Plan works out of the box.
    const home = this.robot?.home;
    const x = home ? forward(home, this.links) : [0.3, 0, 0.3];
    const r = (v) => Math.round(v * 1000) / 1000;
    return [[r(x[0]), r(x[1]), r(x[2])], [r(x[0]), r(x[1] + 0.05), r(x[2])], [r(x[0]), r(x[1] + 0.05), r(x[2] - 0.05)], [r(x[0]), r(x[1]), r(x[2])]];
  }

  build_joint_readout(n) {
    const dl = $('joint-readout');
    this.joint_dd = [];
    for (let i = 0; i < n; i++) {
      const div = document.createElement('div');
      const dt = document.createElement('dt'); dt.textContent = this.joint_names[i] ?? `q${i + 1}`;
      const dd = document.createElement('dd'); dd.dataset.testid = `pos-q${i + 1}`; dd.textContent = '–';
      div.append(dt, dd); dl.appendChild(div); this.joint_dd.push(dd);
    }
  }

  // ---- state ----------------------------------------------------------------------------------

  measured_x() {
    const s = this.telemetry?.latest;
    if (s && s.x) return s.x;
    return this.state_x ?? null;
  }

  is_my_lock() {
    return this.lock.holder !== null && this.identity !== null && this.lock.holder === this.identity;
  }

  /** Why this page may not command now, or null when it may. */
  why_not_command() {
    if (this.role === 'observer') return 'You are logged in as an observer: observers see everything and command nothing.';
    const h = this.lock.holder;
    if (h !== null && this.identity !== null && h !== this.identity) return `The operator lock is held by ${h}.`;
    return null;
  }

  async ensure_lock() {
    if (this.is_my_lock() && this.lock.expires_in_s > 5) return;
    await this.take_lock();
  }

  async take_lock() {
    const res = await api.take_lock(LEASE_S);
    this.identity = res.holder ?? this.identity;
    this.lock = { holder: res.holder ?? this.identity, expires_in_s: res.expires_in_s ?? LEASE_S };
    this.show_lock();
  }

  async poll_state() {
    try {
      const st = await api.state();
      this.set_controller(st.controller);
      if (Array.isArray(st.x)) this.state_x = st.x;
      if (st.lock) this.lock = { holder: st.lock.holder ?? null, expires_in_s: st.lock.expires_in_s ?? 0 };
      this.show_lock();
      // The console keeps the lease while it holds the lock; Release gives it back.
      if (this.is_my_lock() && this.lock.expires_in_s < LEASE_S / 2 && !this.renewing) {
        this.renewing = true;
        api.take_lock(LEASE_S).catch(() => {}).finally(() => { this.renewing = false; });
      }
      if (this.stream.state !== 'connected') this.set_link(this.stream.state);
    } catch (e) {
      if (e.status === 401 && !this.logged_out) {
        // The session ended (expired, or the server restarted): ask for the token again, keep the page.
        this.logged_out = true;
        this.set_link('logged out');
        this.stream.close();
        show_error(null, 'Session', e);
        this.on_logged_out?.();
      }
      else if (e.status === 0) this.set_link('offline');
    }
  }

  async measure_rtt() {
    const t0 = performance.now();
    try {
      await api.health();
      this.rtts.push(performance.now() - t0);
      if (this.rtts.length > 5) this.rtts.shift();
      const sorted = [...this.rtts].sort((a, b) => a - b);
      const med = sorted[sorted.length >> 1];
      const el = $('rtt');
      el.textContent = `${med.toFixed(med < 10 ? 1 : 0)} ms`;
      el.dataset.ms = med.toFixed(2);
    } catch {
      $('rtt').textContent = 'no answer';
    }
  }

  /** After a new login on the same page. */
  resume(session) {
    this.role = session.role;
    this.identity = session.identity;
    this.logged_out = false;
    this.show_role();
    this.update_controls();
    this.stream.open();
    this.poll_state();
    this.history.refresh();
  }

  show_role() {
    const el = $('role');
    el.textContent = this.identity && this.identity !== this.role ? `${this.identity} (${this.role})` : this.role;
    el.dataset.role = this.role;
  }

  set_link(s) {
    const el = $('connection-state');
    el.textContent = s; el.dataset.state = s;
  }

  set_controller(c) {
    if (!c || c === this.controller) return;
    this.controller = c;
    const el = $('controller-state');
    el.textContent = c; el.dataset.state = c;
    this.update_controls();
  }

  show_lock() {
    const h = this.lock.holder;
    const el = $('lock-holder');
    const mine = this.is_my_lock();
    el.textContent = h === null ? 'nobody' : `${h}${mine ? ' (you)' : ''} · ${Math.max(0, Math.round(this.lock.expires_in_s))} s`;
    el.dataset.holder = h ?? '';
    el.dataset.mine = String(mine);
    this.update_controls();
  }

  /** Enables what this page may do now and says why the rest is off. */
  update_controls() {
    const observer = this.role === 'observer';
    const why = this.why_not_command();
    const held_elsewhere = !observer && why !== null;
    for (const p of document.querySelectorAll('[data-why]')) { p.textContent = why ?? ''; p.hidden = why === null; }
    const cmd = ['execute-button', 'jog-x-plus', 'jog-x-minus', 'jog-y-plus', 'jog-y-minus', 'jog-z-plus', 'jog-z-minus'];
    for (const id of cmd) {
      const b = $(id);
      if (b.dataset.title0 === undefined) b.dataset.title0 = b.title;
      b.disabled = why !== null;
      b.title = why ?? b.dataset.title0;
    }
    // STOP stays available to anyone who may operate: the server decides about the lock.
    $('plan-button').disabled = observer; // planning needs the operator role too
    $('stop-button').disabled = observer;
    $('estop-button').disabled = observer;
    const resettable = this.controller === 'estop' || this.controller === 'fault';
    $('reset-button').disabled = observer || !resettable;
    $('lock-take').disabled = observer || held_elsewhere || this.is_my_lock();
    $('lock-release').disabled = observer || !this.is_my_lock();
    for (const id of ['stop-button', 'estop-button', 'lock-take', 'lock-release', 'reset-button']) {
      const b = $(id);
      if (b.dataset.title0 === undefined) b.dataset.title0 = b.title;
      b.title = observer ? why : b.dataset.title0;
    }
  }

  // ---- stream ---------------------------------------------------------------------------------

  on_telemetry(msg) {
    this.telemetry.ingest(msg);
    const s = this.telemetry.latest;
    if (!s) return;
    if (s.controller) this.set_controller(s.controller);
    if (!this.plots.static || this.plots.static.label === 'plan') this.view.add_trail(s.x);
    const m = this.motions.motion;
    if (m && m.t0 === null && m.started) m.t0 = s.t;
  }

  log_event(ev) {
    const ol = $('event-log');
    const li = document.createElement('li');
    li.dataset.event = ev.event;
    const when = new Date().toLocaleTimeString();
    li.textContent = `${when} ${ev.event}${ev.motion_id ? ' ' + ev.motion_id : ''}${ev.message ? ': ' + ev.message : ''}`;
    ol.prepend(li);
    while (ol.childElementCount > 30) ol.lastElementChild.remove(); // bounded
  }

  on_event(ev) {
    if (ev.event !== 'increment_done') this.log_event(ev);
    this.jog.on_event(ev);
    this.motions.on_event(ev);
    switch (ev.event) {
      case 'motion_started':
        if (this.plots.static) this.to_live();
        break;
      case 'motion_done':
      case 'stopped':
        this.history.refresh();
        break;
      case 'estop':
      case 'fault':
        if (ev.event === 'estop') this.estop_confirmed?.();
        this.set_controller(ev.event);
        if (ev.event === 'fault') show_error($('safety-error'), 'Fault', new Error(ev.message ?? 'The controller reported a fault.'));
        this.history.refresh();
        break;
      case 'watchdog':
        show_error($('jog-error'), 'Watchdog', new Error(ev.message ?? 'The server halted the live increments: no heartbeat for 0.5 s.'));
        break;
      case 'lock_changed':
        this.poll_state();
        break;
      default: break;
    }
  }

  // ---- commands -------------------------------------------------------------------------------

  bind_controls() {
    $('lock-take').addEventListener('click', async () => {
      clear_error($('lock-error'));
      try { await this.take_lock(); } catch (e) { show_error($('lock-error'), 'Take lock', e); }
      this.poll_state();
    });
    $('lock-release').addEventListener('click', async () => {
      clear_error($('lock-error'));
      try { await api.release_lock(); this.lock = { holder: null, expires_in_s: 0 }; this.show_lock(); } catch (e) { show_error($('lock-error'), 'Release lock', e); }
      this.poll_state();
    });
    $('stop-button').addEventListener('click', () => this.stop());
    $('estop-button').addEventListener('click', () => this.estop());
    $('reset-button').addEventListener('click', () => this.reset());
    const jog_buttons = { 'jog-x-plus': [0, 1], 'jog-x-minus': [0, -1], 'jog-y-plus': [1, 1], 'jog-y-minus': [1, -1], 'jog-z-plus': [2, 1], 'jog-z-minus': [2, -1] };
    for (const [id, [axis, sign]] of Object.entries(jog_buttons)) $(id).addEventListener('click', () => this.jog_step(axis, sign));
    $('plot-pause').addEventListener('click', () => { this.plots.set_paused(!this.plots.paused); this.show_paused(); });
    $('plot-live').addEventListener('click', () => this.to_live());
    $('plot-window').addEventListener('change', (e) => this.plots.set_window(Number(e.target.value)));
    $('telemetry-rate').addEventListener('change', (e) => this.stream.subscribe(Number(e.target.value)));
    $('view-reset').addEventListener('click', () => this.view.reset_view());
    $('trail-clear').addEventListener('click', () => this.view.clear_trail());
    $('history-refresh').addEventListener('click', () => this.history.refresh());
  }

  jog_step(axis, sign) {
    const step = Number($('jog-step-input').value);
    const vel = Number($('jog-velocity-input').value);
    if (!(step > 0) || !(vel > 0)) { show_error($('jog-error'), 'Jog', new Error('Step and speed must be positive numbers.')); return; }
    this.jog.step(axis, sign * step, vel);
  }

  show_paused() {
    const b = $('plot-pause');
    b.setAttribute('aria-pressed', String(this.plots.paused));
    b.textContent = this.plots.paused ? 'Resume' : 'Pause';
  }

  to_live() {
    this.plots.set_static(null);
    this.show_paused();
    const el = $('plot-source');
    el.textContent = 'live'; el.dataset.source = 'live';
  }

  async stop() {
    const err = $('safety-error');
    clear_error(err);
    this.jog.forget();
    if (this.role === 'observer') { show_error(err, 'STOP', new Error(this.why_not_command())); return; }
    try {
      try { await api.stop(); } catch (e) {
        if (e.status !== 409 || this.lock.holder !== null) throw e;
        await this.take_lock(); // nobody held the lock: take it and stop
        await api.stop();
      }
    } catch (e) { show_error(err, 'STOP', e); }
    this.poll_state();
  }

  async estop() {
    const err = $('safety-error');
    clear_error(err);
    this.jog.forget();
    this.estop_sent_ms = performance.now();
    if (this.role === 'observer') { show_error(err, 'E-STOP', new Error(this.why_not_command())); return; }
    // Over the open stream first: no new connection, no TLS handshake on the way to the
    // loop. Should the `estop` event not come back at once, POST it as well.
    if (this.stream.send({ type: 'estop' })) {
      const confirmed = await new Promise((resolve) => {
        const timer = setTimeout(() => { this.estop_confirmed = null; resolve(false); }, ESTOP_STREAM_WAIT_MS);
        this.estop_confirmed = () => { clearTimeout(timer); this.estop_confirmed = null; resolve(true); };
      });
      if (confirmed) { document.body.dataset.estopVia = 'stream'; this.set_controller('estop'); this.poll_state(); return; }
    }
    try {
      const res = await api.estop();
      document.body.dataset.estopVia = 'post';
      this.estop_cycle = res?.requested_at_cycle;
      this.set_controller('estop');
    } catch (e) { show_error(err, 'E-STOP', e); }
    this.poll_state();
  }

  async reset() {
    const err = $('safety-error');
    clear_error(err);
    try { await this.ensure_lock(); await api.reset(); hide_banner(); } catch (e) { show_error(err, 'Reset', e); }
    this.poll_state();
  }

  // ---- drawing --------------------------------------------------------------------------------

  frame(now) {
    requestAnimationFrame((t) => this.frame(t));
    this.frames++;
    this.jog.poll_gamepad(Number($('jog-step-input').value) || 0.01, Number($('jog-velocity-input').value) || 0.05);
    const tel = this.telemetry;
    if (tel.latest_version !== this.shown_version && tel.latest) {
      this.shown_version = tel.latest_version;
      const s = tel.latest;
      this.view.set_pose(s.q, s.x_ref);
      if (now - this.readout_ms >= READOUT_MS) {
        this.readout_ms = now;
        $('pos-x').textContent = fmt_m(s.x[0]); $('pos-y').textContent = fmt_m(s.x[1]); $('pos-z').textContent = fmt_m(s.x[2]);
        for (let i = 0; i < this.joint_dd.length; i++) this.joint_dd[i].textContent = Number.isFinite(s.q[i]) ? s.q[i].toFixed(4) : '–';
        this.motions.update_progress(s.t);
      }
    }
    this.plots.frame(this.live);
    this.view.frame(now);
  }

}
