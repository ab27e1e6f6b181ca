// 3D view with three.js: the arm from the measured joint angles, the planned path, the trail of the
// actual path, the waypoints and the safety zones. Renders on demand from the page's rAF loop, only
// when something changed.
// Base frame: z up. Own small orbit control, so no module needs an import map.

import * as THREE from '/vendor/three/build/three.module.js';
import { joint_points } from './kinematics.js';
import { zone_objects, describe } from './zones.js';

const TRAIL_CAP = 6000;      // points; the trail is a ring, oldest points drop
const TRAIL_MIN_STEP_M = 5e-4;

const MIN_RENDER_MS = 30;    // the arm view renders at most ~33 times a second; the plots keep the display rate
// With software WebGL (SwiftShader, llvmpipe) each arm-view frame is rasterised on the CPU by the GPU
// process, and the page's next commit waits for that frame to be read back: a 3D frame made the
// commit twice as long (p50 11 ms against 6 ms) and was behind the one main-thread task over 50 ms
// at 100 Hz telemetry. So in software mode the view renders at most 20 times a second, with
// per-vertex (Lambert) shading instead of per-pixel PBR, and at 0.75 of a CSS pixel.
const MIN_RENDER_MS_SOFTWARE = 50;
const SOFTWARE_PIXEL_RATIO = 0.75;
const POSE_EPS_RAD = 2e-6;   // encoder-level jitter does not cost a render

/** 'none', 'software' (SwiftShader and the like) or 'gpu'. */
function webgl_kind() {
  try {
    const c = document.createElement('canvas');
    const gl = c.getContext('webgl2') || c.getContext('webgl');
    if (!gl) return 'none';
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : '';
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software/i.test(name) ? 'software' : 'gpu';
  } catch { return 'none'; }
}

/** A thin tube along a polyline, or null for fewer than two distinct points. */
function tube_of(points, radius) {
  if (points.length < 2) return null;
  const path = new THREE.CurvePath();
  for (let i = 1; i < points.length; i++) {
    const a = new THREE.Vector3(...points[i - 1]), b = new THREE.Vector3(...points[i]);
    if (a.distanceToSquared(b) > 1e-12) path.add(new THREE.LineCurve3(a, b));
  }
  if (!path.curves.length) return null;
  return new THREE.TubeGeometry(path, Math.min(2000, Math.max(8, points.length * 2)), radius, 6, false);
}

/** A polyline cut into dashes: on_m drawn, off_m left out, along its length. */
function dashes(points, on_m, off_m) {
  const out = [];
  let cur = [], drawing = true, left = on_m;
  for (let i = 1; i < points.length; i++) {
    const a = points[i - 1], b = points[i];
    const len = Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    let s = 0;
    while (len - s > 1e-9) {
      const step = Math.min(left, len - s);
      const f0 = s / len, f1 = (s + step) / len;
      const p0 = a.map((v, k) => v + (b[k] - v) * f0), p1 = a.map((v, k) => v + (b[k] - v) * f1);
      if (drawing) { if (!cur.length) cur.push(p0); cur.push(p1); }
      s += step; left -= step;
      if (left <= 1e-12) {
        if (drawing && cur.length > 1) out.push(cur);
        cur = []; drawing = !drawing; left = drawing ? on_m : off_m;
      }
    }
  }
  if (drawing && cur.length > 1) out.push(cur);
  return out;
}

export class View3D {
  constructor(el, links) {
    this.el = el;
    this.links = links;
    this.dirty = true;
    this.trail_len = 0;
    this.trail_head = 0;
    this.last_trail = null;
    el.dataset.trailPoints = '0';
    el.dataset.pathPoints = '0';
    el.dataset.pathSource = 'none';
    el.dataset.waypoints = '0';
    el.dataset.waypointsInZone = '';
    el.dataset.zones = '0';
    el.dataset.frames = '0';
    const kind = webgl_kind();
    if (kind === 'none') {
      el.dataset.renderer = 'none';
      el.innerHTML = '<p class="fallback">This browser has no WebGL: the 3D view is off. Plots and readouts still work.</p>';
      this.ok = false;
      return;
    }
    this.ok = true;
    el.dataset.renderer = 'webgl';
    el.dataset.webgl = kind;
    // Software WebGL rasterises on the CPU: no multisampling, one pixel a CSS pixel.
    this.renderer = new THREE.WebGLRenderer({ antialias: kind === 'gpu' });
    this.renderer.setPixelRatio(kind === 'gpu' ? Math.min(window.devicePixelRatio || 1, 2) : SOFTWARE_PIXEL_RATIO);
    this.software = kind !== 'gpu';
    this.min_render_ms = this.software ? MIN_RENDER_MS_SOFTWARE : MIN_RENDER_MS;
    this.last_render_ms = -Infinity;
    this.last_q = [NaN, NaN, NaN];
    el.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xe9edf2);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 20);
    this.camera.up.set(0, 0, 1);
    this.orbit = { az: -0.5, el: 0.4, dist: 1.0, target: new THREE.Vector3(0.17, 0, 0.22) };
    this.place_camera();

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, -1, 2);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(1.2, 12, 0x9aa3ad, 0xc8ced5);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in XZ; ours is the XY floor
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.15));

    this.build_arm();
    this.build_lines();
    this.wp_group = new THREE.Group();
    this.scene.add(this.wp_group);
    this.bind_orbit();
    new ResizeObserver(() => this.resize()).observe(el);
    this.resize();
  }

  build_arm() {
    const link_mat = this.software ? new THREE.MeshLambertMaterial({ color: 0xf0a030 })
      : new THREE.MeshStandardMaterial({ color: 0xf0a030, roughness: 0.6, metalness: 0.1 });
    const joint_mat = this.software ? new THREE.MeshLambertMaterial({ color: 0x394350 })
      : new THREE.MeshStandardMaterial({ color: 0x394350, roughness: 0.5 });
    const cyl = new THREE.CylinderGeometry(1, 1, 1, 20);
    this.links_mesh = [0.035, 0.028, 0.022].map((r) => {
      const m = new THREE.Mesh(cyl, link_mat);
      m.userData.r = r;
      this.scene.add(m);
      return m;
    });
    const sph = new THREE.SphereGeometry(1, 20, 14);
    this.joints_mesh = [0.045, 0.04, 0.032, 0.02].map((r) => {
      const m = new THREE.Mesh(sph, joint_mat);
      m.scale.setScalar(r);
      this.scene.add(m);
      return m;
    });
    const base = new THREE.Mesh(new THREE.CylinderGeometry(0.08, 0.09, 0.03, 28), joint_mat);
    base.rotation.x = Math.PI / 2;
    base.position.z = 0.015;
    this.scene.add(base);
    this.ref_marker = new THREE.Mesh(sph, new THREE.MeshBasicMaterial({ color: 0x1f5fbf, transparent: true, opacity: 0.5 }));
    this.ref_marker.scale.setScalar(0.012);
    this.ref_marker.visible = false;
    this.scene.add(this.ref_marker);
    this.tmp_a = new THREE.Vector3(); this.tmp_b = new THREE.Vector3();
    this.up = new THREE.Vector3(0, 1, 0);
  }

  build_lines() {
    this.path_geom = new THREE.BufferGeometry();
    this.path_geom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3), 3));
    this.path_geom.setDrawRange(0, 0);
    // Path, trail and waypoints draw over the arm: a path of a few centimetres sits right at the tool.
    this.path_mat = new THREE.MeshBasicMaterial({ color: 0x1f5fbf, transparent: true, opacity: 0.6, depthTest: false });
    this.path_line = new THREE.Line(this.path_geom, new THREE.LineBasicMaterial({ color: 0x1f5fbf }));
    this.path_line.frustumCulled = false;
    this.scene.add(this.path_line);
    // The trail is drawn from a linear copy of the ring, rebuilt when it changes.
    this.trail_ring = new Float32Array(TRAIL_CAP * 3);
    this.trail_lin = new Float32Array(TRAIL_CAP * 3);
    this.trail_geom = new THREE.BufferGeometry();
    this.trail_attr = new THREE.BufferAttribute(this.trail_lin, 3);
    this.trail_attr.setUsage(THREE.DynamicDrawUsage);
    this.trail_geom.setAttribute('position', this.trail_attr);
    this.trail_geom.setDrawRange(0, 0);
    this.trail_line = new THREE.Line(this.trail_geom, new THREE.LineBasicMaterial({ color: 0xd0451b, depthTest: false }));
    this.trail_line.renderOrder = 11;
    this.trail_line.frustumCulled = false;
    this.scene.add(this.trail_line);
    this.trail_points = new THREE.Points(this.trail_geom, new THREE.PointsMaterial({ color: 0xd0451b, size: 3, sizeAttenuation: false, depthTest: false }));
    this.trail_points.renderOrder = 11;
    this.trail_points.frustumCulled = false;
    this.scene.add(this.trail_points);
    this.trail_changed = false;
  }

  bind_orbit() {
    const c = this.renderer.domElement;
    let drag = null;
    c.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY }; this.user_moved = true; c.setPointerCapture(e.pointerId); });
    c.addEventListener('pointermove', (e) => {
      if (!drag) return;
      this.orbit.az -= (e.clientX - drag.x) * 0.008;
      this.orbit.el = Math.max(-1.4, Math.min(1.5, this.orbit.el + (e.clientY - drag.y) * 0.008));
      drag = { x: e.clientX, y: e.clientY };
      this.place_camera();
    });
    c.addEventListener('pointerup', () => { drag = null; });
    c.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.user_moved = true;
      this.orbit.dist = Math.max(0.3, Math.min(5, this.orbit.dist * Math.exp(e.deltaY * 0.001)));
      this.place_camera();
    }, { passive: false });
  }

  reset_view() {
    this.user_moved = false;
    Object.assign(this.orbit, { az: -0.5, el: 0.4, dist: 1.0 });
    this.orbit.target.set(0.17, 0, 0.22);
    this.place_camera();
  }

  place_camera() {
    if (!this.ok) return;
    const o = this.orbit, ce = Math.cos(o.el);
    this.camera.position.set(o.target.x + o.dist * ce * Math.cos(o.az), o.target.y + o.dist * ce * Math.sin(o.az), o.target.z + o.dist * Math.sin(o.el));
    this.camera.lookAt(o.target);
    this.dirty = true;
  }

  resize() {
    const w = this.el.clientWidth, h = this.el.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  set_links(links) { this.links = links; this.last_q = [NaN, NaN, NaN]; this.dirty = true; }

  /** The arm pose from measured joint angles q, and the reference point x_ref. */
  set_pose(q, x_ref) {
    if (!this.ok || !q) return;
    let moved = false;
    for (let i = 0; i < 3; i++) if (!(Math.abs(q[i] - this.last_q[i]) < POSE_EPS_RAD)) moved = true;
    if (!moved) return;
    for (let i = 0; i < 3; i++) this.last_q[i] = q[i];
    const p = joint_points(q, this.links);
    for (let i = 0; i < 4; i++) this.joints_mesh[i].position.set(p[i][0], p[i][1], p[i][2]);
    for (let i = 0; i < 3; i++) {
      const m = this.links_mesh[i], a = this.tmp_a.set(...p[i]), b = this.tmp_b.set(...p[i + 1]);
      const len = a.distanceTo(b);
      m.position.copy(a).add(b).multiplyScalar(0.5);
      m.scale.set(m.userData.r, Math.max(len, 1e-6), m.userData.r);
      if (len > 1e-9) m.quaternion.setFromUnitVectors(this.up, b.sub(a).normalize());
    }
    if (x_ref) { this.ref_marker.position.set(x_ref[0], x_ref[1], x_ref[2]); this.ref_marker.visible = true; }
    this.dirty = true;
  }

  /** Appends a measured end-effector point to the trail, skipping sub-millimetre moves. */
  add_trail(x) {
    if (!this.ok) return;
    const l = this.last_trail;
    if (l && Math.hypot(x[0] - l[0], x[1] - l[1], x[2] - l[2]) < TRAIL_MIN_STEP_M) return;
    this.last_trail = [x[0], x[1], x[2]];
    const h = this.trail_head * 3;
    this.trail_ring[h] = x[0]; this.trail_ring[h + 1] = x[1]; this.trail_ring[h + 2] = x[2];
    this.trail_head = (this.trail_head + 1) % TRAIL_CAP;
    if (this.trail_len < TRAIL_CAP) this.trail_len++;
    this.trail_changed = true;
  }

  clear_trail() {
    this.trail_len = 0; this.trail_head = 0; this.last_trail = null; this.trail_changed = true;
  }

  /** Replaces the trail with a whole recorded path ([[x,y,z]...]). */
  set_trail(points) {
    this.clear_trail();
    for (const p of points) this.add_trail(p);
  }

  /** The path drawn in blue, [[x,y,z]...] (empty to clear), and its approach dashed before it.
   *  meta: {source: 'plan' | 'running' | 'none', id, status} says what it is, for the label under the view
   *  (status: how a running motion stands, 'running' unless it has already ended). */
  set_path(points, approach = [], meta = { source: points.length ? 'plan' : 'none' }) {
    this.path_meta = { ...meta, status: meta.source === 'running' ? (meta.status ?? 'running') : null };
    this.show_path_label();
    if (!this.ok) return;
    const arr = new Float32Array(Math.max(points.length, 1) * 3);
    points.forEach((p, i) => { arr[3 * i] = p[0]; arr[3 * i + 1] = p[1]; arr[3 * i + 2] = p[2]; });
    this.path_geom.setAttribute('position', new THREE.BufferAttribute(arr, 3));
    this.path_geom.setDrawRange(0, points.length);
    // WebGL draws lines one pixel wide whatever the width: a thin tube makes the plan visible.
    for (const m of this.path_meshes ?? []) { this.scene.remove(m); m.geometry.dispose(); }
    this.path_meshes = [];
    const tube = tube_of(points, 0.0025);
    if (tube) this.add_path_mesh(tube, this.path_mat);
    // The approach (from where the arm is to waypoint 1): dashes of the same tube.
    for (const dash of dashes(approach, 0.006, 0.004)) {
      const t = tube_of(dash, 0.0018);
      if (t) this.add_path_mesh(t, this.approach_mat ??= new THREE.MeshBasicMaterial({ color: 0x7b3fb5, transparent: true, opacity: 0.8, depthTest: false }));
    }
    const all = approach.length ? [...approach, ...points] : points;
    if (all.length >= 2 && !this.user_moved) this.frame_points(all);
    this.el.dataset.pathPoints = String(points.length);
    this.el.dataset.approachPoints = String(approach.length);
    this.el.dataset.pathSource = this.path_meta.source;
    this.el.dataset.pathMotion = meta.id ?? '';
    this.dirty = true;
  }

  add_path_mesh(geometry, material) {
    const m = new THREE.Mesh(geometry, material);
    m.renderOrder = 10;
    this.scene.add(m);
    this.path_meshes.push(m);
  }

  /** The running motion whose path is shown has ended. */
  path_status(id, status) {
    if (this.path_meta?.source !== 'running' || this.path_meta.id !== id) return;
    this.path_meta.status = status;
    this.show_path_label();
  }

  show_path_label() {
    const el = document.querySelector('[data-testid="view-path-label"]');
    if (!el) return;
    const m = this.path_meta ?? { source: 'none' };
    el.textContent = m.source === 'plan' ? 'plan preview (not executed)'
      : m.source === 'running' ? `path of ${m.id}${m.status === 'running' ? ', running' : m.status ? `, ${m.status}` : ''}` : 'no path';
  }

  /** Points the camera at the middle of `points` (until the user moves the view). */
  frame_points(points) {
    const box = new THREE.Box3().setFromPoints(points.map((p) => new THREE.Vector3(...p)));
    const c = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    // Close enough that a path of a few centimetres shows, a little above it so the forearm does not hide it.
    this.orbit.target.set(c.x * 0.8, c.y * 0.8, c.z * 0.9);
    this.orbit.dist = Math.max(0.45, Math.min(1.4, 0.3 + size * 3));
    this.place_camera();
  }

  /** The safety zones (zones.js safety_of), or null to draw none. */
  set_zones(safety) {
    this.el.dataset.zoneNames = (safety?.keep_out ?? []).map((z) => z.name).join(', ');
    const base = '3D view of the arm, the planned path, the actual path and the waypoints';
    this.el.setAttribute('aria-label', safety ? `${base}; safety zones: ${describe(safety)}` : base);
    if (!this.ok) return;
    if (this.zones) {
      this.scene.remove(this.zones);
      this.zones.traverse((o) => { o.geometry?.dispose(); o.material?.map?.dispose(); o.material?.dispose(); });
    }
    const { group, boxes } = zone_objects(THREE, safety);
    this.zones = group;
    this.scene.add(group);
    this.el.dataset.zones = String(boxes);
    this.dirty = true;
  }

  /** The waypoints, [[x,y,z]...], those not three numbers left out; those with in_zone[i] true (they
   *  violate a safety zone) larger and red, their numbers (1-based) in data-waypoints-in-zone. */
  set_waypoints(points, in_zone = []) {
    if (!this.ok) return;
    for (const c of [...this.wp_group.children]) { this.wp_group.remove(c); c.geometry.dispose(); c.material.dispose(); }
    const flagged = [];
    points.forEach((p, i) => {
      if (!p.every(Number.isFinite)) return;
      const bad = Boolean(in_zone[i]);
      if (bad) flagged.push(i + 1);
      const m = new THREE.Mesh(new THREE.SphereGeometry(bad ? 0.01 : 0.007, 14, 10),
        new THREE.MeshBasicMaterial({ color: bad ? 0xc4141b : i === 0 ? 0x0f5a28 : 0x1d7a3a, depthTest: false, transparent: true, opacity: 0.9 }));
      m.renderOrder = 12;
      m.position.set(p[0], p[1], p[2]);
      this.wp_group.add(m);
    });
    this.el.dataset.waypoints = String(this.wp_group.children.length);
    this.el.dataset.waypointsInZone = flagged.join(',');
    this.dirty = true;
  }

  /** Called once per animation frame. */
  frame(now = performance.now()) {
    if (!this.ok) return;
    if (now - this.last_render_ms < this.min_render_ms) return;
    if (this.trail_changed) {
      const n = this.trail_len, start = (this.trail_head - n + TRAIL_CAP) % TRAIL_CAP;
      const first = Math.min(n, TRAIL_CAP - start);
      this.trail_lin.set(this.trail_ring.subarray(start * 3, (start + first) * 3), 0);
      if (first < n) this.trail_lin.set(this.trail_ring.subarray(0, (n - first) * 3), first * 3);
      this.trail_attr.needsUpdate = true;
      this.trail_geom.setDrawRange(0, n);
      this.el.dataset.trailPoints = String(n);
      this.trail_changed = false;
      this.dirty = true;
    }
    if (!this.dirty) return;
    this.last_render_ms = now;
    this.renderer.render(this.scene, this.camera);
    this.el.dataset.frames = String(Number(this.el.dataset.frames) + 1);
    this.dirty = false;
  }
}
