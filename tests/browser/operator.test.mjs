// Browser tests of what the operator sees and does (issue 11): the E-STOP banner and the controls it
// turns off, inputs refused by name and the server's bounds, plans that never outlive their request,
// plots, held and repeated jogs, the running motion for observers, and the phone layout.
// Debian's Chromium (headless, playwright-core) against a real telerobotd on loopback.

import { test, before, after, afterEach } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { start_server, launch_browser, open_console, tid, repo_root, OPERATOR_TOKEN, OBSERVER_TOKEN } from './harness.mjs';
import { measured, settle, take_lock, import_request, page_fetch, dist, ready, SHORT_MOTION } from './helpers.mjs';
import { robust_max } from '../../web/js/scale.js';
import { rows_named, human } from '../../web/js/words.js';
import { group_motions } from '../../web/js/history.js';

let server, browser;
const it = (name, fn) => test(name, { timeout: 180_000 }, fn);
const contexts = [];
const shots = path.join(repo_root, 'docs/screenshots');

before(async () => {
  server = await start_server();
  browser = await launch_browser();
  mkdirSync(shots, { recursive: true });
});

afterEach(async () => {
  for (const c of contexts.splice(0)) await c.close().catch(() => {});
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function open(token = OPERATOR_TOKEN, opts) {
  const c = await open_console(browser, server, token, opts);
  contexts.push(c.context);
  if (token === OPERATOR_TOKEN) await ready(c.page);
  return c;
}

const COMMANDS = ['plan-button', 'execute-button', 'jog-x-plus', 'jog-x-minus', 'jog-y-plus', 'jog-y-minus', 'jog-z-plus', 'jog-z-minus'];

/** The page's own reason for a disabled control: its title and aria-description. */
async function reason(page, id) {
  return page.locator(tid(id)).evaluate((b) => ({ disabled: b.disabled, title: b.title, aria: b.getAttribute('aria-description') ?? '' }));
}

it('E-STOP: a banner across the page says what happened and that Reset leaves it; commands are off with the reason until Reset, which clears the errors it caused', async () => {
  const { page, errors } = await open();
  await take_lock(page);
  await settle(page);
  await import_request(page, { ...SHORT_MOTION, velocity: 0.03 });
  await page.locator(tid('execute-button')).click();
  // Past the approach and a part of the motion proper, so that it has moved when it is stopped.
  await page.waitForFunction(() => document.querySelector('[data-testid=motion-progress]').value > 0.2, null, { timeout: 20000 });
  const id = await page.locator(tid('motion-progress-text')).getAttribute('data-motion-id');
  assert.match(id, /^m-/);
  await page.keyboard.press('Escape');

  const banner = page.locator(tid('safety-banner'));
  await banner.waitFor({ state: 'visible', timeout: 3000 });
  const text = await banner.textContent();
  assert.match(text, /E-STOP/);
  assert.match(text, /Reset/, 'says that Reset leaves it');
  assert.ok(text.includes(id), `names the motion it stopped: ${text}`);
  const box = await banner.boundingBox();
  const width = page.viewportSize().width;
  assert.ok(box.width >= width - 20 && box.x <= 10, `across the page: ${JSON.stringify(box)}`);
  assert.ok(box.y < 200, 'at the top');

  for (const c of COMMANDS) {
    const r = await reason(page, c);
    assert.ok(r.disabled, `${c} disabled in E-STOP`);
    assert.match(r.title, /E-STOP.*Reset/, `${c} says why: ${r.title}`);
    assert.equal(r.aria, r.title, `${c}: the reason for screen readers too`);
  }
  assert.match(await page.locator('[data-why]').first().textContent(), /E-STOP/);
  assert.ok(await page.locator(tid('estop-button')).isEnabled(), 'E-STOP itself stays');
  assert.ok(await page.locator(tid('reset-button')).isEnabled());
  // A jog key in E-STOP: refused on the page, in words (an error the E-STOP caused).
  const x0 = await measured(page);
  await page.locator('body').click({ position: { x: 5, y: 900 } });
  await page.keyboard.press('ArrowUp');
  await page.locator(tid('jog-error')).filter({ hasText: 'E-STOP' }).waitFor({ timeout: 2000 });
  await page.waitForTimeout(400);
  assert.ok(dist(await measured(page), x0) < 1e-4, 'no jog in E-STOP');
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: path.join(shots, 'estop-banner.png') });

  // The stopped motion's "moved" is what it moved, less than its planned path.
  const row = page.locator(`${tid('motion-row')}[data-motion-id="${id}"][data-status=stopped]`);
  await row.waitFor({ timeout: 10000 });
  const moved = Number(await row.locator(tid('motion-distance')).textContent());
  const motion = (await page_fetch(page, 'GET', `/api/v1/motions/${id}`)).body;
  assert.ok(moved > 0 && moved < motion.summary.path_length_m - 0.01, `moved ${moved} m of a planned ${motion.summary.path_length_m} m`);
  assert.ok(Math.abs(moved - motion.summary.distance_m) < 0.0006, 'the measured distance');

  await page.locator(tid('banner-reset')).click();
  await banner.waitFor({ state: 'hidden', timeout: 5000 });
  assert.notEqual(await page.locator(tid('controller-state')).textContent(), 'estop');
  for (const c of COMMANDS) assert.ok(await page.locator(tid(c)).isEnabled(), `${c} enabled after Reset`);
  assert.equal(await page.locator(tid('jog-error')).textContent(), '', 'the errors of the E-STOP are cleared');
  assert.ok(await page.locator(tid('error-banner')).isHidden(), 'and the error banner');
  assert.deepEqual(errors, []);
});

it('an emptied waypoint cell is refused by name (nothing is sent); the bounds are shown next to the fields and enforced; a plan never outlives its request; the editor survives a reload', async () => {
  const { page } = await open();
  await import_request(page, SHORT_MOTION);
  const posts = [];
  page.on('request', (r) => { if (r.method() === 'POST' && r.url().includes('/api/v1/plans')) posts.push(r.url()); });
  await page.locator(tid('wp-y-1')).fill('');
  await page.locator(tid('plan-button')).click();
  await page.locator(tid('editor-error')).filter({ hasText: /Waypoint 2, y is empty/ }).waitFor({ timeout: 2000 });
  assert.equal(await page.locator(tid('wp-y-1')).getAttribute('aria-invalid'), 'true');
  assert.equal(await page.evaluate(() => document.activeElement?.dataset.testid), 'wp-y-1', 'the cell has the focus');
  const marked = await page.locator(`${tid('waypoints-table')} tbody tr`).evaluateAll((rows) => rows.map((r) => r.classList.contains('bad')));
  assert.deepEqual(marked, [false, true, false, false]);
  await page.waitForTimeout(300);
  assert.deepEqual(posts, [], 'no plan request with a hidden old value');
  assert.notEqual(await page.locator(tid('plan-info')).getAttribute('data-state'), 'ok');

  // Bounds from GET /api/v1/robot, next to the fields; the jog step's maximum is the increment's.
  const b = (await page_fetch(page, 'GET', '/api/v1/robot')).body.request_bounds;
  assert.match(await page.locator(tid('velocity-bounds')).textContent(), new RegExp(`${b.velocity_m_s.min}.*${b.velocity_m_s.max} m/s`));
  assert.match(await page.locator(tid('jog-step-bounds')).textContent(), new RegExp(`${b.increment_m.min}.*${b.increment_m.max} m`));
  assert.equal(await page.locator(tid('jog-step-input')).getAttribute('max'), String(b.increment_m.max));
  await page.locator(tid('wp-y-1')).fill('0.04');
  await page.locator(tid('velocity-input')).fill(String(b.velocity_m_s.max * 2));
  await page.locator(tid('plan-button')).click();
  await page.locator(tid('editor-error')).filter({ hasText: `Velocity must be between ${b.velocity_m_s.min} and ${b.velocity_m_s.max} m/s` }).waitFor({ timeout: 2000 });
  assert.deepEqual(posts, []);
  await take_lock(page);
  const x0 = await settle(page);
  await page.locator(tid('jog-step-input')).fill(String(b.increment_m.max * 2));
  await page.locator('body').click({ position: { x: 5, y: 900 } });
  await page.keyboard.press('ArrowUp');
  await page.locator(tid('jog-error')).filter({ hasText: `Jog step must be between ${b.increment_m.min} and ${b.increment_m.max} m` }).waitFor({ timeout: 2000 });
  await page.waitForTimeout(400);
  assert.ok(dist(await measured(page), x0) < 1e-4, 'a step over the maximum is not sent');
  await page.locator(tid('jog-step-input')).fill('0.01');

  // Plan, then edit: the plan shown is gone with the request it described.
  await page.locator(tid('velocity-input')).fill('0.05');
  await page.locator(tid('plan-button')).click();
  await page.locator(`${tid('plan-info')}[data-state=ok]`).waitFor({ timeout: 20000 });
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-path-source'), 'plan');
  await page.locator(tid('wp-x-2')).fill('0.271');
  await page.locator(tid('wp-x-2')).press('Tab');
  await page.locator(`${tid('plan-info')}[data-state=outdated]`).waitFor({ timeout: 2000 });
  assert.doesNotMatch(await page.locator(tid('plan-info')).textContent(), /^Planned/);
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-path-source'), 'none', 'the outdated preview is off the 3D view');
  assert.equal(await page.locator(tid('plot-source')).getAttribute('data-source'), 'live');

  // A plan that fails after one that worked: no "Planned" left over.
  await page.locator(tid('plan-button')).click();
  await page.locator(`${tid('plan-info')}[data-state=ok]`).waitFor({ timeout: 20000 });
  await page.locator(tid('wp-z-3')).fill('5.3');
  await page.locator(tid('plan-button')).click();
  await page.locator(`${tid('plan-info')}[data-state=failed]`).waitFor({ timeout: 20000 });
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-path-source'), 'none');
  await page.locator(tid('wp-z-3')).fill('0.34');
  await page.locator(tid('wp-z-3')).press('Tab');

  // Reload: the editor comes back as it was.
  await page.reload();
  await page.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 4);
  assert.equal(await page.locator(tid('wp-x-2')).inputValue(), '0.271');
  assert.equal(await page.locator(tid('velocity-input')).inputValue(), '0.05');
});

it('plots: units on every axis, one time base with the event log, the tracking error in µm scaled to it, a signal picker, and a preview of planned signals only (approach included)', async () => {
  const { page } = await open();
  await take_lock(page);
  await settle(page);
  const units = await page.evaluate(() => window.telerobot.plots.panels.map((p) => [p.key, p.u.axes[1].label, p.u.axes[0].label(p.u)]));
  assert.deepEqual(units.map((u) => u[1]), ['rad', 'm', 'm/s', 'µm', 'rad/s']);
  for (const u of units) assert.match(u[2], /this computer's clock/, `${u[0]}: the live time base is named`);
  assert.match(await page.locator(tid('plot-timebase')).textContent(), /event log/);

  await import_request(page, { ...SHORT_MOTION, waypoints: [[0.30, 0.0, 0.30], ...SHORT_MOTION.waypoints.slice(1)] });
  await page.locator(tid('plan-button')).click();
  await page.locator(`${tid('plan-info')}[data-state=ok]`).waitFor({ timeout: 20000 });
  const pv = await page.evaluate(() => window.telerobot.plots.panels.filter((p) => p.visible).map((p) => ({
    key: p.key, t0: p.u.data[0][0], time: p.u.axes[0].label(p.u),
    shown: p.specs.map((s, i) => [s.measured === true, p.u.series[i + 1].show]) })));
  assert.ok(pv.length >= 3, 'the plots on screen');
  for (const p of pv) {
    assert.ok(p.t0 < 0, `${p.key}: the approach comes before motion time 0`);
    assert.match(p.time, /motion time/);
    for (const [measured_series, shown] of p.shown) if (measured_series) assert.equal(shown, false, `${p.key}: nothing measured in a plan`);
  }
  assert.ok(Number(await page.locator(tid('view-3d')).getAttribute('data-approach-points')) > 1, 'the approach in 3D');

  await page.locator(tid('execute-button')).click();
  await page.locator(`${tid('motion-progress-text')}[data-status=done]`).waitFor({ timeout: 30000 });
  await page.locator(tid('plot-error')).scrollIntoViewIfNeeded();
  await page.waitForTimeout(300);
  const err = await page.evaluate(() => {
    const p = window.telerobot.plots.panels.find((x) => x.key === 'error');
    const d = p.u.data[1]; let m = 0; for (const v of d) if (v > m) m = v;
    return { top: p.u.scales.y.max, max: m };
  });
  assert.ok(err.max > 0.1 && err.max < 200, `tracking errors of µm: ${err.max}`);
  assert.ok(err.top < Math.max(err.max * 1.5, 1), `the scale follows them (${err.top} µm for ${err.max} µm)`);

  // The event log and the plot share this computer's clock.
  const logged = (await page.locator(`${tid('event-log')} li[data-event=motion_done]`).first().textContent()).slice(0, 8);
  const marks = await page.evaluate(() => window.telerobot.plots.markers.filter((m) => m.kind === 'motion_done').map((m) => m.t));
  const label = await page.evaluate((t) => window.telerobot.plots.fmt_time(t, false), marks[marks.length - 1]);
  assert.equal(label, logged, 'an event is at the same time on the plot as in the log');

  // Servo commands: picked, from the record.
  await page.locator(tid('plot-signal')).selectOption('u');
  await page.locator(`${tid('motion-row')}[data-status=done]`).first().locator(tid('motion-open')).click();
  await page.locator(`${tid('plot-source')}[data-source=record]`).waitFor({ timeout: 10000 });
  await page.locator(tid('plot-signal-chart')).scrollIntoViewIfNeeded();
  await page.waitForTimeout(300);
  const u = await page.evaluate(() => {
    const p = window.telerobot.plots.panels.find((x) => x.key === 'signal');
    return { labels: p.u.series.slice(1).map((s) => s.label), finite: p.u.data.slice(1).map((c) => Array.from(c).filter(Number.isFinite).length), nonzero: p.u.data.slice(1).some((c) => Array.from(c).some((v) => Math.abs(v) > 1e-4)) };
  });
  assert.ok(u.labels.every((l) => l.startsWith('u ')), `servo command series: ${u.labels}`);
  assert.ok(u.finite.every((n) => n > 100) && u.nonzero, 'the record\'s servo commands are drawn');
  await page.locator(tid('plot-signal')).selectOption('qd');
  const qd = await page.evaluate(() => window.telerobot.plots.panels.find((x) => x.key === 'signal').u.series.length);
  assert.equal(qd, 1 + 6, 'joint velocities: reference and measured of three joints');
});

it('a lone spike does not set the speed scale; server errors name rows; jog sessions fold into groups (pure functions)', () => {
  const flat = Float64Array.from({ length: 200 }, (_, i) => (i > 50 && i < 150 ? 0.03 : 0));
  flat[100] = 5;
  const r = robust_max(flat);
  assert.ok(Math.abs(r.top - 0.03) < 1e-12 && r.peak === 5, JSON.stringify(r));
  const wide = Float64Array.from({ length: 20 }, (_, i) => (i >= 8 && i <= 10 ? 1 : 0));
  assert.equal(robust_max(wide).top, 1, 'three samples are not a spike');
  assert.deepEqual(rows_named('limits_violated on the leg from waypoint 2 to waypoint 3'), [1, 2]);
  assert.deepEqual(rows_named('waypoint 4: point (1.5, 0, 0.3) is out of reach'), [3]);
  assert.equal(human({ code: 'invalid_field', message: "field 'velocity' must be between 0.001 and 0.5 m/s, got 0.9" }),
    'Velocity must be between 0.001 and 0.5 m/s, got 0.9.');
  assert.doesNotMatch(human({ code: 'estop_active', message: 'reset first (POST /api/v1/reset)' }), /POST|api/);
  const ms = [{ id: 'm-6', source: 'live' }, { id: 'm-5', source: 'live' }, { id: 'm-4', source: 'request' }, { id: 'm-3', source: 'live' }];
  const g = group_motions(ms, 'all');
  assert.deepEqual(g.map((i) => (i.group ? i.motions.map((m) => m.id) : i.motion.id)), [['m-6', 'm-5'], 'm-4', ['m-3']]);
  assert.deepEqual(group_motions(ms, 'request').map((i) => i.motion.id), ['m-4']);
});

it('jog: a held key moves on while held and the arm stops within a few mm of the release; five quick presses of 1 cm move 5 cm', async () => {
  const { page } = await open();
  await take_lock(page);
  await page.locator(tid('jog-step-input')).fill('0.01');
  await page.locator(tid('jog-velocity-input')).fill('0.05');
  assert.match(await page.locator(tid('keys-hold')).textContent(), /hold.*release to stop/is, 'the Keys panel says so');
  await page.locator('body').click({ position: { x: 5, y: 900 } });
  const x0 = await settle(page);

  // Where the page shows the arm at the moment a key or button is let go: what the operator sees.
  const mark_release = () => page.evaluate(() => {
    const mark = () => { window.__at_release = [...window.telerobot.telemetry.latest.x]; };
    document.addEventListener('keyup', mark, { capture: true, once: true });
    document.addEventListener('pointerup', mark, { capture: true, once: true });
  });
  const released_at = () => page.evaluate(() => window.__at_release);
  await mark_release();
  await page.keyboard.down('ArrowLeft'); // +y, held
  const track = [];
  const t0 = Date.now();
  while (Date.now() - t0 < 1600) { await page.waitForTimeout(100); track.push([(Date.now() - t0) / 1000, (await measured(page))[1]]); }
  await page.keyboard.up('ArrowLeft');
  const at_release = await released_at();
  const rest = await settle(page);
  const held = at_release[1] - x0[1];
  assert.ok(held > 0.03, `moved ${held.toFixed(4)} m while held (step 0.01 m)`);
  const late = track.filter(([t]) => t > 0.8);
  const speed = (late[late.length - 1][1] - late[0][1]) / (late[late.length - 1][0] - late[0][0]);
  assert.ok(speed > 0.03 && speed < 0.07, `moving on at about the jog speed: ${speed.toFixed(4)} m/s`);
  // A few mm at 5 cm/s: the page's picture lags by a telemetry batch (20 ms), STOP takes a round
  // trip to the loop, then the arm decelerates within its limits.
  const FEW_MM = 0.006;
  const overshoot = dist(rest, at_release);
  assert.ok(overshoot < FEW_MM, `stopped within ${(overshoot * 1000).toFixed(1)} mm of the release`);
  assert.ok(Math.abs(rest[0] - x0[0]) < 0.001 && Math.abs(rest[2] - x0[2]) < 0.001, 'other axes unchanged');

  // The same with a jog button held down (mouse, touch): moves on, stops at the release.
  await page.locator(tid('jog-x-minus')).hover();
  await mark_release();
  await page.mouse.down();
  await page.waitForTimeout(1200);
  await page.mouse.up();
  const btn_release = await released_at();
  const btn_rest = await settle(page);
  assert.ok(rest[0] - btn_release[0] > 0.025, `button held: ${(rest[0] - btn_release[0]).toFixed(4)} m`);
  assert.ok(dist(btn_rest, btn_release) < FEW_MM, `button released: stopped within ${(dist(btn_rest, btn_release) * 1000).toFixed(1)} mm`);
  await page.locator(tid('jog-x-plus')).hover();
  await page.mouse.down();
  await page.waitForTimeout(1200);
  await page.mouse.up();
  await page.locator('body').click({ position: { x: 5, y: 900 } });

  // Five presses, each while the ones before still move: none is dropped, the targets add up.
  const x1 = await settle(page);
  for (let i = 0; i < 5; i++) { await page.keyboard.press('ArrowRight'); await page.waitForTimeout(60); } // -y
  await page.waitForTimeout(300);
  const x2 = await settle(page);
  assert.ok(Math.abs(x2[1] - x1[1] + 0.05) < 0.001, `five presses of 1 cm: ${((x1[1] - x2[1]) * 100).toFixed(2)} cm`);
  assert.ok(Math.abs(x2[0] - x1[0]) < 0.001 && Math.abs(x2[2] - x1[2]) < 0.001, 'other axes unchanged');
  assert.equal(await page.locator(tid('jog-error')).textContent(), '');
  assert.equal(await page.locator(tid('jog-target')).textContent(), '–', 'no target shown once the jog is over');

  // The jog sessions are one group in the history, not rows that bury the planned runs.
  await page.locator(tid('history-refresh')).click();
  const group = page.locator(tid('jog-group')).first();
  await group.waitFor({ timeout: 5000 });
  assert.equal(await page.locator(`${tid('motion-row')}[data-source=live]`).count(), 0, 'jog sessions folded');
  await group.locator(tid('jog-group-toggle')).click();
  assert.ok(await page.locator(`${tid('motion-row')}[data-source=live]`).count() >= 1, 'and unfolded on demand');
});

it('a jog target the server refuses is never shown as the target, and the arm does not go there', async () => {
  const { page } = await open();
  await take_lock(page);
  const x0 = await settle(page);
  // Every text the target shows, however briefly (a 1 cm jog can end before a poll sees it).
  await page.evaluate((sel) => {
    const el = document.querySelector(sel);
    window.__jogTargets = [];
    new MutationObserver(() => window.__jogTargets.push(el.textContent)).observe(el, { childList: true, characterData: true, subtree: true });
  }, tid('jog-target'));
  const shown = () => page.evaluate(() => window.__jogTargets.filter((t) => / m$/.test(t)));
  // What an old page let through (z = 5.3 m): the server refuses it, the page must not show it.
  await page.evaluate(() => window.telerobot.jog.press(2, 5.0, 0.05));
  await page.locator(tid('jog-error')).filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  const refused = await page.locator(tid('jog-error')).textContent();
  assert.doesNotMatch(refused, /POST|\/api\//, `worded for people: ${refused}`);
  await page.waitForTimeout(500);
  assert.equal(await page.locator(tid('jog-target')).textContent(), '–', 'no refused target shown');
  assert.deepEqual(await shown(), [], 'no refused target shown, not even for a moment');
  assert.ok(dist(await measured(page), x0) < 1e-4, 'the arm stayed');
  // The next press starts from where the arm is, not from the refused target.
  await page.locator('body').click({ position: { x: 5, y: 900 } });
  await page.keyboard.press('PageDown');
  await page.waitForFunction(() => window.__jogTargets.some((t) => / m$/.test(t)), null, { timeout: 5000 });
  const target = (await shown())[0].replace(' m', '').split(', ').map(Number);
  assert.ok(Math.abs(target[2] - (x0[2] - 0.01)) < 0.001, `the accepted target is shown: ${target}`);
  const x1 = await settle(page);
  assert.ok(Math.abs(x1[2] - x0[2] + 0.01) < 0.0015);
  await page.keyboard.press('PageUp');
  await settle(page);
});

it('an observer sees the running motion\'s path and progress, also when it opens mid-motion; the pages share the motion\'s end', async () => {
  const { page: op } = await open();
  await take_lock(op);
  await settle(op);
  const early = await open(OBSERVER_TOKEN);
  const o1 = early.page;
  assert.equal(await o1.locator(tid('view-3d')).getAttribute('data-waypoints'), '0', 'no observer-side default waypoints');
  // Slow enough that a page opened at 15 % still finds it running on a loaded machine.
  await import_request(op, { ...SHORT_MOTION, velocity: 0.015 });
  await op.locator(tid('execute-button')).click();
  await o1.locator(`${tid('view-3d')}[data-path-source=running]`).waitFor({ timeout: 10000 });
  const id = await o1.locator(tid('view-3d')).getAttribute('data-path-motion');
  assert.match(id, /^m-/);
  assert.ok(Number(await o1.locator(tid('view-3d')).getAttribute('data-path-points')) > 20, 'the planned tool path');
  assert.match(await o1.locator(tid('view-path-label')).textContent(), new RegExp(`${id}, running`));
  await o1.waitForFunction(() => document.querySelector('[data-testid=motion-progress]').value > 0.15, null, { timeout: 15000 });
  assert.match(await o1.locator(tid('motion-progress-text')).textContent(), new RegExp(`^${id}: \\d+ %`));
  assert.match(await o1.locator(tid('motion-now')).textContent(), /Running/);

  const late = await open(OBSERVER_TOKEN);
  const o2 = late.page;
  await o2.locator(`${tid('view-3d')}[data-path-source=running][data-path-motion="${id}"]`).waitFor({ timeout: 10000 });
  await o2.waitForFunction(() => document.querySelector('[data-testid=motion-progress]').value > 0.3, null, { timeout: 15000 });
  const p1 = await o1.locator(tid('motion-progress')).evaluate((e) => e.value);
  const p2 = await o2.locator(tid('motion-progress')).evaluate((e) => e.value);
  assert.ok(Math.abs(p1 - p2) < 0.2, `both follow the same progress (${p1}, ${p2})`);
  for (const o of [o1, o2]) {
    await o.locator(`${tid('motion-progress-text')}[data-status=done]`).waitFor({ timeout: 30000 });
    assert.equal(await o.locator(tid('motion-progress')).evaluate((e) => e.value), 1);
    assert.match(await o.locator(tid('view-path-label')).textContent(), /done/);
  }
});

it('phone width (390 px): a compact bar with STOP and E-STOP, the running motion first, nothing clipped or overlapping', async () => {
  const { page: op } = await open();
  await take_lock(op);
  await settle(op);
  await import_request(op, { ...SHORT_MOTION, velocity: 0.02 });
  await op.locator(tid('execute-button')).click();
  await op.locator(`${tid('controller-state')}[data-state=running]`).waitFor({ timeout: 20000 });
  const vp = { width: 390, height: 844 };
  const { page } = await open(OPERATOR_TOKEN, { viewport: vp });
  await page.locator(`${tid('view-3d')}[data-path-source=running]`).waitFor({ timeout: 5000 });
  await page.waitForFunction(() => document.querySelector('[data-testid=motion-progress]').value > 0.1, null, { timeout: 15000 });

  const header = await page.locator('.topbar').boundingBox();
  assert.ok(header.height <= 0.15 * vp.height, `the bar takes ${(100 * header.height / vp.height).toFixed(1)} % of the screen`);
  assert.ok(await page.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth + 1), 'no sideways scrolling');
  for (const y of [0, 1500, 100000]) {
    await page.evaluate((y) => window.scrollTo(0, y), y);
    await page.waitForTimeout(100);
    for (const id of ['stop-button', 'estop-button']) {
      const b = await page.locator(tid(id)).boundingBox();
      assert.ok(b.y >= 0 && b.y + b.height <= vp.height && b.height >= 40 && b.x >= 0 && b.x + b.width <= vp.width, `${id} on screen at scroll ${y}`);
    }
  }
  // What one watches comes first: the running motion, then the arm.
  await page.evaluate(() => window.scrollTo(0, 0));
  const now = await page.locator(tid('now-panel')).boundingBox();
  const view = await page.locator(tid('view-3d')).boundingBox();
  assert.ok(now.y < vp.height && view.y < vp.height, 'progress and arm on the first screen');
  // Nothing clipped: waypoint buttons, the history's links; plot legends above the next caption.
  const outside = await page.evaluate(() => [...document.querySelectorAll('[data-testid^=wp-delete], [data-testid=motion-csv], [data-testid=motion-open]')]
    .filter((el) => el.offsetParent !== null)
    .filter((el) => {
      const r = el.getBoundingClientRect();
      for (let p = el.parentElement; p && p !== document.body; p = p.parentElement) {
        if (getComputedStyle(p).display === 'contents') continue; // no box of its own
        const q = p.getBoundingClientRect();
        if (r.right > q.right + 1 || r.left < q.left - 1) return true;
      }
      return r.right > innerWidth || r.left < 0;
    })
    .map((el) => el.dataset.testid));
  assert.deepEqual(outside, []);
  assert.ok(await page.locator(tid('motion-csv')).count() > 0, 'the history has its links');
  const overlap = await page.evaluate(() => {
    const figs = [...document.querySelectorAll('.plots figure')];
    const bad = [];
    for (let i = 0; i + 1 < figs.length; i++) {
      const legend = figs[i].querySelector('.u-legend').getBoundingClientRect();
      const next = figs[i + 1].querySelector('figcaption').getBoundingClientRect();
      if (legend.bottom > next.top + 1) bad.push(i);
    }
    return bad;
  });
  assert.deepEqual(overlap, [], 'plot legends stay above the next caption');
  await page.waitForTimeout(400);
  await page.screenshot({ path: path.join(shots, 'phone.png') });
  await op.locator(`${tid('motion-progress-text')}[data-status=done]`).waitFor({ timeout: 30000 });
});

it('before login: E-STOP says one must log in, the hint names how tokens work; once in, the lock shows as held', async () => {
  const context = await browser.newContext({ ignoreHTTPSErrors: true });
  contexts.push(context);
  const page = await context.newPage();
  await page.goto(server.url + '/');
  await page.locator(tid('token-input')).waitFor({ timeout: 10000 });
  await page.locator(tid('estop-button')).click();
  await page.locator(tid('login-error')).filter({ hasText: /E-STOP needs a logged-in operator: log in first/ }).waitFor({ timeout: 2000 });
  await page.keyboard.press('Escape');
  assert.match(await page.locator(tid('login-error')).textContent(), /log in first/);
  assert.match(await page.locator(tid('login-hint')).textContent(), /log in with your operator token/);
  await page.locator(tid('token-input')).fill(OPERATOR_TOKEN);
  await page.locator(tid('login-button')).click();
  await page.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  await take_lock(page);
  await page.waitForTimeout(2500);
  const lock = await page.locator(tid('lock-holder')).textContent();
  assert.match(lock, /held/);
  assert.doesNotMatch(lock, /\d+ s/, 'no countdown on a lease this page keeps');
  assert.match(await page.locator(tid('pos-x')).textContent(), /^-?\d+\.\d+ m$/, 'readouts with units');
  assert.match(await page.locator(tid('pos-q2')).textContent(), / rad/);
  await page.locator(tid('lock-release')).click();
});
