// The motion request editor: waypoint table, parameters, import and export of motion request files.

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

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

export class WaypointEditor {
  constructor({ on_change, get_current_x, on_error, on_ok }) {
    this.points = [];
    this.extra = {};              // fields of an imported file that the editor does not show
    this.on_change = on_change;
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
    this.mode.addEventListener('change', () => { this.show_mode(); this.changed(); });
    for (const el of [this.velocity, this.allowance, this.increment, this.policy, this.accel]) el.addEventListener('change', () => this.changed());
    $('waypoint-add').addEventListener('click', () => {
      const last = this.points[this.points.length - 1] ?? this.get_current_x() ?? [0.3, 0, 0.3];
      this.points.push([last[0], last[1], last[2]]);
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

  show_mode() {
    const m = this.mode.value;
    for (const l of document.querySelectorAll('#motion-panel label[data-mode]')) l.hidden = l.dataset.mode !== m;
  }

  changed() { this.on_change?.(this); }

  set_points(points) { this.points = points.map((p) => [Number(p[0]), Number(p[1]), Number(p[2])]); this.render(); }

  /** Marks the row of waypoint i (for errors that name one), or none with -1. */
  mark_row(i) {
    [...this.tbody.rows].forEach((r, k) => r.classList.toggle('bad', k === i));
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
        const inp = num_input(p[k], `waypoint ${i + 1} ${'xyz'[k]} (m)`, `wp-${'xyz'[k]}-${i}`);
        inp.addEventListener('change', () => {
          const v = Number(inp.value);
          const bad = inp.value.trim() === '' || !Number.isFinite(v);
          inp.setAttribute('aria-invalid', String(bad));
          if (!bad) { this.points[i][k] = v; this.changed(); }
        });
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

  /** The motion request of API.md, or throws an Error saying what is wrong in the editor. */
  request() {
    if (this.points.length < 1) throw new Error('Add at least one waypoint.');
    for (const [i, p] of this.points.entries()) {
      if (!p.every(Number.isFinite)) throw new Error(`Waypoint ${i + 1} has a coordinate that is not a number.`);
    }
    const pos = (el, what) => {
      const v = Number(el.value);
      if (!(v > 0)) throw new Error(`${what} must be a positive number.`);
      return v;
    };
    const mode = this.mode.value;
    const req = { ...this.extra, mode, waypoints: this.points.map((p) => [...p]), velocity: pos(this.velocity, 'Velocity') };
    if (mode === 'high') {
      const a = Number(this.allowance.value);
      if (!(a >= 0)) throw new Error('Allowance must be zero or a positive number.');
      req.allowance = a;
      const t = this.accel.value.trim();
      if (t) {
        const lim = t.split(/[\s,]+/).filter(Boolean).map(Number);
        if (!lim.every((v) => v > 0)) throw new Error('Joint acceleration limits must be positive numbers, one a joint.');
        req.joint_acceleration_limit = lim;
      } else delete req.joint_acceleration_limit;
      delete req.increment; delete req.policy;
    } else {
      req.increment = pos(this.increment, 'Increment');
      req.policy = this.policy.value;
      delete req.allowance; delete req.joint_acceleration_limit;
    }
    return req;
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
    this.show_mode();
    this.set_points(waypoints);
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
