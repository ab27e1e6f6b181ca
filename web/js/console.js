// The console once logged in: status, lock, motion, jog, plots, 3D view, history. It wires the
// parts together; message handlers only store data, and one requestAnimationFrame loop draws.
// What it shows is live or marked stale (link.js); commands are enabled only when they can work (gate.js).

import { api, get_text } from './api.js';
import { show_error, clear_error, hide_banner, set_error_log } from './errors.js';
import { technical, clock, clock_ms } from './words.js';
import { Stream } from './stream.js';
import { Link } from './link.js';
import { Lock } from './lock.js';
import { Safety } from './safety.js';
import { Telemetry } from './telemetry.js';
import { Plots } from './plots.js';
import { View3D } from './view3d.js';
import { links_of, forward } from './kinematics.js';
import { WaypointEditor } from './waypoints.js';
import { Jog } from './jog.js';
import { History } from './history.js';
import { bind_keys, bind_jog_buttons } from './keys.js';
import { MotionPanel } from './motion.js';
import { Running } from './running.js';
import { update_controls, why_not_command } from './gate.js';
import { jog_params } from './bounds.js';
import { safety_of, describe, rows_of_zone_message } from './zones.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const READOUT_MS = 100;
const LOG_CAP = 40;

function fmt_m(v) { return Number.isFinite(v) ? `${v.toFixed(4)} m` : '–'; }
function fmt_rad(v) { return Number.isFinite(v) ? `${v.toFixed(4)} rad (${(v * 180 / Math.PI).toFixed(1)}°)` : '–'; }

/** The motion panel, and a safety_zone refusal marks the rows it names: for a leg ("leg 2 (waypoint 2
 *  to 3) leaves the workspace"), both of its ends. */
class Motions extends MotionPanel {
  show_request_error(context, e) {
    super.show_request_error(context, e);
    const rows = e.code === 'safety_zone' ? rows_of_zone_message(e.message) : [];
    if (rows.length) this.app.editor.mark_rows(rows);
  }
}

export class Console {
  /** session: {role, identity}; on_logged_out(reason) when the session ends; need_login(what) while logged out. */
  constructor(session, { on_logged_out, need_login } = {}) {
    this.role = session.role;
    this.identity = session.identity;
    this.controller = 'unknown';
    this.rtts = [];
    this.dropped = 0;
    this.gaps = 0;
    this.readout_ms = 0;
    this.shown_version = -1;
    this.frames = 0;
    this.planning = false;
    this.on_logged_out = on_logged_out;
    this.need_login = need_login ?? (() => {});
  }

  async start() {
    const params = new URLSearchParams(location.search);
    this.robot = await api.robot().catch((e) => { show_error($('motion-error'), 'Robot description', e); return null; });
    const n = this.robot?.joints?.length || 3;
    this.links = links_of(this.robot);
    this.joint_names = (this.robot?.joints ?? []).map((j) => j.name);
    this.bounds = this.robot?.request_bounds ?? null;
    this.telemetry = new Telemetry(n);
    this.live = { ring: this.telemetry.ring, label: 'live' };
    this.view = new View3D($('view-3d'), this.links);
    this.view.set_path([], [], { source: 'none' });
    this.show_zones(safety_of(this.robot));
    this.plots = new Plots({ joints: $('plot-joints'), cartesian: $('plot-cartesian'), speed: $('plot-speed'), error: $('plot-error'), signal: $('plot-signal-chart') },
      this.telemetry.L, this.joint_names, { on_user_zoom: () => this.show_paused(), on_clip: (peak) => this.show_clip(peak) });
    this.build_joint_readout(n);
    set_error_log((context, err) => this.log_line('error', `${context}: ${technical(err)}`));

    this.stream = new Stream({
      on_state: () => this.link?.stream_state(),
      on_closed: () => this.link?.stream_closed(),
      on_telemetry: (m) => this.on_telemetry(m),
      on_event: (m) => this.on_event(m),
      on_dropped: (k) => { this.dropped += k; $('dropped').textContent = `dropped: ${this.dropped}`; },
      on_gap: (k) => { this.gaps += k; },
      on_reply: (m) => {
        if (this.jog.on_reply(m)) return;
        if (m.type === 'error') show_error(null, 'Stream', m.error ?? new Error('the server refused a message'));
      },
      on_hello: (m) => {
        if (m.identity) this.identity = m.identity;
        if (m.role) this.role = m.role;
        this.show_role();
        if (m.lock) this.lock.set(m.lock.holder, m.lock.expires_in_s);
      },
    });
    this.link = new Link({ stream: this.stream, on_change: () => this.on_link(), on_logged_out: () => this.logged_out() });
    this.lock = new Lock(this);
    this.safety = new Safety(this);
    this.running = new Running(this);
    this.running.render();
    this.show_role();

    this.editor = new WaypointEditor({
      on_change: (ed) => { this.show_waypoints(ed); this.motions?.edited(); },
      on_input: (ed) => this.show_waypoints(ed),
      get_current_x: () => this.measured_x(),
      on_error: (where, ctx, e) => show_error(where, ctx, e),
      on_ok: () => hide_banner(),
    });
    this.editor.set_bounds(this.bounds, this.robot);
    if (!this.editor.restore()) this.editor.set_points(this.default_points());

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
      can_command: () => this.why_not_jog(),
      ensure_lock: () => this.ensure_lock(),
      stop: () => api.stop(),
      params: () => jog_params(this.bounds),
      on_error: (e) => show_error($('jog-error'), 'Jog', e),
      on_ok: () => clear_error($('jog-error')),
      on_target: (t) => { $('jog-target').textContent = t ? `${t.map((v) => v.toFixed(4)).join(', ')} m` : '–'; },
      on_gamepad: (name) => { $('gamepad-state').textContent = 'Gamepad: ' + (name || 'none'); },
      on_stop: () => this.stop(),
      on_estop: () => this.estop(),
    });

    this.history = new History({
      api: { ...api, get_text }, tbody: $('motion-list').querySelector('tbody'),
      on_error: (where, ctx, e) => show_error(where, ctx, e),
      on_open: (id, csv) => this.motions.open_record(id, csv), err_el: $('history-error'), filter_el: $('history-filter'),
    });

    this.motions = new Motions(this);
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

  /** The editor's waypoints in 3D, unless they are not what matters: an observer's own editor, or
   *  any editor while a motion runs (its path is drawn instead, whoever started it). */
  show_waypoints(ed = this.editor) {
    const hide = this.role === 'observer' || (this.running?.status === 'running' && this.view.path_meta?.source === 'running');
    this.view.set_waypoints(hide ? [] : ed.points, ed.points.map((p, i) => ed.zone_reason(i) !== null));
  }

  /** The safety zones in the 3D view and named in its legend (none from a server that has none). */
  show_zones(safety) {
    this.view.set_zones(safety);
    const legend = $('view-zones-legend');
    legend.hidden = !safety;
    legend.title = `Safety zones: ${describe(safety)}. Red boxes: keep-out zones; grey wireframe: the workspace. A waypoint in a zone is drawn red.`;
    const names = (safety?.keep_out ?? []).map((z) => z.name).join(', ');
    $('view-zones-label').textContent = names ? `keep-out: ${names}` : 'workspace';
  }

  // ---- state ----------------------------------------------------------------------------------

  measured_x() {
    const s = this.telemetry?.latest;
    if (s && s.x) return s.x;
    return this.state_x ?? null;
  }

  is_my_lock() { return this.lock.mine; }
  why_not_command() { return why_not_command(this); }
  update_controls() { if (this.link && this.lock) update_controls(this); }

  why_not_jog() {
    const why = this.why_not_command();
    if (why) return why;
    const r = this.running;
    return r.status === 'running' && r.source === 'request' ? `Motion ${r.id} is running: wait for it, or press STOP.` : null;
  }

  ensure_lock() { return this.lock.ensure(); }
  take_lock() { return this.lock.take(); }

  async poll_state() {
    if (this.link.logged_out || !this.stream.ws) return; // the link probes by itself while the stream is down
    try {
      const st = await api.state();
      this.link.rest_answered();
      if (Array.isArray(st.x)) this.state_x = st.x;
      // An answer older than the telemetry already shown (it was asked for before) says nothing new.
      if (!(Number.isFinite(st.cycle) && st.cycle < this.telemetry.last_cycle)) this.set_controller(st.controller, true);
      if (st.lock) this.lock.set(st.lock.holder, st.lock.expires_in_s);
      this.lock.keep();
      this.running.on_state(st);
    } catch (e) {
      this.link.rest_failed(e);
    }
  }

  async measure_rtt() {
    if (!this.link.live) { $('rtt').textContent = '–'; return; }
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

  logged_out() {
    this.jog.abandon();
    this.on_logged_out?.('This page\'s session has ended: the server restarted (it keeps sessions in memory) or the session expired.');
    this.on_link();
  }

  /** After a new login on the same page. */
  resume(session) {
    this.role = session.role;
    this.identity = session.identity ?? this.identity;
    this.show_role();
    this.link.resume();
    this.update_controls();
    this.poll_state();
    this.history.refresh();
  }

  show_role() {
    const el = $('role');
    el.textContent = this.identity && this.identity !== this.role ? `${this.identity} (${this.role})` : this.role;
    el.dataset.role = this.role;
    if (this.editor) this.show_waypoints(this.editor);
  }

  /** The link changed: what is not live says so, and commands follow. */
  on_link() {
    const live = this.link.live;
    if (!live && this.link.state !== 'connecting') this.jog.abandon();
    document.body.dataset.stale = String(!live && this.link.state !== 'connecting');
    for (const b of document.querySelectorAll('[data-stale-badge]')) {
      b.hidden = live;
      b.textContent = this.link.since ? `not live since ${this.link.since}` : 'not live';
    }
    this.show_controller();
    this.lock.show();
    this.update_controls();
  }

  /** An event or an answer said the controller is now in one of `states`: for a second, samples
   *  that say otherwise (telemetry still in flight, e.g. "running" after the `estop` event, or the
   *  controller's own state catching up with the loop's) must not flip it back and forth. */
  expect_controller(states) { this.expected = { states, until: performance.now() + 1000 }; }

  set_controller(c, sampled = false) {
    if (!c) return;
    const ex = this.expected;
    if (ex) {
      if (performance.now() > ex.until) this.expected = null;
      else if (sampled && !ex.states.includes(c)) return; // a sample older than what we know
    }
    const changed = c !== this.controller;
    this.controller = c;
    this.controller_at = Date.now();
    if (changed) { this.safety.on_controller(c); this.update_controls(); }
    this.show_controller();
  }

  show_controller() {
    const el = $('controller-state');
    const live = this.link.live;
    const shown = live ? this.controller : 'unknown';
    if (el.textContent !== shown) { el.textContent = shown; el.dataset.state = shown; }
    el.title = live ? '' : `Not known: no live connection. Last reported: ${this.controller}${this.controller_at ? ` at ${clock(this.controller_at)}` : ''}.`;
  }

  // ---- stream ---------------------------------------------------------------------------------

  on_telemetry(msg) {
    this.telemetry.ingest(msg);
    this.link.telemetry();
    const s = this.telemetry.latest;
    if (!s) return;
    if (s.controller) this.set_controller(s.controller, true);
    if (!this.plots.static || this.plots.static.label === 'plan') this.view.add_trail(s.x);
  }

  log_line(kind, text) {
    const ol = $('event-log');
    const li = document.createElement('li');
    li.dataset.event = kind;
    li.textContent = `${clock_ms()} ${text}`;
    ol.prepend(li);
    while (ol.childElementCount > LOG_CAP) ol.lastElementChild.remove(); // bounded
  }

  log_event(ev) {
    this.log_line(ev.event, `${ev.event}${ev.motion_id ? ' ' + ev.motion_id : ''}${ev.message ? ': ' + ev.message : ''}`);
    this.plots.add_marker(Date.now() / 1000, ev.event);
  }

  on_event(ev) {
    if (ev.event !== 'increment_done' && ev.event !== 'progress') this.log_event(ev);
    this.safety.on_event(ev);
    this.jog.on_event(ev);
    this.running.on_event(ev);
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
        if (ev.event === 'estop') this.safety.confirmed();
        this.expect_controller([ev.event]);
        this.set_controller(ev.event);
        this.history.refresh();
        break;
      case 'watchdog':
        show_error($('jog-error'), 'Watchdog', new Error(ev.message ?? 'The server halted the live increments: no heartbeat for 0.5 s.'));
        break;
      case 'record_failed': // the motion goes on; its data file ends early (the server's disk full)
        show_error($('motion-error'), `Record of ${ev.motion_id ?? 'the motion'}`, new Error(ev.message ?? 'Writing the record failed.'));
        break;
      case 'lock_changed':
        this.poll_state();
        break;
      default: break;
    }
  }

  // ---- commands -------------------------------------------------------------------------------

  bind_controls() {
    bind_jog_buttons(this, $);
    $('plot-pause').addEventListener('click', () => { this.plots.set_paused(!this.plots.paused); this.show_paused(); });
    $('plot-live').addEventListener('click', () => this.to_live());
    $('plot-window').addEventListener('change', (e) => this.plots.set_window(Number(e.target.value)));
    $('plot-signal').addEventListener('change', (e) => this.plots.set_signal(e.target.value));
    $('telemetry-rate').addEventListener('change', (e) => this.stream.subscribe(Number(e.target.value)));
    $('view-reset').addEventListener('click', () => this.view.reset_view());
    $('trail-clear').addEventListener('click', () => this.view.clear_trail());
    $('history-refresh').addEventListener('click', () => this.history.refresh());
  }

  /** A jog key, button or stick went down. */
  jog_hold_start(key, axis, sign) {
    if (this.link.logged_out) { this.need_login('Jog'); return; }
    this.jog.hold_start(key, axis, sign);
  }

  /** One step (a keyboard click on a jog button). */
  jog_press(axis, sign) {
    let p;
    try { p = jog_params(this.bounds); } catch (e) { show_error($('jog-error'), 'Jog', e); return; }
    this.jog.press(axis, sign * p.step, p.velocity);
  }

  stop() { return this.safety.stop(); }
  estop() { return this.safety.estop(); }

  show_paused() {
    const b = $('plot-pause');
    b.setAttribute('aria-pressed', String(this.plots.paused));
    b.textContent = this.plots.paused ? 'Resume' : 'Pause';
  }

  show_clip(peak) {
    const el = $('speed-clipped');
    el.hidden = peak === null;
    if (peak !== null) el.textContent = `(a spike to ${peak.toFixed(3)} m/s is cut off)`;
  }

  show_timebase(record_id = null) {
    const el = $('plot-timebase');
    el.textContent = !this.plots.static ? "Time: this computer's clock, as in the event log; dashed lines mark its events (green: start, blue: done, orange: stop, red: E-STOP)."
      : `Time: motion time in s from the start of ${record_id ? `motion ${record_id}` : 'the planned motion'}; the approach comes before 0.`;
  }

  to_live() {
    this.plots.set_static(null);
    this.show_paused();
    const el = $('plot-source');
    el.textContent = 'live'; el.dataset.source = 'live';
    this.show_timebase();
  }

  // ---- drawing --------------------------------------------------------------------------------

  frame(now) {
    requestAnimationFrame((t) => this.frame(t));
    this.frames++;
    this.jog.poll_gamepad();
    const tel = this.telemetry;
    if (tel.latest_version !== this.shown_version && tel.latest) {
      this.shown_version = tel.latest_version;
      const s = tel.latest;
      this.view.set_pose(s.q, s.x_ref);
      if (now - this.readout_ms >= READOUT_MS) {
        this.readout_ms = now;
        $('pos-x').textContent = fmt_m(s.x[0]); $('pos-y').textContent = fmt_m(s.x[1]); $('pos-z').textContent = fmt_m(s.x[2]);
        for (let i = 0; i < this.joint_dd.length; i++) this.joint_dd[i].textContent = fmt_rad(s.q[i]);
      }
    }
    this.plots.frame(this.live);
    this.view.frame(now);
  }
}
