// The motion request editor: waypoint table, parameters, import and export of motion request files.
// What it shows is what it sends: the request is read from the fields themselves, an empty or
// non-numeric cell is refused by name, and numbers outside the server's bounds are refused before
// they go out, and so are waypoints in a safety zone (marked in the table as they are typed). The
// editor is kept in localStorage across reloads.

import { check_range, show_bounds, FieldError } from './bounds.js';
import { safety_of, zone_violation } from './zones.js';
import { links_of } from './kinematics.js';

export { FieldError };

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const STORE_KEY = 'telerobot.editor.v1';
const AXES = 'xyz';

function num_input(value, label, testid) {
  const i = document.createElement('input');
  i.type = 'number'; i.step = '0.001'; i.value = String(value);
  i.setAttribute('aria-label', label);
  i.dataset.testid = testid;
  return i;
}

function button(text, label, testid, on) {
  const b = document.createElement('button');
  b.type = 'button'; b.textContent = text; b.setAttribute('aria-label', label); b.dataset.testid = testid;
  b.addEventListener('click', on);
  return b;
}

/** The number in a cell, or NaN when it is empty or not a number. */
function cell_value(inp) {
  const t = inp.value.trim();
  return t === '' || !Number.isFinite(Number(t)) ? NaN : Number(t);
}

export class WaypointEditor {
  constructor({ on_change, on_input, get_current_x, on_error, on_ok }) {
    this.points = [];
    this.extra = {};              // fields of an imported file that the editor does not show
    this.bounds = null;           // request_bounds of GET /api/v1/robot
    this.robot = null;
    this.safety = null;           // zones.js safety_of(robot), null when the server reports none
    this.on_change = on_change;
    this.on_input = on_input;     // a cell is being typed in (no change event yet)
    this.get_current_x = get_current_x;
    this.on_error = on_error;     // (where, context, err)
    this.on_ok = on_ok;
    this.tbody = $('waypoints-table').querySelector('tbody');
    this.mode = $('mode-select');
    this.velocity = $('velocity-input');
    this.allowance = $('allowance-input');
    this.increment = $('increment-input');
    this.policy = $('policy-select');
    this.accel = $('accel-input');
    this.err = $('editor-error');
    this.zone_list = $('zone-warnings');
    this.mode.addEventListener('change', () => { this.show_mode(); this.changed(); });
    for (const el of [this.velocity, this.allowance, this.increment, this.policy, this.accel]) {
      el.addEventListener('change', () => { el.removeAttribute('aria-invalid'); this.changed(); });
    }
    $('waypoint-add').addEventListener('click', () => {
      const last = this.points[this.points.length - 1] ?? this.get_current_x() ?? [0.3, 0, 0.3];
      this.points.push(last.map((v) => (Number.isFinite(v) ? v : 0)));
      this.render(this.points.length - 1);
    });
    $('waypoint-add-current').addEventListener('click', () => {
      const x = this.get_current_x();
      if (!x) { this.on_error(this.err, 'Add current position', new Error('No measured position yet: the stream has sent no telemetry.')); return; }
      this.points.push(x.map((v) => Math.round(v * 10000) / 10000));
      this.render(this.points.length - 1);
    });
    $('import-file').addEventListener('change', (e) => this.import_file(e.target));
    $('export-button').addEventListener('click', () => this.export_file());
    this.show_mode();
  }

  /** The server's request bounds: shown next to the fields and checked before a request goes out. */
  set_bounds(bounds, robot) {
    this.bounds = bounds ?? null;
    this.robot = robot ?? null;
    this.safety = safety_of(this.robot);
    show_bounds(this.bounds, this.robot);
    this.mark_zones();
  }

  /** Why waypoint i (0-based) is in a safety zone ("inside keep-out zone 'base column'"), or null. */
  zone_reason(i) { return zone_violation(this.points[i], this.safety)?.text ?? null; }

  /** Marks the rows whose waypoint violates a zone, with the reason on the row and under the table. */
  mark_zones() {
    const lines = [];
    [...this.tbody.rows].forEach((tr, i) => {
      const why = this.zone_reason(i);
      tr.classList.toggle('zone', why !== null);
      if (why === null) { delete tr.dataset.zone; tr.removeAttribute('title'); } else {
        tr.dataset.zone = why;
        tr.title = `Waypoint ${i + 1} is ${why}.`;
        const li = document.createElement('li');
        li.id = `zone-why-${i}`; li.dataset.testid = `zone-warning-${i}`; li.textContent = tr.title;
        lines.push(li);
      }
      for (const inp of tr.querySelectorAll('input')) {
        inp.setAttribute('aria-invalid', String(why !== null || !Number.isFinite(cell_value(inp))));
        if (why === null) inp.removeAttribute('aria-describedby'); else inp.setAttribute('aria-describedby', `zone-why-${i}`);
      }
    });
    this.zone_list?.replaceChildren(...lines);
  }

  show_mode() {
    const m = this.mode.value;
    for (const l of document.querySelectorAll('#motion-panel label[data-mode]')) l.hidden = l.dataset.mode !== m;
  }

  changed() { this.save(); this.on_change?.(this); }

  set_points(points) { this.points = points.map((p) => [Number(p[0]), Number(p[1]), Number(p[2])]); this.render(); }

  /** Marks the rows of the waypoints in `rows` (0-based; for errors that name them), or none. */
  mark_rows(rows = []) {
    [...this.tbody.rows].forEach((r, k) => r.classList.toggle('bad', rows.includes(k)));
  }

  render(focus_row = -1) {
    const tb = this.tbody;
    tb.replaceChildren();
    this.points.forEach((p, i) => {
      const tr = document.createElement('tr');
      tr.dataset.testid = 'waypoint-row';
      const th = document.createElement('th'); th.scope = 'row'; th.textContent = String(i + 1); tr.appendChild(th);
      for (let k = 0; k < 3; k++) {
        const td = document.createElement('td');
        const inp = num_input(Number.isFinite(p[k]) ? p[k] : '', `waypoint ${i + 1} ${AXES[k]} (m)`, `wp-${AXES[k]}-${i}`);
        if (!Number.isFinite(p[k])) inp.setAttribute('aria-invalid', 'true');
        const sync = () => {
          const v = cell_value(inp);
          inp.setAttribute('aria-invalid', String(!Number.isFinite(v)));
          this.points[i][k] = v; // an empty cell is empty in the request too: refused, never the old value
          this.mark_zones();
        };
        inp.addEventListener('input', () => { sync(); this.on_input?.(this); });
        inp.addEventListener('change', () => { sync(); this.changed(); });
        td.appendChild(inp); tr.appendChild(td);
      }
      const td = document.createElement('td'); td.className = 'actions';
      td.append(
        button('↑', `move waypoint ${i + 1} up`, `wp-up-${i}`, () => this.move(i, -1)),
        button('↓', `move waypoint ${i + 1} down`, `wp-down-${i}`, () => this.move(i, +1)),
        button('✕', `delete waypoint ${i + 1}`, `wp-delete-${i}`, () => { this.points.splice(i, 1); this.render(); }));
      tr.appendChild(td);
      tb.appendChild(tr);
    });
    this.mark_zones();
    if (focus_row >= 0) tb.rows[focus_row]?.querySelector('input')?.focus();
    this.changed();
  }

  move(i, d) {
    const j = i + d;
    if (j < 0 || j >= this.points.length) return;
    [this.points[i], this.points[j]] = [this.points[j], this.points[i]];
    this.render();
    this.tbody.rows[j]?.querySelector(`[data-testid=wp-${d < 0 ? 'up' : 'down'}-${j}]`)?.focus();
  }

  /** The waypoints as the cells show them; throws a FieldError naming the first bad cell. */
  read_points() {
    const rows = [...this.tbody.rows];
    return rows.map((tr, i) => [0, 1, 2].map((k) => {
      const inp = tr.querySelector(`[data-testid=wp-${AXES[k]}-${i}]`);
      const v = cell_value(inp);
      if (!Number.isFinite(v)) {
        const what = inp.value.trim() === '' ? 'is empty' : `is not a number ("${inp.value}")`;
        throw new FieldError(`Waypoint ${i + 1}, ${AXES[k]} ${what}: enter a position in metres.`, { input: inp, row: i });
      }
      this.points[i][k] = v;
      return v;
    }));
  }

  /** Throws a FieldError naming the first waypoint in a safety zone and why. A point beyond the
   *  stretched arm is left to the server: "unreachable" is what is wrong with it, and the server says
   *  so by name (its row is still marked with the zone while it is edited). */
  check_zones(waypoints) {
    const l = links_of(this.robot);
    const beyond_reach = (p) => Math.hypot(p[0], p[1], p[2] - l.shoulder_height_m) > l.upper_arm_m + l.forearm_m;
    for (const [i, p] of waypoints.entries()) {
      const v = zone_violation(p, this.safety);
      if (!v || beyond_reach(p)) continue;
      const fix = v.kind === 'workspace' ? 'move it into the workspace' : 'move it out of the zone';
      throw new FieldError(`Waypoint ${i + 1} is ${v.text}: ${fix}.`, { input: this.tbody.rows[i]?.querySelector('input'), row: i });
    }
  }

  /** The motion request of API.md, or throws a FieldError saying what is wrong in the editor. */
  request() {
    const b = this.bounds;
    const max_wp = b?.max_waypoints ?? 1000;
    if (this.points.length < 2) throw new FieldError('Add at least two waypoints (the motion goes from the first through the others).');
    if (this.points.length > max_wp) throw new FieldError(`At most ${max_wp} waypoints: this request has ${this.points.length}.`);
    const waypoints = this.read_points();
    this.check_zones(waypoints);
    const mode = this.mode.value;
    const req = { ...this.extra, mode, waypoints, velocity: check_range(this.velocity, 'Velocity', b?.velocity_m_s, 'm/s') };
    if (mode === 'high') {
      req.allowance = check_range(this.allowance, 'Allowance', b?.allowance_m, 'm');
      const t = this.accel.value.trim();
      if (t) req.joint_acceleration_limit = this.read_accel(t);
      else delete req.joint_acceleration_limit;
      delete req.increment; delete req.policy;
    } else {
      req.increment = check_range(this.increment, 'Increment', b?.increment_m, 'm');
      req.policy = this.policy.value;
      delete req.allowance; delete req.joint_acceleration_limit;
    }
    return req;
  }

  read_accel(text) {
    const lim = text.split(/[\s,]+/).filter(Boolean).map(Number);
    const joints = this.robot?.joints ?? [];
    const bad = (msg) => { this.accel.setAttribute('aria-invalid', 'true'); return new FieldError(msg, { input: this.accel }); };
    if (!lim.every((v) => v > 0)) throw bad('Accel. limit: give positive numbers in rad/s², one a joint.');
    if (joints.length && lim.length !== joints.length) throw bad(`Accel. limit: give ${joints.length} numbers, one a joint (got ${lim.length}).`);
    const frac = this.bounds?.min_acceleration_fraction;
    joints.forEach((j, i) => {
      const lo = frac ? frac * j.max_acceleration : 0;
      if (lim[i] > j.max_acceleration + 1e-12 || lim[i] < lo - 1e-12) {
        throw bad(`Accel. limit of ${j.name} must be between ${+lo.toFixed(4)} and ${j.max_acceleration} rad/s² (got ${lim[i]}).`);
      }
    });
    this.accel.removeAttribute('aria-invalid');
    return lim;
  }

  /** Fills the editor from a motion request object; throws on a malformed one. */
  load(req) {
    if (!req || typeof req !== 'object' || Array.isArray(req)) throw new Error('The file is not a motion request object.');
    if (!Array.isArray(req.waypoints) || req.waypoints.length === 0) throw new Error('The file has no "waypoints" list.');
    req.waypoints.forEach((p, i) => {
      if (!Array.isArray(p) || p.length !== 3 || !p.every((v) => typeof v === 'number' && Number.isFinite(v))) {
        throw new Error(`Waypoint ${i + 1} is not three numbers [x, y, z].`);
      }
    });
    if (req.mode !== undefined && req.mode !== 'high' && req.mode !== 'low') throw new Error('"mode" must be "high" or "low".');
    const { mode, waypoints, velocity, allowance, increment, policy, joint_acceleration_limit, ...rest } = req;
    this.extra = rest;
    this.mode.value = mode ?? 'high';
    if (velocity !== undefined) this.velocity.value = String(velocity);
    if (allowance !== undefined) this.allowance.value = String(allowance);
    if (increment !== undefined) this.increment.value = String(increment);
    if (policy !== undefined) this.policy.value = policy;
    this.accel.value = Array.isArray(joint_acceleration_limit) ? joint_acceleration_limit.join(', ') : '';
    for (const el of [this.velocity, this.allowance, this.increment, this.accel]) el.removeAttribute('aria-invalid');
    this.show_mode();
    this.set_points(waypoints);
  }

  // ---- kept across reloads --------------------------------------------------------------------

  save() {
    const state = {
      mode: this.mode.value, velocity: this.velocity.value, allowance: this.allowance.value, increment: this.increment.value,
      policy: this.policy.value, accel: this.accel.value, extra: this.extra,
      points: this.points.map((p) => p.map((v) => (Number.isFinite(v) ? v : null))),
    };
    try { localStorage.setItem(STORE_KEY, JSON.stringify(state)); } catch { /* private mode or full: the editor still works */ }
  }

  /** Restores the editor of an earlier visit; false when there is none. */
  restore() {
    let s;
    try { s = JSON.parse(localStorage.getItem(STORE_KEY) ?? 'null'); } catch { return false; }
    if (!s || !Array.isArray(s.points) || !s.points.length) return false;
    if (s.mode === 'high' || s.mode === 'low') this.mode.value = s.mode;
    for (const [el, v] of [[this.velocity, s.velocity], [this.allowance, s.allowance], [this.increment, s.increment], [this.accel, s.accel]]) {
      if (typeof v === 'string') el.value = v;
    }
    if (s.policy === 'blend' || s.policy === 'move_and_wait') this.policy.value = s.policy;
    this.extra = s.extra && typeof s.extra === 'object' && !Array.isArray(s.extra) ? s.extra : {};
    this.show_mode();
    this.points = s.points.filter(Array.isArray).map((p) => [0, 1, 2].map((k) => (typeof p[k] === 'number' ? p[k] : NaN)));
    this.render();
    return true;
  }

  async import_file(input) {
    const file = input.files && input.files[0];
    if (!file) return;
    try {
      const text = await file.text();
      let req;
      try { req = JSON.parse(text); } catch (e) { throw new Error(`${file.name} is not valid JSON (${e.message}).`); }
      this.load(req);
      this.err.textContent = '';
      this.on_ok?.(`Imported ${file.name}: ${this.points.length} waypoints.`);
    } catch (e) {
      this.on_error(this.err, 'Import', e);
    } finally {
      input.value = ''; // the same file can be imported again
      input.dataset.imports = String(Number(input.dataset.imports ?? 0) + 1); // tests wait on this
    }
  }

  export_file() {
    let req;
    try { req = this.request(); } catch (e) { this.on_error(this.err, 'Export', e); return; }
    const blob = new Blob([JSON.stringify(req, null, 2) + '\n'], { type: 'application/json' });
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = `motion-${req.mode}.json`;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }
}
