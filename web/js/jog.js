// Live jog over the stream. A short press (key, button, stick) moves one step; holding moves on at
// the jog speed until release: a dead-man control. Targets add up: each step goes from the target of
// the one before, so five quick presses of 1 cm move 5 cm; presses wait in a local queue (never
// dropped) while the lock is taken or a STOP settles. While a jog is held, small increments keep
// about LEAD_S of motion queued ahead of the arm and heartbeats feed the server's watchdog; on
// release the page sends STOP, so the arm stops within a few millimetres of where it was.

const HEARTBEAT_MS = 200;
const HOLD_DELAY_MS = 300;    // held longer than this: continuous
const SLICE_S = 0.05;         // one increment of a held jog: 50 ms of motion
const LEAD_S = 0.25;          // how much motion a held jog keeps queued ahead
const TICK_MS = 40;
const IDLE_MS = 1500;         // at rest this long: the next step starts from the measured point
const MAX_WAITING = 64;       // presses queued on the page
const ACK_TIMEOUT_MS = 5000;
const RELEASE_TIMEOUT_MS = 3000;
const GAMEPAD_DEADZONE = 0.35;

export class Jog {
  /**
   * deps: stream, api, get_measured_x() -> [x,y,z]|null, can_command() -> string|null (why not),
   * ensure_lock() -> Promise, stop() -> Promise of the state (the release STOP), params() -> {step, velocity}
   * (throws when a field is out of bounds), on_error(err), on_ok(), on_target(target|null),
   * on_gamepad(name), on_stop(), on_estop()
   */
  constructor(deps) {
    this.d = deps;
    this.seq = Math.floor(Date.now() / 1000) % 1000000 * 1000; // distinct across page loads
    this.head = null;           // target of the last increment sent
    this.acked = null;          // target of the last increment the server accepted
    this.waiting = [];          // [{axis, delta, velocity, hold}] not sent yet
    this.sent = new Map();      // seq -> {target, timer}: not acknowledged yet
    this.inflight = [];         // [{seq, target}]: accepted, not done
    this.holds = new Map();     // key -> {axis, sign, scale, t0, continuous}
    this.releasing = false;     // a release STOP is settling
    this.flushing = false;
    this.last_activity = 0;
    this.hb_timer = null;
    this.tick_timer = null;
    this.pad = { name: '', buttons: [], key: null };
  }

  /** Forget the chain of targets (after a stop, an estop, an error or someone else's motion). */
  forget() {
    this.head = null; this.acked = null;
    this.waiting = this.waiting.filter((w) => !w.hold);
    this.inflight = [];
    for (const s of this.sent.values()) clearTimeout(s.timer);
    this.sent.clear();
    this.d.on_target(null);
  }

  get busy() { return this.holds.size > 0 || this.waiting.length > 0 || this.sent.size > 0 || this.inflight.length > 0; }

  /** Where the next step starts: the last target while a jog goes on, else the measured point. */
  base() {
    const resting = !this.busy && performance.now() - this.last_activity > IDLE_MS;
    if (this.head && !resting) return this.head;
    const x = this.d.get_measured_x();
    return x ? [x[0], x[1], x[2]] : null;
  }

  /** One step of `delta_m` (signed) along axis 0..2, queued behind those before it. */
  press(axis, delta_m, velocity, hold = false) {
    const why = this.d.can_command();
    if (why) { this.d.on_error(new Error(why)); return false; }
    if (this.waiting.length >= MAX_WAITING) { this.d.on_error(new Error('Too many jog steps are waiting: let the arm catch up.')); return false; }
    this.waiting.push({ axis, delta: delta_m, velocity, hold });
    this.last_activity = performance.now();
    this.start_heartbeat();
    this.flush();
    return true;
  }

  /** Sends what waits, in order, once the lock is ours and no release STOP is settling. */
  async flush() {
    if (this.flushing) return;
    this.flushing = true;
    try {
      while (this.waiting.length && !this.releasing) {
        try { await this.d.ensure_lock(); } catch (e) { this.fail(e); return; }
        if (this.releasing || !this.waiting.length) break;
        const from = this.base();
        if (!from) { this.fail(new Error('No measured position yet: wait for telemetry.')); return; }
        const w = this.waiting.shift();
        const target = from.slice();
        target[w.axis] += w.delta;
        this.head = target;
        await this.send(target, w.velocity);
      }
    } finally {
      this.flushing = false;
    }
  }

  async send(target, velocity) {
    const seq = ++this.seq;
    const msg = { type: 'increment', seq, position: target, velocity, policy: 'blend' };
    if (this.d.stream.send(msg)) {
      const timer = setTimeout(() => {
        if (this.sent.delete(seq)) this.fail(new Error(`The server did not acknowledge jog increment ${seq} within 5 s.`));
      }, ACK_TIMEOUT_MS);
      this.sent.set(seq, { target, timer });
      return;
    }
    // No stream: the REST route takes the same increment.
    this.sent.set(seq, { target, timer: null });
    try { const r = await this.d.api.increment({ seq, position: target, velocity, policy: 'blend' }); this.on_reply({ type: 'ack', seq: r?.seq ?? seq }); } catch (e) {
      this.sent.delete(seq);
      this.fail(e);
    }
  }

  fail(err) {
    this.waiting = [];
    this.forget();
    this.d.on_error(err);
  }

  /** ack / error messages of the stream (true when they were this jog's). */
  on_reply(msg) {
    const s = this.sent.get(msg.seq);
    if (!s) return false;
    this.sent.delete(msg.seq);
    clearTimeout(s.timer);
    this.last_activity = performance.now();
    if (msg.type === 'ack') {
      this.acked = s.target;
      this.inflight.push({ seq: msg.seq, target: s.target });
      this.d.on_target(s.target);
      this.d.on_ok();
    } else {
      const e = new Error(msg.error?.message ?? 'The server refused the jog increment.');
      e.code = msg.error?.code;
      // What is shown is what the server accepted: the refused target is not. Steps that waited
      // behind it are dropped (they would build on it); the arm still finishes what it accepted.
      this.waiting = [];
      this.clear_holds();
      this.head = this.acked;
      this.d.on_target(this.inflight.length ? this.acked : null);
      this.d.on_error(e);
    }
    return true;
  }

  /** Stream events that end or move the jog. */
  on_event(ev) {
    if (ev.event === 'increment_done' && Number.isInteger(ev.seq)) {
      this.last_activity = performance.now();
      this.inflight = this.inflight.filter((f) => f.seq > ev.seq);
      if (!this.busy) this.d.on_target(null);
      return;
    }
    if (ev.event === 'stopped' && this.releasing) { this.release_done(); return; }
    if (ev.event === 'motion_started') {
      // Our own increments open a live session: that is no reason to forget the chain.
      if (this.inflight.length || this.sent.size) return;
      this.forget();
      return;
    }
    if (['stopped', 'estop', 'fault', 'watchdog'].includes(ev.event)) {
      this.clear_holds();
      this.waiting = [];
      this.releasing = false;
      this.forget();
    }
  }

  // ---- holding: keys, buttons, stick --------------------------------------------------------

  /** A key, button or stick went down: one step now, and on from HOLD_DELAY_MS if still held. */
  hold_start(key, axis, sign, scale = 1) {
    if (this.holds.has(key)) return;
    let p;
    try { p = this.d.params(); } catch (e) { this.d.on_error(e); return; }
    if (!this.press(axis, sign * p.step * Math.min(1, scale), p.velocity * Math.min(1, scale))) return;
    this.holds.set(key, { axis, sign, scale: Math.min(1, scale), t0: performance.now(), continuous: false });
    if (!this.tick_timer) this.tick_timer = setInterval(() => this.tick(), TICK_MS);
  }

  /** Released: a held (continuous) jog ends with STOP; a short press keeps its one step. */
  hold_end(key) {
    const h = this.holds.get(key);
    if (!h) return;
    this.holds.delete(key);
    if (!this.holds.size) { clearInterval(this.tick_timer); this.tick_timer = null; }
    if (!h.continuous) return;
    this.waiting = this.waiting.filter((w) => !w.hold);
    if (!this.inflight.length && !this.sent.size) return;
    this.releasing = true;
    this.release_timer = setTimeout(() => this.release_done(), RELEASE_TIMEOUT_MS);
    this.d.stop().then((st) => { if (st?.controller !== 'stopping') this.release_done(); })
      .catch((e) => { this.release_done(); this.d.on_error(e); });
  }

  release_done() {
    if (!this.releasing) return;
    clearTimeout(this.release_timer);
    this.releasing = false;
    this.head = null; this.acked = null; this.inflight = [];
    this.d.on_target(null);
    this.flush(); // presses made meanwhile start from where the arm stopped
  }

  /** The connection is gone: no STOP can be sent, the server's watchdog halts what runs (the
   *  stream that sent the increments closed). Nothing of this jog carries over. */
  abandon() {
    this.clear_holds();
    this.waiting = [];
    this.releasing = false;
    this.forget();
  }

  clear_holds() {
    this.holds.clear();
    clearInterval(this.tick_timer); this.tick_timer = null;
  }

  /** Lets go of everything (the page lost focus: nobody holds the key any more). */
  release_all() { for (const k of [...this.holds.keys()]) this.hold_end(k); }

  tick() {
    const now = performance.now();
    let p;
    try { p = this.d.params(); } catch { this.release_all(); return; }
    for (const h of this.holds.values()) {
      if (!h.continuous && now - h.t0 < HOLD_DELAY_MS) continue;
      h.continuous = true;
      // Keep about LEAD_S of slices ahead: what is queued on the page, sent, or moving.
      const ahead = this.waiting.length + this.sent.size + this.inflight.length;
      if (this.releasing || ahead >= Math.round(LEAD_S / SLICE_S)) continue;
      const v = p.velocity * h.scale;
      if (!this.press(h.axis, h.sign * v * SLICE_S, v, true)) { this.abandon(); return; } // said why once, not every tick
    }
  }

  start_heartbeat() {
    if (this.hb_timer) return;
    this.d.stream.heartbeat();
    this.hb_timer = setInterval(() => {
      if (!this.busy && performance.now() - this.last_activity > IDLE_MS) { clearInterval(this.hb_timer); this.hb_timer = null; return; }
      this.d.stream.heartbeat();
    }, HEARTBEAT_MS);
  }

  /** Polled from the rAF loop: left stick x/y, right stick z (held like a key, speed by deflection);
   *  B = STOP, Back/Select = E-STOP. */
  poll_gamepad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    const pad = [...pads].find((q) => q && q.connected);
    const name = pad ? pad.id : '';
    if (name !== this.pad.name) { this.pad.name = name; this.d.on_gamepad(name); }
    if (!pad) { if (this.pad.key) { this.hold_end(this.pad.key); this.pad.key = null; } return; }
    const pressed = pad.buttons.map((b) => b.pressed);
    const edge = (i) => pressed[i] && !this.pad.buttons[i];
    if (edge(8)) this.d.on_estop();
    else if (edge(1)) this.d.on_stop();
    this.pad.buttons = pressed;
    // Stick up is negative; forward on the left stick is +x, left is +y, right stick up is +z.
    const ax = [-(pad.axes[1] ?? 0), -(pad.axes[0] ?? 0), -(pad.axes[3] ?? 0)];
    let best = -1;
    for (let i = 0; i < 3; i++) if (Math.abs(ax[i]) > GAMEPAD_DEADZONE && (best < 0 || Math.abs(ax[i]) > Math.abs(ax[best]))) best = i;
    const key = best < 0 ? null : `pad:${best}:${Math.sign(ax[best])}`;
    if (key === this.pad.key) return;
    if (this.pad.key) this.hold_end(this.pad.key);
    this.pad.key = key;
    if (key) this.hold_start(key, best, Math.sign(ax[best]), Math.abs(ax[best]));
  }
}
