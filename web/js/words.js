// Errors worded for people: what happened and what to do now. The server's code stays for the
// event log (errors.js writes it there); the page shows sentences, not API names.

const FIELDS = {
  velocity: 'Velocity', allowance: 'Allowance', increment: 'Increment', policy: 'Policy', mode: 'Mode',
  joint_acceleration_limit: 'Accel. limit', waypoints: 'Waypoints', position: 'Jog target', lease_s: 'Lock lease',
};

// What the operator should do, by code. `replace`: the server's message speaks API (routes,
// field names) and is left out; otherwise the advice follows the message.
const ADVICE = {
  estop_active: { text: 'E-STOP is active: press Reset to leave it, then try again.', replace: true },
  lock_required: { text: 'Take the operator lock first (Take lock, top bar).', replace: true },
  lock_held: { text: 'Another operator holds the lock: wait until they release it.' },
  motion_running: { text: 'Wait until it ends, or press STOP.' },
  unauthorized: { text: 'The session has ended: log in again.', replace: true },
  bad_token: { text: 'The token is not valid: check it and try again.', replace: true },
  forbidden: { text: 'This login may not do that (observers command nothing).' },
  origin_not_allowed: { text: 'The server does not accept commands from this page\'s address (allowed_origins).' },
  rate_limited: { text: 'Too many commands at once: wait a second and try again.', replace: true },
  too_many_attempts: { text: 'Too many wrong tokens from this address: wait a minute, then try again.', replace: true },
  queue_full: { text: 'The controller already holds many increments: wait until the arm catches up.' },
  busy: { text: 'The planner is busy: try again in a second.', replace: true },
  shutting_down: { text: 'The server is shutting down.', replace: true },
  network_error: { text: 'Check the network or whether telerobotd still runs.' },
  controller_not_running: { text: 'The control loop does not run: see the server log.' },
  increment_too_large: { text: 'Use a smaller jog step.' },
  stale_increment: { text: 'The page sent an old increment: jog again.' },
};

function sentence(s) {
  const t = String(s ?? '').trim();
  if (!t) return '';
  const c = t[0].toUpperCase() + t.slice(1);
  return /[.!?)]$/.test(c) ? c : c + '.';
}

/** "field 'velocity' must be ..." -> "Velocity must be ..." */
function name_fields(msg) {
  return msg.replace(/^field '([^']+)'/, (m, f) => FIELDS[f] ?? f);
}

/** The sentence to show for an error (an ApiError, a stream error object or any Error). */
export function human(err) {
  if (err == null) return 'Unknown error.';
  const code = err.code ?? null;
  const advice = code ? ADVICE[code] : null;
  const msg = name_fields(String(err.message ?? err));
  if (advice?.replace) return advice.text;
  const main = sentence(msg) || (code ? sentence(code.replace(/_/g, ' ')) : 'Unknown error.');
  return advice ? `${main} ${advice.text}` : main;
}

/** For the log: "code (status) message", what a developer needs. */
export function technical(err) {
  if (err == null) return '';
  const code = err.code ? err.code + (err.status ? ` (${err.status})` : '') + ': ' : '';
  return code + String(err.message ?? err);
}

/** Waypoint rows (0-based) that a server message names: "waypoint 3: ...", "the leg from waypoint 2 to waypoint 3". */
export function rows_named(message) {
  const m = String(message ?? '');
  const leg = /leg from waypoint (\d+) to waypoint (\d+)/i.exec(m);
  if (leg) return [Number(leg[1]) - 1, Number(leg[2]) - 1];
  const wp = /waypoint (\d+)/i.exec(m);
  return wp ? [Number(wp[1]) - 1] : [];
}

/** The request field a server message names ("field 'velocity' ..."), or null. */
export function field_named(message) {
  const m = /^field '([a-z_]+)'/.exec(String(message ?? ''));
  return m ? m[1] : null;
}

export function clock(ms = Date.now()) {
  const d = new Date(ms);
  const p = (v, n = 2) => String(v).padStart(n, '0');
  return `${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}

export function clock_ms(ms = Date.now()) {
  return `${clock(ms)}.${String(Math.floor(ms % 1000)).padStart(3, '0')}`;
}
