// Live jog: buttons, keyboard and gamepad each send one live increment over the stream
// (target = last target + step along the axis), with heartbeats every 200 ms while jogging
// so the server's watchdog (0.5 s) only halts a jog whose page has gone away.

const HEARTBEAT_MS = 200;
const JOG_IDLE_MS = 2000;     // after this long without jog activity the target re-reads the measured point
const MAX_IN_FLIGHT = 4;      // unacknowledged increments; more presses are dropped, not queued
const GAMEPAD_PERIOD_MS = 200;
const GAMEPAD_DEADZONE = 0.35;

export class Jog {
  /**
   * deps: stream (Stream), api, get_measured_x() -> [x,y,z]|null, can_command() -> string|null (why not),
   * ensure_lock() -> Promise, on_error(err), on_ok(), on_target(target), on_stop(), on_estop()
   */
  constructor(deps) {
    this.d = deps;
    this.seq = Math.floor(Date.now() / 1000) % 1000000 * 1000; // distinct across page loads
    this.target = null;
    this.last_activity = 0;
    this.pending = new Map();   // seq -> {target, sent_ms}
    this.hb_timer = null;
    this.pad_last = 0;
    this.pad_buttons = [];
    this.pad_name = '';
  }

  get in_flight() { return this.pending.size; }

  /** Forget the jog target (after a motion, a stop, an estop or an error). */
  forget() { this.target = null; }

  base() {
    const idle = performance.now() - this.last_activity > JOG_IDLE_MS && this.pending.size === 0;
    if (this.target && !idle) return this.target;
    const x = this.d.get_measured_x();
    return x ? [x[0], x[1], x[2]] : null;
  }

  /** One increment of `step_m` (signed) along axis 0..2. */
  async step(axis, step_m, velocity) {
    const why = this.d.can_command();
    if (why) { this.d.on_error(new Error(why)); return false; }
    if (this.pending.size >= MAX_IN_FLIGHT) return false;
    const from = this.base();
    if (!from) { this.d.on_error(new Error('No measured position yet: wait for telemetry.')); return false; }
    try { await this.d.ensure_lock(); } catch (e) { this.d.on_error(e); return false; }
    const target = from.slice();
    target[axis] += step_m;
    const seq = ++this.seq;
    const msg = { type: 'increment', seq, position: target, velocity };
    this.target = target;
    this.last_activity = performance.now();
    this.d.on_target(target);
    this.start_heartbeat();
    if (this.d.stream.send(msg)) {
      this.pending.set(seq, { target, sent_ms: performance.now() });
      setTimeout(() => { if (this.pending.delete(seq)) this.d.on_error(new Error(`Increment ${seq} was not acknowledged within 5 s.`)); }, 5000);
    } else {
      // No stream: the REST route takes the same increment.
      try { await this.d.api.increment({ seq, position: target, velocity }); this.d.on_ok(); } catch (e) { this.fail(e); }
    }
    return true;
  }

  fail(err) {
    this.forget();
    this.d.on_error(err);
  }

  /** ack / error messages of the stream. */
  on_reply(msg) {
    if (!this.pending.delete(msg.seq)) return;
    this.last_activity = performance.now();
    if (msg.type === 'ack') this.d.on_ok();
    else {
      const e = new Error(msg.error?.message ?? 'The increment was refused.');
      e.code = msg.error?.code;
      this.fail(e);
    }
  }

  /** Stream events that end or move the jog. */
  on_event(ev) {
    if (ev.event === 'increment_done') this.last_activity = performance.now();
    if (['motion_started', 'stopped', 'estop', 'fault', 'watchdog'].includes(ev.event)) {
      this.forget();
      this.pending.clear();
    }
  }

  /** A low-mode motion runs as live increments on the server, under the same watchdog as jogging:
   *  the page must keep sending heartbeats while it runs, or the server halts it after 0.5 s. */
  keep_alive() {
    this.last_activity = performance.now();
    if (this.hb_timer) this.d.stream.heartbeat(); else this.start_heartbeat();
  }

  start_heartbeat() {
    if (this.hb_timer) return;
    this.d.stream.heartbeat();
    this.hb_timer = setInterval(() => {
      const busy = this.pending.size > 0 || performance.now() - this.last_activity < JOG_IDLE_MS || this.d.is_moving();
      if (!busy) { clearInterval(this.hb_timer); this.hb_timer = null; return; }
      this.d.stream.heartbeat();
    }, HEARTBEAT_MS);
  }

  /** Polled from the rAF loop: left stick x/y, right stick z; B = STOP, Back/Select = E-STOP. */
  poll_gamepad(step_m, velocity) {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    const pad = [...pads].find((p) => p && p.connected);
    const name = pad ? pad.id : '';
    if (name !== this.pad_name) { this.pad_name = name; this.d.on_gamepad(name); }
    if (!pad) return;
    const pressed = pad.buttons.map((b) => b.pressed);
    const edge = (i) => pressed[i] && !this.pad_buttons[i];
    if (edge(8)) this.d.on_estop();
    else if (edge(1)) this.d.on_stop();
    this.pad_buttons = pressed;
    const now = performance.now();
    if (now - this.pad_last < GAMEPAD_PERIOD_MS) return;
    // Stick up is negative; forward on the left stick is +x, left is +y, right stick up is +z.
    const ax = [-(pad.axes[1] ?? 0), -(pad.axes[0] ?? 0), -(pad.axes[3] ?? 0)];
    let best = -1;
    for (let i = 0; i < 3; i++) if (Math.abs(ax[i]) > GAMEPAD_DEADZONE && (best < 0 || Math.abs(ax[i]) > Math.abs(ax[best]))) best = i;
    if (best < 0) return;
    this.pad_last = now;
    this.step(best, step_m * Math.sign(ax[best]) * Math.min(1, Math.abs(ax[best])), velocity);
  }
}
