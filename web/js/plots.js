// Live plots with uPlot. Data arrive in the telemetry ring at any rate; the plots redraw at most once
// per animation frame and only when something changed (frame() is called from the page's rAF loop).
// Time: live data on this computer's clock (as the event log, whose events are marked on the plots);
// a plan preview or a record in motion time (s from the motion's start, the approach before 0).

import uPlot from '/vendor/uplot/dist/uPlot.esm.js';
import { clock, clock_ms } from './words.js';
import { robust_max } from './scale.js';

const COLORS = ['#1f5fbf', '#d0451b', '#1d7a3a', '#7b3fb5', '#8a6d00', '#00838f'];
const AXIS = ['x', 'y', 'z'];
const DASH = [6, 4];
const PLOT_H = 170;
const PLOT_H_PHONE = 140;
const MARKER_CAP = 60;
// Tick steps: whole seconds on the clock (no "12:00:01, 12:00:01"), finer in motion time.
const WALL_INCRS = [1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 1800, 3600];
const MOTION_INCRS = [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600];
const MARKER_COLORS = { estop: '#c4141b', fault: '#c4141b', watchdog: '#c4141b', stopped: '#d08700', motion_started: '#1d7a3a', motion_done: '#1f5fbf' };

function fmt(digits) { return (u, v) => (v == null || !Number.isFinite(v) ? '–' : v.toFixed(digits)); }

function ref_and_measured(names, col_ref, col, n) {
  const out = [];
  for (let i = 0; i < n; i++) {
    out.push({ label: names[i] + ' ref', col: col_ref + i, color: COLORS[i % 6], dash: DASH });
    out.push({ label: names[i], col: col + i, color: COLORS[i % 6], measured: true });
  }
  return out;
}

/** The picker's signals for the fifth plot. */
export function signal_specs(L, names, key) {
  const n = L.n;
  if (key === 'u') {
    return { unit: 'rad/s', digits: 4, specs: names.slice(0, n).map((nm, i) => ({ label: 'u ' + nm, col: L.u + i, color: COLORS[i % 6], measured: true })),
      note_live: 'Servo commands are in the records only: open one from the history (Plot).' };
  }
  if (key === 'qe') {
    return { unit: 'mrad', digits: 4, specs: names.slice(0, n).map((nm, i) => ({ label: nm, col: L.qe + i, color: COLORS[i % 6], measured: true })) };
  }
  return { unit: 'rad/s', digits: 4, specs: ref_and_measured(names, L.qd_ref, L.qd, n) };
}

/** Series specs [{label, col, color, dash, measured}] and units of the four fixed panels. */
function panel_specs(L, joint_names) {
  const names = Array.from({ length: L.n }, (_, i) => joint_names[i] ?? 'q' + (i + 1));
  return {
    joints: { unit: 'rad', digits: 3, specs: ref_and_measured(names, L.q_ref, L.q, L.n) },
    cartesian: { unit: 'm', digits: 4, specs: ref_and_measured(AXIS, L.x_ref, L.x, 3) },
    // Speed starts at zero; a spike of a sample or two does not set its scale (scale.js).
    speed: { unit: 'm/s', digits: 4, floor: 0.01, robust: true, specs: [{ label: 'ref', col: L.speed_ref, color: '#1f5fbf', dash: DASH },
      { label: 'measured', col: L.speed, color: '#d0451b', measured: true }] },
    // Tracking errors are µm: the scale follows them down to 0.5 µm.
    error: { unit: 'µm', digits: 2, floor: 0.5, specs: [{ label: '|x − x_ref|', col: L.err, color: '#b3261e', measured: true }] },
  };
}

export class Plots {
  /** els: {joints, cartesian, speed, error, signal} containers. */
  constructor(els, L, joint_names, { on_user_zoom, on_clip } = {}) {
    this.L = L;
    this.names = Array.from({ length: L.n }, (_, i) => joint_names[i] ?? 'q' + (i + 1));
    this.window_s = 20;
    this.paused = false;
    this.static = null;         // a dataset shown instead of live telemetry
    this.drawn = { src: null, version: -1, from: -1 };
    this.on_user_zoom = on_user_zoom;
    this.on_clip = on_clip;
    this.syncing = false;
    this.time = 'wall';         // 'wall' (live) or 'motion' (plan, record)
    this.markers = [];          // [{t (wall s), kind}]
    this.tops = new Map();      // panel -> y maximum in use (robust panels)
    this.panels = [];
    const specs = panel_specs(L, joint_names);
    for (const key of ['joints', 'cartesian', 'speed', 'error']) this.panels.push(this.make(key, els[key], specs[key]));
    this.signal_el = els.signal;
    this.set_signal('qd');
    this.ro = new ResizeObserver(() => this.resize());
    for (const p of this.panels) this.ro.observe(p.el);
    // A panel scrolled out of sight costs nothing; it catches up when it comes back.
    this.io = new IntersectionObserver((entries) => {
      for (const e of entries) {
        const p = this.panels.find((x) => x.el === e.target);
        if (p) { p.visible = e.isIntersecting; if (p.visible) this.drawn.version = -1; }
      }
    });
    for (const p of this.panels) this.io.observe(p.el);
  }

  height() { return window.innerWidth < 600 ? PLOT_H_PHONE : PLOT_H; }

  make(key, el, { specs, digits, floor, unit, robust }) {
    const series = [{ label: 'time', value: (u, v) => this.fmt_time(v, true) }];
    for (const s of specs) {
      series.push({ label: s.label, stroke: s.color, width: s.measured ? 1.5 : 1.2, dash: s.dash, value: fmt(digits), points: { show: false } });
    }
    const panel = { key, el, specs, visible: true, unit, top: floor ?? null };
    const range = floor !== undefined
      ? (u, min, max) => [0, Math.max((robust ? panel.top ?? max : max) * 1.1, floor)]
      : undefined;
    const opts = {
      width: Math.max(el.clientWidth, 200), height: this.height(),
      pxAlign: 0,
      scales: { x: { time: false }, ...(range ? { y: { range } } : {}) },
      series,
      axes: [{ size: 42, label: () => this.time_label(), incrs: () => (this.time === 'wall' ? WALL_INCRS : MOTION_INCRS), labelSize: 16, labelGap: 0, font: '11px system-ui, sans-serif', labelFont: '11px system-ui, sans-serif',
        values: (u, ticks) => ticks.map((v) => this.fmt_time(v, false)) },
      { size: 58, label: unit, labelSize: 16, labelGap: 0, font: '11px system-ui, sans-serif', labelFont: '11px system-ui, sans-serif',
        values: (u, ticks) => ticks.map((v) => +v.toFixed(Math.max(digits, 2))) }],
      legend: { live: true },
      cursor: { sync: { key: 'telerobot-x', setSeries: false }, drag: { x: true, y: false, setScale: true } },
      hooks: {
        setSelect: [(u) => { if (u.select.width > 3) { this.paused = true; this.on_user_zoom?.(); } }],
        setScale: [(u, k) => this.sync_zoom(u, k)],
        draw: [(u) => this.draw_marks(u)],
      },
    };
    const empty = [new Float64Array(0)];
    for (let i = 0; i < specs.length; i++) empty.push(new Float64Array(0));
    panel.u = new uPlot(opts, empty, el);
    el.addEventListener('dblclick', () => this.set_paused(false));
    el.dataset.points = '0';
    el.dataset.unit = unit;
    return panel;
  }

  /** The fifth plot shows the signal the picker chose. */
  set_signal(key) {
    const old = this.panels.find((p) => p.key === 'signal');
    if (old) { old.u.destroy(); this.panels.splice(this.panels.indexOf(old), 1); this.ro?.unobserve(old.el); this.io?.unobserve(old.el); }
    const spec = signal_specs(this.L, this.names, key);
    const p = this.make('signal', this.signal_el, spec);
    p.note_live = spec.note_live ?? '';
    p.signal = key;
    this.panels.push(p);
    this.ro?.observe(p.el);
    this.io?.observe(p.el);
    this.apply_kind();
    this.drawn.version = -1;
    this.signal_el.dataset.signal = key;
  }

  time_label() { return this.time === 'wall' ? "time (this computer's clock)" : 'motion time (s)'; }

  fmt_time(v, precise) {
    if (v == null || !Number.isFinite(v)) return '–';
    if (this.time === 'wall') return precise ? clock_ms(v * 1000) : clock(v * 1000);
    return v.toFixed(precise ? 3 : 1);
  }

  /** Events on the live plots, at their time on this computer's clock. */
  add_marker(t_wall_s, kind) {
    this.markers.push({ t: t_wall_s, kind });
    if (this.markers.length > MARKER_CAP) this.markers.shift();
    if (this.time === 'wall') this.drawn.version = -1;
  }

  draw_marks(u) {
    const ctx = u.ctx, { top, height } = u.bbox;
    const xmin = u.scales.x.min, xmax = u.scales.x.max;
    if (xmin == null || xmax == null) return;
    ctx.save();
    if (this.time === 'motion' && xmin < 0) {
      // The approach: from wherever the arm is to waypoint 1, before motion time 0.
      const x0 = u.valToPos(xmin, 'x', true), x1 = u.valToPos(Math.min(0, xmax), 'x', true);
      ctx.fillStyle = 'rgba(123, 63, 181, 0.08)';
      ctx.fillRect(x0, top, x1 - x0, height);
      ctx.fillStyle = '#7b3fb5';
      ctx.font = `${Math.round(11 * devicePixelRatio)}px system-ui, sans-serif`;
      ctx.fillText('approach', x0 + 4 * devicePixelRatio, top + 12 * devicePixelRatio);
    }
    if (this.time === 'wall') {
      ctx.setLineDash([3 * devicePixelRatio, 3 * devicePixelRatio]);
      ctx.lineWidth = devicePixelRatio;
      for (const m of this.markers) {
        if (m.t < xmin || m.t > xmax) continue;
        const x = u.valToPos(m.t, 'x', true);
        ctx.strokeStyle = MARKER_COLORS[m.kind] ?? '#5b6570';
        ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + height); ctx.stroke();
      }
    }
    ctx.restore();
  }

  /** Zooming one panel zooms all to the same time span. */
  sync_zoom(u, key) {
    if (key !== 'x' || this.syncing || !this.paused) return;
    this.syncing = true;
    const { min, max } = u.scales.x;
    for (const p of this.panels) if (p.u !== u) p.u.setScale('x', { min, max });
    this.syncing = false;
  }

  resize() {
    const h = this.height();
    for (const p of this.panels) {
      const w = p.el.clientWidth;
      if (w > 0 && (Math.abs(p.u.width - w) > 1 || p.u.height !== h)) p.u.setSize({ width: w, height: h });
    }
  }

  set_window(s) { this.window_s = s; this.drawn.version = -1; }

  set_paused(p) {
    this.paused = p;
    this.drawn.version = -1; // redraw on resume, resetting any zoom
  }

  /** Show a static dataset (plan preview or record); null returns to live telemetry. */
  set_static(ds) {
    this.static = ds;
    this.paused = false;
    this.time = ds ? 'motion' : 'wall';
    this.apply_kind();
    this.drawn.version = -1;
  }

  /** A plan has no measurement: only its reference signals are drawn. */
  apply_kind() {
    const plan = this.static?.label === 'plan';
    for (const p of this.panels) {
      p.specs.forEach((s, i) => { if (s.measured) p.u.setSeries(i + 1, { show: !plan }); });
      const all_measured = p.specs.every((s) => s.measured);
      let note = plan && all_measured ? 'no measurement in a plan' : '';
      if (!note && p.note_live && !this.static) note = p.note_live;
      if (note) p.el.dataset.note = note; else delete p.el.dataset.note;
    }
    const el = document.querySelector('[data-testid="signal-note"]');
    const sig = this.panels.find((p) => p.key === 'signal');
    if (el) el.textContent = sig?.el.dataset.note ?? '';
  }

  /** Called once per animation frame with the live dataset; returns true when it drew. */
  frame(live) {
    const src = this.static ?? live;
    if (!src) return false;
    if (this.paused && this.drawn.src === src) return false;
    const ring = src.ring;
    if (this.drawn.src === src && this.drawn.version === ring.version) return false;
    let from = 0;
    if (src === live && ring.len > 0) from = ring.lower_bound(this.L.t, ring.last(this.L.t) - this.window_s);
    const cols = ring.views(from);
    const t = cols[this.L.t];
    for (const p of this.panels) {
      if (!p.visible) continue;
      const data = [t];
      for (const s of p.specs) data.push(cols[s.col]);
      if (p.key === 'speed') this.scale_robust(p, data);
      p.u.setData(data, true);
      p.el.dataset.points = String(t.length);
    }
    this.drawn = { src, version: ring.version, from };
    return true;
  }

  /** The speed plot's top: the largest value that is not a lone spike. */
  scale_robust(p, data) {
    let top = 0, peak = 0;
    const plan = this.static?.label === 'plan';
    for (let k = 1; k < data.length; k++) {
      if (plan && p.specs[k - 1].measured) continue;
      const r = robust_max(data[k]);
      top = Math.max(top, r.top); peak = Math.max(peak, r.peak);
    }
    p.top = top;
    const clipped = peak > Math.max(top * 1.1, 0.01) * 1.05;
    p.el.dataset.clipped = String(clipped);
    this.on_clip?.(clipped ? peak : null);
  }
}
