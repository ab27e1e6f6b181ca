// Browser tests of the safety zones in the console (issue 8): the zones of GET /api/v1/robot drawn in
// the 3D view, a waypoint typed into one marked with the reason and refused before anything is sent,
// a leg the server refuses marking both of its ends, and an older server without zones drawing none.
// Debian's Chromium (headless, playwright-core) against a real telerobotd on loopback.

import { test, before, after, afterEach } from 'node:test';
import assert from 'node:assert/strict';
import { start_server, launch_browser, open_console, tid, OPERATOR_TOKEN } from './harness.mjs';
import { take_lock, import_request, page_fetch, ready, SHORT_MOTION } from './helpers.mjs';
import { safety_of, zone_violation, rows_of_zone_message } from '../../web/js/zones.js';

let server, browser, safety, shoulder;
const it = (name, fn) => test(name, { timeout: 60_000 }, fn);
let shared = null; // one operator page for the tests that need no other
const contexts = [];

before(async () => {
  server = await start_server();
  browser = await launch_browser();
});

afterEach(async () => {
  for (const c of contexts.splice(0)) await c.close().catch(() => {});
});

after(async () => {
  await shared?.context.close().catch(() => {});
  await browser?.close();
  await server?.stop();
});

/** The operator page, with `safety` from GET /api/v1/robot; page errors since the last call. */
async function open() {
  if (!shared) {
    shared = await open_console(browser, server, OPERATOR_TOKEN);
    await ready(shared.page);
    const robot = (await page_fetch(shared.page, 'GET', '/api/v1/robot')).body;
    safety = robot?.safety;
    shoulder = [0, 0, robot?.links?.shoulder_height_m ?? 0.25];
  }
  shared.errors.length = 0;
  return shared;
}

const rows = (page) => page.locator(`${tid('waypoints-table')} tbody tr`);
const classes = (page, cls) => rows(page).evaluateAll((trs, c) => trs.map((r) => r.classList.contains(c)), cls);

// Where the zones are comes from GET /api/v1/robot; the points are made from them, and only from them.
const COMFORTABLE_REACH_M = 0.35;      // between the folded (0.13 m) and the stretched arm (0.5 m)
const norm = (v) => Math.hypot(...v);

/** The keep-out the tests use: "base column" when the robot has one, else its first. */
function keep_out() {
  assert.ok(safety?.keep_out?.length, 'the robot has a keep-out zone');
  return safety.keep_out.find((k) => k.name === 'base column') ?? safety.keep_out[0];
}

/** A point 1 cm inside the keep-out `z` that the arm could reach: of a grid over the box, the one
 *  nearest to a comfortable distance from the shoulder, in front of the arm rather than behind it
 *  (the waist turns 150° either way). */
function point_in(z) {
  let best = null;
  const f = [0, 0.25, 0.5, 0.75, 1];
  for (const a of f) for (const b of f) for (const c of f) {
    const p = [a, b, c].map((t, k) => z.min[k] + 0.01 + t * (z.max[k] - z.min[k] - 0.02));
    const d = Math.abs(norm(p.map((v, k) => v - shoulder[k])) - COMFORTABLE_REACH_M) + 0.1 * Math.abs(Math.atan2(p[1], p[0]));
    if (!best || d < best.d) best = { p, d };
  }
  return best.p;
}

/** Two points outside the keep-out `z` whose straight leg crosses it through point_in(z): 3 cm beyond
 *  its faces each way, sideways to the shoulder (so neither is much farther from it than the inner point). */
function leg_through(z) {
  const c = point_in(z);
  const r = [c[0] - shoulder[0], c[1] - shoulder[1]];
  const d = [-r[1] / norm(r), r[0] / norm(r), 0];
  const exit = (sign) => Math.min(...[0, 1].filter((k) => d[k] !== 0).map((k) => ((sign * d[k] > 0 ? z.max[k] : z.min[k]) - c[k]) / (sign * d[k])));
  return [1, -1].map((sign) => c.map((v, k) => v + sign * (exit(sign) + 0.03) * d[k]));
}

async function type_waypoint(page, row, p) {
  for (const [k, axis] of ['x', 'y', 'z'].entries()) await page.locator(tid(`wp-${axis}-${row}`)).fill(String(+p[k].toFixed(4)));
}

/** Records the page's plan and motion requests from now on. */
function watch_posts(page) {
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST' && /\/api\/v1\/(plans|motions)/.test(r.url())) posts.push(r.url()); });
  return posts;
}

test('the page judges a point as the server does, and finds the rows its refusals name', () => {
  const zones = safety_of({ safety: { workspace: { min: [-0.5, -0.5, 0.05], max: [0.5, 0.5, 0.8] },
    keep_out: [{ name: 'base column', min: [-0.1, -0.1, 0], max: [0.1, 0.1, 0.3] }, { name: 'bad', min: [1, 0, 0], max: [0, 1, 1] }], margin_m: 0.01 } });
  assert.equal(zones.keep_out.length, 1, 'a box whose min passes its max is left out');
  assert.equal(zone_violation([0.3, 0, 0.3], zones), null);
  assert.equal(zone_violation([0.05, 0, 0.1], zones)?.text, "inside keep-out zone 'base column'");
  assert.equal(zone_violation([0.1, 0, 0.1], zones)?.text, "inside keep-out zone 'base column'", 'its faces belong to it');
  assert.equal(zone_violation([0.3, 0, 0.02], zones)?.text, 'outside the workspace (z below 0.05 m)');
  assert.equal(zone_violation([0.3, 0.5, 0.3], zones), null, "the workspace's faces are in it");
  assert.equal(zone_violation([NaN, 0, 0.1], zones), null, 'an empty cell is refused on its own');
  assert.equal(safety_of({}), null, 'an older server: no zones');
  assert.deepEqual(rows_of_zone_message("waypoint 3 (0.050, 0.000, 0.100) is inside keep-out zone 'base column'"), [2]);
  assert.deepEqual(rows_of_zone_message("leg 2 (waypoint 2 to 3) passes (0.040, 0.000, 0.060), inside keep-out zone 'base column'"), [1, 2]);
  assert.deepEqual(rows_of_zone_message('the approach from where the arm is to waypoint 1 passes (0.1, 0, 0.1)'), [0]);
});

it('the zones of GET /api/v1/robot are drawn in the 3D view where the server has them, each keep-out named', async () => {
  const { page, errors } = await open();
  assert.ok(safety?.workspace && Array.isArray(safety.keep_out), 'the server reports its safety zones');
  const view = page.locator(tid('view-3d'));
  assert.equal(await view.getAttribute('data-zones'), String(1 + safety.keep_out.length), 'the workspace and every keep-out');
  const names = safety.keep_out.map((k) => k.name);
  assert.equal(await view.getAttribute('data-zone-names'), names.join(', '));
  assert.ok(await page.locator(tid('view-zones-legend')).isVisible());
  assert.equal(await page.locator(tid('view-zones-label')).textContent(), `keep-out: ${names.join(', ')}`);
  assert.match(await page.locator(tid('view-zones-legend')).getAttribute('title'), new RegExp(`workspace ${
    [0, 1, 2].map((k) => +(safety.workspace.max[k] - safety.workspace.min[k]).toPrecision(4)).join(' × ')} m`));
  // In the base frame as the server gives it (the scene's z is up): the boxes' corners are the zones'.
  const drawn = await page.evaluate(() => window.telerobot.view.zones.children.map((o) => {
    o.geometry.computeBoundingBox();
    const b = o.geometry.boundingBox;
    return { name: o.name, type: o.type, min: b.min.toArray(), max: b.max.toArray(), opacity: o.material.opacity, at: o.position.toArray() };
  }));
  const close = (a, b) => a.every((v, k) => Math.abs(v - b[k]) < 1e-6);
  const ws = drawn.find((o) => o.name === 'workspace');
  assert.equal(ws.type, 'LineSegments', 'the workspace is a wireframe');
  assert.ok(close(ws.min, safety.workspace.min) && close(ws.max, safety.workspace.max), `workspace drawn at ${JSON.stringify(ws)}`);
  for (const k of safety.keep_out) {
    const m = drawn.find((o) => o.name === `keep-out ${k.name}`);
    assert.equal(m?.type, 'Mesh', `keep-out '${k.name}' is a box`);
    assert.ok(m.opacity > 0 && m.opacity < 0.5, 'translucent');
    assert.ok(close(m.min, k.min) && close(m.max, k.max) && close(m.at, [0, 0, 0]), `keep-out drawn at ${JSON.stringify(m)}`);
  }
  assert.deepEqual(errors, []);
});

it('a waypoint typed into the keep-out is marked with the reason and its marker turns red; Plan and Execute refuse it without a request; a valid waypoint clears it', async () => {
  const { page, errors } = await open();
  await take_lock(page);
  await import_request(page, SHORT_MOTION);
  assert.deepEqual(await classes(page, 'zone'), [false, false, false, false], 'the short motion is clear of the zones');
  const posts = watch_posts(page);

  const zone = keep_out();
  await type_waypoint(page, 1, point_in(zone));
  const why = `inside keep-out zone '${zone.name}'`;
  assert.deepEqual(await classes(page, 'zone'), [false, true, false, false], 'marked as it is typed');
  assert.equal(await rows(page).nth(1).getAttribute('data-zone'), why);
  assert.equal(await page.locator(tid('zone-warning-1')).textContent(), `Waypoint 2 is ${why}.`);
  assert.equal(await page.locator(tid('wp-x-1')).getAttribute('aria-invalid'), 'true');
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-waypoints-in-zone'), '2', 'its marker in the 3D view');

  await page.locator(tid('plan-button')).click();
  await page.locator(tid('editor-error')).filter({ hasText: `Waypoint 2 is ${why}: move it out of the zone.` }).waitFor({ timeout: 2000 });
  assert.deepEqual(await classes(page, 'bad'), [false, true, false, false]);
  assert.notEqual(await page.locator(tid('plan-info')).getAttribute('data-state'), 'ok');
  await page.locator(tid('execute-button')).click();
  await page.locator(tid('error-banner')).filter({ hasText: `Waypoint 2 is ${why}` }).waitFor({ timeout: 2000 });
  await page.waitForTimeout(300);
  assert.deepEqual(posts, [], 'nothing was sent');

  // Below the workspace: the other kind of zone, with the limit named.
  await type_waypoint(page, 1, [0.30, 0.0, safety.workspace.min[2] - 0.02]);
  assert.match(await rows(page).nth(1).getAttribute('data-zone'), /^outside the workspace \(z below -?[\d.]+ m\)$/);

  await type_waypoint(page, 1, SHORT_MOTION.waypoints[1]);
  assert.deepEqual(await classes(page, 'zone'), [false, false, false, false], 'a valid waypoint clears the mark');
  assert.equal(await page.locator(tid('zone-warnings')).textContent(), '');
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-waypoints-in-zone'), '');
  await page.locator(tid('plan-button')).click();
  await page.locator(tid('plan-info')).filter({ hasText: 'Planned' }).waitFor({ timeout: 20000 });
  assert.deepEqual(await classes(page, 'bad'), [false, false, false, false]);
  assert.deepEqual(errors, []);
});

it('a leg through a keep-out between allowed waypoints: the server refuses it (422 safety_zone) and both ends of the leg are marked', async () => {
  const { page, errors } = await open();
  const zone = keep_out();
  const req = { mode: 'high', waypoints: [[0.30, 0.0, 0.34], ...leg_through(zone)], velocity: 0.05, allowance: 0.002 };
  for (const p of req.waypoints) assert.equal(zone_violation(p, safety_of({ safety })), null, `${p} is allowed`);
  const answer = await page_fetch(page, 'POST', '/api/v1/plans', req);
  assert.equal(answer.status, 422, JSON.stringify(answer.body?.error ?? 'planned'));
  assert.equal(answer.body.error.code, 'safety_zone', answer.body.error.message);
  assert.match(answer.body.error.message, /leg 2 \(waypoint 2 to 3\)/);
  await import_request(page, req, 'through-a-keep-out.json');
  assert.deepEqual(await classes(page, 'zone'), [false, false, false], 'each waypoint on its own is allowed');
  await page.locator(tid('plan-button')).click();
  await page.locator(tid('motion-error')).filter({ hasText: zone.name }).waitFor({ timeout: 10000 });
  assert.deepEqual(await classes(page, 'bad'), [false, true, true], 'the rows of the leg');
  assert.deepEqual(errors, []);
});

it('a server that reports no zones: nothing is drawn and no waypoint is marked', async () => {
  const context = await browser.newContext({ ignoreHTTPSErrors: true, viewport: { width: 1440, height: 1000 } });
  contexts.push(context);
  let zones = null;
  await context.route('**/api/v1/robot', async (route) => {
    const res = await route.fetch();
    const { safety: real, ...robot } = await res.json();
    zones = real;
    await route.fulfill({ response: res, json: robot });
  });
  const page = await context.newPage();
  await page.goto(`${server.url}/#token=${OPERATOR_TOKEN}`);
  await page.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-zones'), '0');
  assert.ok(await page.locator(tid('view-zones-legend')).isHidden());
  await import_request(page, SHORT_MOTION);
  safety ??= zones;
  shoulder ??= [0, 0, 0.25];
  await type_waypoint(page, 1, point_in(keep_out()));
  assert.deepEqual(await classes(page, 'zone'), [false, false, false, false]);
});
