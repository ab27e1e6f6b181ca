// Telemetry store: every sample updates the "latest" readouts; samples at most every `plot_dt_s`
// go into a bounded ring for the plots and the 3D trail. Bounded: memory stays flat however long it runs.

import { ColumnRing } from './ring.js';

/** Column layout for n joints: t | q[n] | q_ref[n] | x[3] | x_ref[3] | speed | speed_ref | err_mm */
export function layout(n) {
  const L = { n, t: 0, q: 1, q_ref: 1 + n, x: 1 + 2 * n, x_ref: 4 + 2 * n };
  L.speed = 7 + 2 * n; L.speed_ref = 8 + 2 * n; L.err = 9 + 2 * n; L.ncols = 10 + 2 * n;
  return L;
}

/** Builds rows of the layout from (t, q, q_ref, x, x_ref) and derives speed and tracking error. */
export class RowBuilder {
  constructor(L) {
    this.L = L;
    this.row = new Float64Array(L.ncols);
    this.prev_t = NaN;
    this.prev_x = [NaN, NaN, NaN];
    this.prev_xr = [NaN, NaN, NaN];
  }
  reset() { this.prev_t = NaN; }
  build(t, q, q_ref, x, x_ref) {
    const L = this.L, r = this.row;
    r[L.t] = t;
    for (let i = 0; i < L.n; i++) { r[L.q + i] = q[i]; r[L.q_ref + i] = q_ref[i]; }
    let e2 = 0;
    for (let i = 0; i < 3; i++) {
      r[L.x + i] = x[i]; r[L.x_ref + i] = x_ref[i];
      const d = x[i] - x_ref[i]; e2 += d * d;
    }
    r[L.err] = Math.sqrt(e2) * 1000;
    const dt = t - this.prev_t;
    if (dt > 0 && dt < 1) {
      let a = 0, b = 0;
      for (let i = 0; i < 3; i++) {
        const dx = x[i] - this.prev_x[i], dr = x_ref[i] - this.prev_xr[i];
        a += dx * dx; b += dr * dr;
      }
      r[L.speed] = Math.sqrt(a) / dt; r[L.speed_ref] = Math.sqrt(b) / dt;
    } else {
      r[L.speed] = 0; r[L.speed_ref] = 0;
    }
    this.prev_t = t;
    for (let i = 0; i < 3; i++) { this.prev_x[i] = x[i]; this.prev_xr[i] = x_ref[i]; }
    return r;
  }
}

export class Telemetry {
  constructor(n, { plot_dt_s = 0.01, window_cap_s = 120 } = {}) {
    this.L = layout(n);
    this.plot_dt_s = plot_dt_s;
    this.ring = new ColumnRing(Math.ceil(window_cap_s / plot_dt_s), this.L.ncols);
    this.builder = new RowBuilder(this.L);
    this.latest = null;        // the newest sample object as received
    this.latest_version = 0;
    this.samples = 0;          // samples received, all of them
    this.last_cycle = -1;
    this.last_kept_t = -Infinity;
  }

  clear() { this.ring.clear(); this.builder.reset(); this.last_kept_t = -Infinity; }

  /** One telemetry message: keeps every sample's newest value, stores one per plot_dt_s. */
  ingest(msg) {
    const samples = msg.samples;
    if (!Array.isArray(samples) || samples.length === 0) return;
    for (let k = 0; k < samples.length; k++) {
      const s = samples[k];
      if (typeof s.t !== 'number' || !s.q || !s.x) continue;
      if (s.t < this.last_kept_t) this.clear(); // the server restarted its clock
      this.samples++;
      this.last_cycle = s.cycle ?? this.last_cycle;
      if (s.t - this.last_kept_t >= this.plot_dt_s - 1e-9) {
        this.ring.push(this.builder.build(s.t, s.q, s.q_ref ?? s.q, s.x, s.x_ref ?? s.x));
        this.last_kept_t = s.t;
      }
    }
    this.latest = samples[samples.length - 1];
    this.latest_version++;
  }
}

/** A static dataset (a plan preview or a recorded motion) in the same layout, for the plots. */
export function static_dataset(n, rows_fn, count, label) {
  const L = layout(n);
  const ring = new ColumnRing(Math.max(count, 1), L.ncols);
  const b = new RowBuilder(L);
  for (let i = 0; i < count; i++) {
    const r = rows_fn(i);
    ring.push(b.build(r.t, r.q, r.q_ref, r.x, r.x_ref));
  }
  return { L, ring, label };
}
