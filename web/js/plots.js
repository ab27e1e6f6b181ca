// Live plots with uPlot. Data arrive in the telemetry ring at any rate; the plots redraw at most once
// per animation frame and only when something changed (frame() is called from the page's rAF loop).

import uPlot from '/vendor/uplot/dist/uPlot.esm.js';

const JOINT_COLORS = ['#1f5fbf', '#d0451b', '#1d7a3a', '#7b3fb5', '#8a6d00', '#00838f'];
const AXIS = ['x', 'y', 'z'];
const DASH = [6, 4];

function fmt(digits) { return (u, v) => (v == null || !Number.isFinite(v) ? '–' : v.toFixed(digits)); }

/** Series specs [{label, col, color, dash, measured}] for the four panels of layout L. */
function panel_specs(L, joint_names) {
  const joints = [], cart = [];
  for (let i = 0; i < L.n; i++) {
    const name = joint_names[i] ?? 'q' + (i + 1);
    joints.push({ label: name + ' ref', col: L.q_ref + i, color: JOINT_COLORS[i % 6], dash: DASH });
    joints.push({ label: name, col: L.q + i, color: JOINT_COLORS[i % 6], measured: true });
  }
  for (let i = 0; i < 3; i++) {
    cart.push({ label: AXIS[i] + ' ref', col: L.x_ref + i, color: JOINT_COLORS[i], dash: DASH });
    cart.push({ label: AXIS[i], col: L.x + i, color: JOINT_COLORS[i], measured: true });
  }
  return {
    joints: { specs: joints, digits: 3 },
    cartesian: { specs: cart, digits: 4 },
    // Speed and error start at zero and never collapse to a zero-height range.
    speed: { specs: [{ label: 'ref', col: L.speed_ref, color: '#1f5fbf', dash: DASH },
      { label: 'measured', col: L.speed, color: '#d0451b', measured: true }], digits: 4, floor: 0.01 },
    error: { specs: [{ label: '|x − x_ref|', col: L.err, color: '#b3261e', measured: true }], digits: 3, floor: 0.5 },
  };
}

export class Plots {
  /** els: {joints, cartesian, speed, error} containers. */
  constructor(els, L, joint_names, { on_user_zoom } = {}) {
    this.L = L;
    this.window_s = 20;
    this.paused = false;
    this.static = null;         // a dataset shown instead of live telemetry
    this.drawn = { src: null, version: -1, from: -1 };
    this.on_user_zoom = on_user_zoom;
    this.syncing = false;
    this.panels = [];
    const specs = panel_specs(L, joint_names);
    for (const key of ['joints', 'cartesian', 'speed', 'error']) this.panels.push(this.make(els[key], specs[key]));
    const ro = new ResizeObserver(() => this.resize());
    for (const p of this.panels) ro.observe(p.el);
    // A panel scrolled out of sight costs nothing; it catches up when it comes back.
    const io = new IntersectionObserver((entries) => {
      for (const e of entries) {
        const p = this.panels.find((x) => x.el === e.target);
        if (p) { p.visible = e.isIntersecting; if (p.visible) this.drawn.version = -1; }
      }
    });
    for (const p of this.panels) io.observe(p.el);
  }

  make(el, { specs, digits, floor }) {
    const series = [{ label: 't (s)', value: fmt(2) }];
    for (const s of specs) {
      series.push({ label: s.label, stroke: s.color, width: s.measured ? 1.5 : 1.2, dash: s.dash, value: fmt(digits), points: { show: false } });
    }
    const opts = {
      width: Math.max(el.clientWidth, 200), height: Math.max(el.clientHeight - 46, 100),
      pxAlign: 0,
      scales: { x: { time: false }, ...(floor ? { y: { range: (u, min, max) => [0, Math.max(max * 1.1, floor)] } } : {}) },
      series,
      axes: [{ size: 30, values: (u, ticks) => ticks.map((v) => v.toFixed(1)) },
        { size: 52, values: (u, ticks) => ticks.map((v) => +v.toFixed(digits)) }],
      legend: { live: true },
      cursor: { sync: { key: 'telerobot-x', setSeries: false }, drag: { x: true, y: false, setScale: true } },
      hooks: {
        setSelect: [(u) => { if (u.select.width > 3) { this.paused = true; this.on_user_zoom?.(); } }],
        setScale: [(u, key) => this.sync_zoom(u, key)],
      },
    };
    const empty = [new Float64Array(0)];
    for (let i = 0; i < specs.length; i++) empty.push(new Float64Array(0));
    const u = new uPlot(opts, empty, el);
    el.addEventListener('dblclick', () => this.set_paused(false));
    el.dataset.points = '0';
    return { el, u, specs, visible: true };
  }

  /** Zooming one panel zooms all four to the same time span. */
  sync_zoom(u, key) {
    if (key !== 'x' || this.syncing || !this.paused) return;
    this.syncing = true;
    const { min, max } = u.scales.x;
    for (const p of this.panels) if (p.u !== u) p.u.setScale('x', { min, max });
    this.syncing = false;
  }

  resize() {
    for (const p of this.panels) {
      const w = p.el.clientWidth, h = p.el.clientHeight;
      if (w > 0 && h > 0) p.u.setSize({ width: w, height: Math.max(h - 46, 100) });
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
    this.drawn.version = -1;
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
      p.u.setData(data, true);
      p.el.dataset.points = String(t.length);
    }
    this.drawn = { src, version: ring.version, from };
    return true;
  }
}
