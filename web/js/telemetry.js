// Telemetry store: every sample updates the "latest" readouts; samples at most every `plot_dt_s`
// go into a bounded ring for the plots and the 3D trail. Bounded: memory stays flat however long it runs.
// Live rows are stamped with this computer's clock (the server's t plus an estimated offset), the
// time base the event log uses too; plans and records keep their motion time.

import { ColumnRing } from './ring.js';

/** Column layout for n joints:
 *  t | q[n] | q_ref[n] | x[3] | x_ref[3] | speed | speed_ref | err_um | qd[n] | qd_ref[n] | u[n] | qe_mrad[n] */
export function layout(n) {
  const L = { n, t: 0, q: 1, q_ref: 1 + n, x: 1 + 2 * n, x_ref: 4 + 2 * n };
  L.speed = 7 + 2 * n; L.speed_ref = 8 + 2 * n; L.err = 9 + 2 * n;
  L.qd = 10 + 2 * n; L.qd_ref = 10 + 3 * n; L.u = 10 + 4 * n; L.qe = 10 + 5 * n; L.ncols = 10 + 6 * n;
  return L;
}

/** Builds rows of the layout from (t, q, q_ref, x, x_ref, u) and derives speeds and errors. */
export class RowBuilder {
  constructor(L) {
    this.L = L;
    this.row = new Float64Array(L.ncols);
    this.prev_t = NaN;
    this.prev_x = [NaN, NaN, NaN];
    this.prev_xr = [NaN, NaN, NaN];
    this.prev_q = new Float64Array(L.n).fill(NaN);
    this.prev_qr = new Float64Array(L.n).fill(NaN);
  }
  reset() { this.prev_t = NaN; }
  /** t: the plotted time; t_src: the sample's own clock, which the derivatives use (default t). */
  build(t, q, q_ref, x, x_ref, u, t_src = t) {
    const L = this.L, r = this.row, n = L.n;
    r[L.t] = t;
    const dt = t_src - this.prev_t;
    const ok = dt > 0 && dt < 1;
    for (let i = 0; i < n; i++) {
      r[L.q + i] = q[i]; r[L.q_ref + i] = q_ref[i];
      r[L.qd + i] = ok ? (q[i] - this.prev_q[i]) / dt : 0;
      r[L.qd_ref + i] = ok ? (q_ref[i] - this.prev_qr[i]) / dt : 0;
      r[L.u + i] = u ? u[i] : NaN;
      r[L.qe + i] = (q_ref[i] - q[i]) * 1000;
      this.prev_q[i] = q[i]; this.prev_qr[i] = q_ref[i];
    }
    let e2 = 0;
    for (let i = 0; i < 3; i++) {
      r[L.x + i] = x[i]; r[L.x_ref + i] = x_ref[i];
      const d = x[i] - x_ref[i]; e2 += d * d;
    }
    r[L.err] = Math.sqrt(e2) * 1e6;
    if (ok) {
      let a = 0, b = 0;
      for (let i = 0; i < 3; i++) {
        const dx = x[i] - this.prev_x[i], dr = x_ref[i] - this.prev_xr[i];
        a += dx * dx; b += dr * dr;
      }
      r[L.speed] = Math.sqrt(a) / dt; r[L.speed_ref] = Math.sqrt(b) / dt;
    } else {
      r[L.speed] = 0; r[L.speed_ref] = 0;
    }
    this.prev_t = t_src;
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
    this.last_kept_t = -Infinity;  // server t of the last kept row
    this.offset_s = null;      // this computer's clock (s since 1970) minus the server's t
    this.last_wall = -Infinity;
  }

  clear() { this.ring.clear(); this.builder.reset(); this.last_kept_t = -Infinity; this.offset_s = null; this.last_wall = -Infinity; }

  /** This computer's time (s since 1970) of a server time t. The offset follows the smallest
   *  delay seen (a late message must not move the clock) and drifts up slowly otherwise. */
  wall(t) { return this.offset_s === null ? NaN : t + this.offset_s; }

  track_offset(t_last) {
    const o = Date.now() / 1000 - t_last;
    if (this.offset_s === null || o < this.offset_s) this.offset_s = o;
    else this.offset_s += (o - this.offset_s) * 0.002;
  }

  /** One telemetry message: keeps every sample's newest value, stores one per plot_dt_s. */
  ingest(msg) {
    const samples = msg.samples;
    if (!Array.isArray(samples) || samples.length === 0) return;
    const last = samples[samples.length - 1];
    if (typeof last.t === 'number' && last.t < this.last_kept_t) this.clear(); // the server restarted its clock
    if (typeof last.t === 'number') this.track_offset(last.t);
    for (let k = 0; k < samples.length; k++) {
      const s = samples[k];
      if (typeof s.t !== 'number' || !s.q || !s.x) continue;
      this.samples++;
      this.last_cycle = s.cycle ?? this.last_cycle;
      if (s.t - this.last_kept_t >= this.plot_dt_s - 1e-9) {
        const w = Math.max(s.t + this.offset_s, this.last_wall + 1e-6); // never backwards on screen
        this.ring.push(this.builder.build(w, s.q, s.q_ref ?? s.q, s.x, s.x_ref ?? s.x, s.u ?? null, s.t));
        this.last_kept_t = s.t;
        this.last_wall = w;
      }
    }
    this.latest = last;
    this.latest_version++;
  }
}

/** A static dataset (a plan preview or a recorded motion) in the same layout, for the plots.
 *  `kind`: 'plan' (no measurement: only reference signals) or 'record'. */
export function static_dataset(n, rows_fn, count, kind) {
  const L = layout(n);
  const ring = new ColumnRing(Math.max(count, 1), L.ncols);
  const b = new RowBuilder(L);
  for (let i = 0; i < count; i++) {
    const r = rows_fn(i);
    ring.push(b.build(r.t, r.q, r.q_ref, r.x, r.x_ref, r.u ?? null));
  }
  return { L, ring, label: kind, time: 'motion' };
}
