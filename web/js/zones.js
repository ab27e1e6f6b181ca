// Cartesian safety zones (GET /api/v1/robot `safety`): the workspace box the tool must stay in and the
// keep-out boxes it must stay out of. Metres, robot base frame, z up, axis-aligned. The checks are pure
// functions (no DOM, no three.js), so they run in node too; zone_objects draws the zones with the
// three.js it is handed. The server checks the whole path (legs with their rounded corners) and stays
// the authority; the page checks the waypoints as they are typed.

const AXES = 'xyz';

function box_of(b) {
  if (!b || !Array.isArray(b.min) || !Array.isArray(b.max) || b.min.length !== 3 || b.max.length !== 3) return null;
  const min = b.min.map(Number), max = b.max.map(Number);
  if (![...min, ...max].every(Number.isFinite) || min.some((v, k) => v > max[k])) return null;
  return { min, max };
}

/** The zones of a robot description, or null when the server reports none (older servers).
 *  {workspace: {min, max} | null, keep_out: [{name, min, max}], margin_m}; malformed boxes are left out. */
export function safety_of(robot) {
  const s = robot?.safety;
  if (!s || typeof s !== 'object') return null;
  const workspace = box_of(s.workspace);
  const keep_out = (Array.isArray(s.keep_out) ? s.keep_out : []).map((z, i) => {
    const b = box_of(z);
    return b && { name: typeof z.name === 'string' && z.name ? z.name : `keep-out ${i + 1}`, ...b };
  }).filter(Boolean);
  if (!workspace && !keep_out.length) return null;
  return { workspace, keep_out, margin_m: Number.isFinite(Number(s.margin_m)) ? Number(s.margin_m) : 0 };
}

function fmt(v) { return String(+Number(v).toPrecision(4)); }

/** True when p is in the box, its faces included (as the server counts a keep-out). */
export function inside(p, box) {
  return [0, 1, 2].every((k) => p[k] >= box.min[k] && p[k] <= box.max[k]);
}

/** What takes p out of the workspace: ["z below 0.05 m", ...], empty when p is in it. */
export function outside_workspace(p, ws) {
  const out = [];
  for (let k = 0; k < 3; k++) {
    if (p[k] < ws.min[k]) out.push(`${AXES[k]} below ${fmt(ws.min[k])} m`);
    else if (p[k] > ws.max[k]) out.push(`${AXES[k]} above ${fmt(ws.max[k])} m`);
  }
  return out;
}

/**
 * Why the point p = [x, y, z] is not allowed, or null when it is (or when there are no zones, or p is
 * not three numbers: an empty cell is refused on its own). The first reason found, workspace first:
 * {kind: 'workspace' | 'keep_out', zone: name | null, text: "outside the workspace (z below 0.05 m)"
 * | "inside keep-out zone 'base column'"}.
 */
export function zone_violation(p, safety) {
  if (!safety || !Array.isArray(p) || p.length !== 3 || !p.every(Number.isFinite)) return null;
  if (safety.workspace) {
    const out = outside_workspace(p, safety.workspace);
    if (out.length) return { kind: 'workspace', zone: null, text: `outside the workspace (${out.join(', ')})` };
  }
  for (const z of safety.keep_out) {
    if (inside(p, z)) return { kind: 'keep_out', zone: z.name, text: `inside keep-out zone '${z.name}'` };
  }
  return null;
}

/** Waypoint rows (0-based) that a safety_zone refusal names: "waypoint 3 is inside ...", and for a
 *  leg both of its ends: "leg 2 (waypoint 2 to 3) leaves ...", "the leg from waypoint 2 to waypoint 3". */
export function rows_of_zone_message(message) {
  const m = String(message ?? '');
  const leg = /waypoints? (\d+) (?:to|and) (?:waypoint )?(\d+)/i.exec(m);
  if (leg) return [Number(leg[1]) - 1, Number(leg[2]) - 1];
  const wp = /waypoint (\d+)/i.exec(m);
  return wp ? [Number(wp[1]) - 1] : [];
}

/** One line for the legend and the 3D view's label: "keep-out: base column, table; workspace 0.6 × 0.6 × 0.5 m". */
export function describe(safety) {
  if (!safety) return '';
  const parts = [];
  if (safety.keep_out.length) parts.push(`keep-out: ${safety.keep_out.map((z) => z.name).join(', ')}`);
  const w = safety.workspace;
  if (w) parts.push(`workspace ${[0, 1, 2].map((k) => fmt(w.max[k] - w.min[k])).join(' × ')} m`);
  return parts.join('; ');
}

// ---- drawing (three.js is passed in, so this module also loads in node) -------------------------

const WORKSPACE_COLOR = 0x5b6570;
const KEEP_OUT_COLOR = 0xc4141b;
const LABEL_HEIGHT = 0.045; // of the view's height, whatever the distance (no size attenuation)

/** A text label that always faces the camera, the same size on the screen at any zoom. */
function label_sprite(THREE, text) {
  const c = document.createElement('canvas');
  const px = 28, pad = 6;
  const g = c.getContext('2d');
  g.font = `600 ${px}px system-ui, sans-serif`;
  c.width = Math.ceil(g.measureText(text).width) + 2 * pad; c.height = px + 2 * pad;
  g.font = `600 ${px}px system-ui, sans-serif`; // resizing the canvas reset it
  g.fillStyle = 'rgba(255,255,255,0.8)'; g.fillRect(0, 0, c.width, c.height);
  g.fillStyle = '#8a0f14'; g.textBaseline = 'middle'; g.fillText(text, pad, c.height / 2);
  const tex = new THREE.CanvasTexture(c);
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true, sizeAttenuation: false }));
  s.scale.set(LABEL_HEIGHT * c.width / c.height, LABEL_HEIGHT, 1);
  s.center.set(0.5, 0); // its lower edge at its position: above the box, not across its top
  s.renderOrder = 13;
  return s;
}

function box_geometry(THREE, b) {
  const g = new THREE.BoxGeometry(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
  g.translate((b.min[0] + b.max[0]) / 2, (b.min[1] + b.max[1]) / 2, (b.min[2] + b.max[2]) / 2);
  return g;
}

/**
 * The zones as three.js objects in the base frame (the view's scene is the base frame, z up):
 * the workspace as a thin wireframe, each keep-out a translucent red box with its edges and its name.
 * Returns {group, boxes} with `boxes` the number of zone boxes drawn.
 */
export function zone_objects(THREE, safety) {
  const group = new THREE.Group();
  group.name = 'safety zones';
  if (!safety) return { group, boxes: 0 };
  if (safety.workspace) {
    const edges = new THREE.EdgesGeometry(box_geometry(THREE, safety.workspace));
    const line = new THREE.LineSegments(edges, new THREE.LineBasicMaterial({ color: WORKSPACE_COLOR, transparent: true, opacity: 0.55 }));
    line.name = 'workspace';
    group.add(line);
  }
  const fill = new THREE.MeshBasicMaterial({ color: KEEP_OUT_COLOR, transparent: true, opacity: 0.16, depthWrite: false, side: THREE.DoubleSide });
  const edge = new THREE.LineBasicMaterial({ color: KEEP_OUT_COLOR, transparent: true, opacity: 0.7 });
  for (const z of safety.keep_out) {
    const geom = box_geometry(THREE, z);
    const mesh = new THREE.Mesh(geom, fill);
    mesh.name = `keep-out ${z.name}`;
    mesh.renderOrder = 5; // after the opaque arm, before the path drawn over everything
    mesh.add(new THREE.LineSegments(new THREE.EdgesGeometry(geom), edge));
    const label = label_sprite(THREE, z.name);
    label.position.set((z.min[0] + z.max[0]) / 2, (z.min[1] + z.max[1]) / 2, z.max[2]);
    mesh.add(label);
    group.add(mesh);
  }
  return { group, boxes: (safety.workspace ? 1 : 0) + safety.keep_out.length };
}
