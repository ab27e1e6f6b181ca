// The fleet page's model: what every robot announced under telerobot/<id>/ (API.md "MQTT"), kept
// from MQTT messages. No DOM here. Every byte comes from the broker, i.e. from whoever may
// publish there: payloads are parsed defensively, fields type-checked and bounded, and nothing
// of them ever becomes markup (the view sets text only) or a link other than http(s).

export const MAX_ROBOTS = 500;
export const SPEED_WINDOW_S = 20;
const MAX_PAYLOAD = 256 * 1024;
const ID_RE = /^[A-Za-z0-9_.-]{1,64}$/;
const CONTROLLER_STATES = new Set(['idle', 'running', 'holding', 'stopping', 'estop', 'fault']);
const SHORT = 120;

const text = (v, max = SHORT) => (typeof v === 'string' ? v.slice(0, max) : null);
const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);
const vec3 = (v) => (Array.isArray(v) && v.length === 3 && v.every((x) => num(x) !== null) ? v : null);

/** An http(s) URL to link to, or null: a `javascript:` or `data:` console link is no link. */
export function safe_link(v) {
  if (typeof v !== 'string' || v.length > 2048) return null;
  try {
    const u = new URL(v);
    return u.protocol === 'https:' || u.protocol === 'http:' ? u.href : null;
  } catch { return null; }
}

function parse(payload) {
  if (typeof payload !== 'string' || payload.length > MAX_PAYLOAD) return undefined;
  try { return JSON.parse(payload); } catch { return undefined; }
}

function new_robot(id) {
  return {
    id, online: null, name: null, console: null, controller: null, motion_id: null, progress: null,
    lock_holder: null, state_at: 0, seen_at: 0, last_event: null, speed: null,
    // Speed samples: times (s, this computer's clock, from the robot's own sample times) and m/s.
    speed_t: [], speed_v: [], last_sample: null, t_offset: null, seq: null, lost: 0, version: 0,
  };
}

export class Fleet {
  constructor(now = () => Date.now()) {
    this.robots = new Map();
    this.now = now;
    this.ignored = 0; // messages not understood (bad topic, bad payload, too many robots)
  }

  /** One MQTT message. Returns the robot it changed, or null. */
  handle(topic, payload) {
    const parts = typeof topic === 'string' ? topic.split('/') : [];
    if (parts.length !== 3 || parts[0] !== 'telerobot' || !ID_RE.test(parts[1])) { this.ignored++; return null; }
    const [, id, kind] = parts;
    let r = this.robots.get(id);
    if (!r) {
      if (!['online', 'info', 'state'].includes(kind) || this.robots.size >= MAX_ROBOTS) { this.ignored++; return null; }
      r = new_robot(id);
      this.robots.set(id, r);
    }
    const j = parse(payload);
    const ok = j !== undefined && this.apply(r, kind, j);
    if (!ok) { this.ignored++; return null; }
    r.seen_at = this.now();
    r.version++;
    return r;
  }

  apply(r, kind, j) {
    switch (kind) {
      case 'online':
        if (typeof j !== 'boolean') return false;
        r.online = j;
        if (!j) { r.speed = null; }
        return true;
      case 'info':
        if (!j || typeof j !== 'object') return false;
        r.name = text(j.name);
        r.console = safe_link(j.console);
        return true;
      case 'state': {
        if (!j || typeof j !== 'object' || !CONTROLLER_STATES.has(j.controller)) return false;
        r.controller = j.controller;
        const motion = j.motion_id === null ? null : text(j.motion_id, 64);
        if (motion !== r.motion_id) r.progress = motion ? 0 : null;
        r.motion_id = motion;
        r.lock_holder = j.lock && typeof j.lock === 'object' ? text(j.lock.holder, 64) : null;
        r.state_at = this.now();
        return true;
      }
      case 'events': {
        if (!j || typeof j !== 'object' || typeof j.event !== 'string') return false;
        const motion = j.motion_id === null || j.motion_id === undefined ? null : text(j.motion_id, 64);
        if (j.event === 'progress' && motion && num(j.progress) !== null) {
          if (motion === r.motion_id || r.motion_id === null) { r.motion_id = motion; r.progress = Math.min(1, Math.max(0, j.progress)); }
        } else if (j.event === 'motion_started' && motion) {
          r.motion_id = motion; r.progress = 0;
        } else if (j.event === 'motion_done' && motion && motion === r.motion_id) {
          r.progress = 1;
        } else if (j.event === 'lock_changed') {
          r.lock_holder = text(j.holder, 64);
        }
        if (j.event !== 'progress' && j.event !== 'increment_done') r.last_event = { event: text(j.event, 40), message: text(j.message, 200), at: this.now() };
        return true;
      }
      case 'telemetry':
        return this.telemetry(r, j);
      default:
        return false;
    }
  }

  // Speed of the tool from consecutive measured positions, on this computer's clock.
  telemetry(r, j) {
    if (!j || typeof j !== 'object' || !Array.isArray(j.samples) || j.samples.length > 5000) return false;
    const seq = num(j.seq);
    if (seq !== null) {
      if (r.seq !== null && seq > r.seq + 1) r.lost += seq - r.seq - 1;
      r.seq = seq;
    }
    const now_s = this.now() / 1000;
    for (const s of j.samples) {
      const t = num(s?.t);
      const x = vec3(s?.x);
      if (t === null || !x) continue;
      if (r.t_offset === null || (r.last_sample && t < r.last_sample.t)) { r.t_offset = now_s - t; r.last_sample = null; }
      const prev = r.last_sample;
      r.last_sample = { t, x };
      if (!prev || t <= prev.t) continue;
      const v = Math.hypot(x[0] - prev.x[0], x[1] - prev.x[1], x[2] - prev.x[2]) / (t - prev.t);
      r.speed = v;
      r.speed_t.push(t + r.t_offset);
      r.speed_v.push(v);
    }
    const cut = now_s - SPEED_WINDOW_S;
    let k = 0;
    while (k < r.speed_t.length && r.speed_t[k] < cut) k++;
    if (k) { r.speed_t.splice(0, k); r.speed_v.splice(0, k); }
    return true;
  }

  /** Robots in a stable order: by id. */
  list() { return [...this.robots.values()].sort((a, b) => (a.id < b.id ? -1 : a.id > b.id ? 1 : 0)); }
}
