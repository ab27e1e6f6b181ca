// What one request may ask (GET /api/v1/robot `request_bounds`): shown next to the fields, set as
// their min/max, and checked on the page before anything is sent, with the field named.

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

/** An editor error that names the field it is about, so the page can mark and focus it. */
export class FieldError extends Error {
  constructor(message, { input = null, row = -1 } = {}) { super(message); this.input = input; this.row = row; }
}

function fmt(v) { return String(+Number(v).toPrecision(4)); }

/** The number in `input`, or throws a FieldError naming `label` and the range. */
export function check_range(input, label, range, unit) {
  const t = input.value.trim();
  const v = Number(t);
  const lo = range?.min ?? Number.MIN_VALUE, hi = range?.max ?? Infinity;
  let why = null;
  if (t === '' || !Number.isFinite(v)) why = t === '' ? 'is empty' : `is not a number ("${t}")`;
  else if (v < lo || v > hi) why = `must be between ${fmt(lo)} and ${fmt(hi)} ${unit} (got ${fmt(v)})`;
  else if (!(v > 0)) why = 'must be a positive number';
  input.setAttribute('aria-invalid', String(why !== null));
  if (why) throw new FieldError(`${label} ${why}.`, { input });
  return v;
}

function set_range(testid, input_id, range, unit) {
  const el = $(testid), inp = $(input_id);
  if (!range || !el) return;
  el.textContent = `${fmt(range.min)} – ${fmt(range.max)} ${unit}`;
  if (inp) { inp.min = String(range.min); inp.max = String(range.max); }
}

/** Shows the bounds next to their fields. The jog step is one increment: the increment's bounds. */
export function show_bounds(b, robot) {
  if (!b) return;
  set_range('velocity-bounds', 'velocity-input', b.velocity_m_s, 'm/s');
  set_range('allowance-bounds', 'allowance-input', b.allowance_m, 'm');
  set_range('increment-bounds', 'increment-input', b.increment_m, 'm');
  set_range('jog-step-bounds', 'jog-step-input', b.increment_m, 'm');
  set_range('jog-velocity-bounds', 'jog-velocity-input', b.velocity_m_s, 'm/s');
  const joints = robot?.joints ?? [];
  if (joints.length && b.min_acceleration_fraction) {
    const f = b.min_acceleration_fraction;
    $('accel-bounds').textContent = joints.map((j) => `${j.name} ${fmt(f * j.max_acceleration)}–${fmt(j.max_acceleration)}`).join(', ');
  }
  const parts = [];
  if (b.max_waypoints) parts.push(`2 to ${b.max_waypoints} points`);
  if (b.max_path_length_m) parts.push(`≤ ${fmt(b.max_path_length_m)} m of path`);
  if (b.max_duration_s) parts.push(`≤ ${fmt(b.max_duration_s)} s`);
  $('waypoints-bounds').textContent = parts.length ? `(${parts.join(', ')})` : '';
}

/** The jog's step and speed, checked against the bounds. */
export function jog_params(bounds) {
  const step = check_range($('jog-step-input'), 'Jog step', bounds?.increment_m ?? { min: 0.0005, max: 0.1 }, 'm');
  const velocity = check_range($('jog-velocity-input'), 'Jog speed', bounds?.velocity_m_s ?? { min: 0.001, max: 0.5 }, 'm/s');
  return { step, velocity };
}
