// Browser tests of the operator console: Debian's Chromium (headless, playwright-core) against a real
// telerobotd on loopback. Run: node --test tests/browser/   (needs build/bin/telerobotd and `npm ci` in web/)

import { test, before, after, afterEach } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, mkdirSync } from 'node:fs';
import path from 'node:path';
import {
  start_server, launch_browser, open_console, tid, repo_root,
  OPERATOR_TOKEN, OBSERVER_TOKEN, SECOND_OPERATOR_TOKEN,
} from './harness.mjs';
import { measured, settle, take_lock, import_request, dist, SHORT_MOTION } from './helpers.mjs';

let server, browser;

/** A test with a time limit, so a hung page fails the test instead of the whole run. */
const it = (name, fn) => test(name, { timeout: 180_000 }, fn);
const contexts = [];

before(async () => {
  server = await start_server();
  browser = await launch_browser();
});

// Each test closes its pages: the server limits connections per address.
afterEach(async () => {
  for (const c of contexts.splice(0)) await c.close().catch(() => {});
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function operator(opts) {
  const c = await open_console(browser, server, OPERATOR_TOKEN, opts);
  contexts.push(c.context);
  return c;
}

it('the printed console URL logs in by itself and the token leaves the address bar', async () => {
  const { page, errors } = await operator();
  assert.ok(!page.url().includes('token'), `token still in URL: ${page.url()}`);
  assert.equal(await page.locator(tid('role')).getAttribute('data-role'), 'operator');
  assert.match(await page.locator(tid('rtt')).textContent({ timeout: 5000 }), /ms|–/);
  await page.locator(`${tid('rtt')}[data-ms]`).waitFor({ timeout: 10000 });
  assert.deepEqual(errors, []);
});

it('a wrong token is refused with the server message and the form then logs in', async () => {
  const context = await browser.newContext({ ignoreHTTPSErrors: true });
  contexts.push(context);
  const page = await context.newPage();
  await page.goto(`${server.url}/#token=wrong-token-000000000000`);
  await page.locator(tid('login-error')).filter({ hasText: /\S/ }).waitFor({ timeout: 10000 });
  assert.ok(!page.url().includes('token'));
  assert.ok(await page.locator(tid('error-banner')).isVisible());
  await page.locator(tid('token-input')).fill(OPERATOR_TOKEN);
  await page.locator(tid('login-button')).click();
  await page.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
});

it('import, plan, execute: preview, plots, 3D view, history with summary and CSV record', async () => {
  const { page, errors } = await operator();
  await take_lock(page);
  await import_request(page, SHORT_MOTION);
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 4);
  assert.equal(await page.locator(tid('wp-y-1')).inputValue(), '0.04');
  assert.equal(await page.locator(tid('velocity-input')).inputValue(), '0.05');

  await page.locator(tid('plan-button')).click();
  await page.locator(tid('plan-info')).filter({ hasText: 'Planned' }).waitFor({ timeout: 20000 });
  const planned_s = Number(await page.locator(tid('plan-info')).getAttribute('data-duration'));
  assert.ok(planned_s > 0, 'planned duration shown');
  assert.ok(Number(await page.locator(tid('view-3d')).getAttribute('data-path-points')) > 1, 'planned path in 3D');
  assert.equal(await page.locator(tid('plot-source')).getAttribute('data-source'), 'plan');
  assert.ok(Number(await page.locator(tid('plot-cartesian')).getAttribute('data-points')) > 1, 'planned profile plotted');
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-waypoints'), '4');

  await page.locator(tid('execute-button')).click();
  await page.locator(tid('motion-progress-text')).filter({ hasText: /: \d+ %|: done/ }).waitFor({ timeout: 20000 });
  await page.locator(tid('motion-progress-text')).filter({ hasText: ': done' }).waitFor({ timeout: 60000 + planned_s * 1000 });
  assert.equal(await page.locator(tid('plot-source')).getAttribute('data-source'), 'live');
  for (const p of ['plot-joints', 'plot-cartesian', 'plot-speed', 'plot-error']) {
    assert.ok(Number(await page.locator(tid(p)).getAttribute('data-points')) > 50, `${p} has data`);
  }
  assert.ok(Number(await page.locator(tid('view-3d')).getAttribute('data-trail-points')) > 10, 'actual path trail in 3D');
  assert.equal(await page.locator(tid('view-3d')).getAttribute('data-renderer'), 'webgl');

  const row = page.locator(`${tid('motion-row')}[data-status=done]`).first();
  await row.waitFor({ timeout: 10000 });
  const completion = Number(await row.locator(tid('motion-completion')).textContent());
  assert.ok(completion > 0, 'completion time in the summary');
  const [download] = await Promise.all([page.waitForEvent('download'), row.locator(tid('motion-csv')).click()]);
  const csv = readFileSync(await download.path(), 'utf8');
  const lines = csv.trim().split('\n');
  assert.match(lines[0], /^cycle,t,/);
  assert.ok(lines.length > 100, `record has ${lines.length} lines`);

  await row.locator(tid('motion-open')).click();
  await page.locator(`${tid('plot-source')}[data-source=record]`).waitFor({ timeout: 10000 });

  // The screenshot the README shows: the console right after a motion.
  await page.locator(tid('plot-live')).click();
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.waitForTimeout(300);
  const out = path.join(repo_root, 'docs/screenshots');
  mkdirSync(out, { recursive: true });
  await page.screenshot({ path: path.join(out, 'console.png'), fullPage: true });
  assert.deepEqual(errors, []);
});

it('jog with buttons and keyboard moves the measured position by the steps asked', async () => {
  const { page } = await operator();
  await take_lock(page);
  await page.locator(tid('jog-step-input')).fill('0.01');
  const tol = 0.0015;
  const x0 = await settle(page);
  await page.locator(tid('jog-x-plus')).click();
  await page.waitForTimeout(300);
  const x1 = await settle(page);
  assert.ok(Math.abs(x1[0] - x0[0] - 0.01) < tol, `+x button: ${x0[0]} -> ${x1[0]}`);
  assert.ok(Math.abs(x1[1] - x0[1]) < tol && Math.abs(x1[2] - x0[2]) < tol, 'other axes unchanged');

  await page.locator('body').click({ position: { x: 5, y: 600 } }); // focus off any field
  await page.keyboard.press('ArrowLeft'); // +y
  await page.waitForTimeout(300);
  const x2 = await settle(page);
  assert.ok(Math.abs(x2[1] - x1[1] - 0.01) < tol, `ArrowLeft (+y): ${x1[1]} -> ${x2[1]}`);
  await page.keyboard.press('PageDown'); // -z
  await page.waitForTimeout(300);
  const x3 = await settle(page);
  assert.ok(Math.abs(x3[2] - x2[2] + 0.01) < tol, `PageDown (-z): ${x2[2]} -> ${x3[2]}`);
  assert.equal(await page.locator(tid('jog-error')).textContent(), '');

  // Space on a focused jog button means STOP (accepted by the server), not a click that jogs.
  const target = await page.locator(tid('jog-target')).textContent();
  await page.locator(tid('jog-x-plus')).focus();
  await page.keyboard.press(' ');
  await page.waitForTimeout(600);
  assert.equal(await page.locator(tid('jog-target')).textContent(), target, 'Space did not jog');
  assert.equal(await page.locator(tid('safety-error')).textContent(), '', 'STOP was accepted');
  const x4 = await settle(page);
  assert.ok(Math.hypot(x4[0] - x3[0], x4[1] - x3[1], x4[2] - x3[2]) < tol, 'the arm stayed where it was');
});

it('a gamepad (Gamepad API) jogs: left stick forward moves +x', async () => {
  const { page } = await operator();
  await take_lock(page);
  const x0 = await settle(page);
  // A stand-in for a connected pad: the console polls navigator.getGamepads() every frame.
  await page.evaluate(() => {
    const pad = { id: 'test pad', connected: true, axes: [0, -1, 0, 0], buttons: Array.from({ length: 16 }, () => ({ pressed: false, value: 0 })) };
    window.__pad = pad;
    navigator.getGamepads = () => [pad];
  });
  await page.locator(tid('gamepad-state')).filter({ hasText: 'test pad' }).waitFor({ timeout: 5000 });
  await page.waitForTimeout(250); // one increment a 200 ms while the stick is held
  await page.evaluate(() => { window.__pad.axes[1] = 0; });
  const x1 = await settle(page);
  assert.ok(x1[0] - x0[0] > 0.005, `gamepad +x: ${x0[0]} -> ${x1[0]}`);
  assert.ok(Math.abs(x1[1] - x0[1]) < 0.0015 && Math.abs(x1[2] - x0[2]) < 0.0015, 'other axes unchanged');
  await page.evaluate(() => { navigator.getGamepads = () => []; });
});

it('E-STOP from the keyboard stops the arm within one control period and Reset brings control back', async () => {
  const { page } = await operator({ query: '?rate=1000' }); // every control cycle, to see the one where it stops
  await take_lock(page);
  await settle(page);
  await import_request(page, { ...SHORT_MOTION, velocity: 0.03 });
  await page.locator(tid('execute-button')).click();
  await page.locator(`${tid('controller-state')}[data-state=running]`).waitFor({ timeout: 20000 });
  await page.waitForTimeout(700);
  // Keep every sample from now on, to see the cycle where the estop took hold.
  await page.evaluate(() => {
    const tel = window.telerobot.telemetry;
    window.__samples = [];
    const ingest = tel.ingest.bind(tel);
    tel.ingest = (msg) => { for (const s of msg.samples) window.__samples.push({ cycle: s.cycle, controller: s.controller, q: s.q, at: performance.now() }); ingest(msg); };
    document.addEventListener('keydown', (e) => { if (e.key === 'Escape') window.__esc_at = performance.now(); }, { capture: true, once: true });
  });
  await page.locator(tid('velocity-input')).focus(); // Esc works even while typing in a field
  await page.keyboard.press('Escape');
  await page.locator(`${tid('controller-state')}[data-state=estop]`).waitFor({ timeout: 2000 });
  await page.waitForTimeout(1500);
  assert.equal(await page.evaluate(() => document.body.dataset.estopVia), 'stream', 'the open stream carried the E-STOP');
  const { esc_at, samples } = await page.evaluate(() => ({ esc_at: window.__esc_at, samples: window.__samples }));
  const k = samples.findIndex((s) => s.controller === 'estop');
  assert.ok(k > 0, 'telemetry shows the run, then the estop');
  const first = samples[k];
  assert.equal(samples[k - 1].cycle, first.cycle - 1, 'consecutive cycles around the estop');
  assert.ok(first.at - esc_at < 1000, `estop seen in telemetry ${Math.round(first.at - esc_at)} ms after the key`);
  const late = samples.filter((s) => s.cycle > first.cycle + 1000);
  assert.ok(late.length > 1, 'telemetry continues in estop');
  const a = late[0].q, b = late[late.length - 1].q;
  assert.ok(a.every((v, i) => Math.abs(v - b[i]) < 1e-3), 'the arm is at rest in estop');

  // The motion's record shows the loop's side: servo commands are zero in the first estop cycle.
  const row = page.locator(`${tid('motion-row')}[data-status=stopped]`).first();
  await row.waitFor({ timeout: 10000 });
  const csv = await page.evaluate(async (id) => (await fetch(`/api/v1/motions/${id}/record.csv`, { credentials: 'same-origin' })).text(),
    await row.getAttribute('data-motion-id'));
  const [header, ...rows] = csv.trim().split('\n');
  const col = Object.fromEntries(header.split(',').map((h, i) => [h, i]));
  const cells = rows.map((r) => r.split(','));
  const ESTOP = '3'; // rt::LoopMode::estop
  const e = cells.findIndex((c) => c[col.mode] === ESTOP);
  assert.ok(e > 0, 'the record reaches the estop');
  assert.ok(cells[e - 1][col.mode] !== ESTOP && Number(cells[e][col.cycle]) === Number(cells[e - 1][col.cycle]) + 1);
  for (const u of ['u_1', 'u_2', 'u_3']) {
    assert.equal(Number(cells[e][col[u]]), 0, `${u} is zero in the first estop cycle`);
  }
  assert.ok(['u_1', 'u_2', 'u_3'].some((u) => Number(cells[e - 1][col[u]]) !== 0), 'the servo was commanding the cycle before');

  await page.locator(tid('reset-button')).click();
  await page.locator(`${tid('controller-state')}:not([data-state=estop])`).waitFor({ timeout: 5000 });
  const x0 = await settle(page);
  await page.locator(tid('jog-z-plus')).click();
  await page.waitForTimeout(300);
  const x1 = await settle(page);
  assert.ok(Math.abs(x1[2] - x0[2] - 0.01) < 0.0015, `jog after reset: ${x0[2]} -> ${x1[2]} (${await page.locator(tid('jog-error')).textContent()})`);
});

it('an observer cannot command; a second operator sees who holds the lock', async () => {
  const { page: op } = await operator();
  await take_lock(op);

  const obs = await open_console(browser, server, OBSERVER_TOKEN);
  contexts.push(obs.context);
  const o = obs.page;
  assert.equal(await o.locator(tid('role')).getAttribute('data-role'), 'observer');
  for (const id of ['execute-button', 'plan-button', 'stop-button', 'estop-button', 'reset-button', 'lock-take', 'lock-release', 'jog-x-plus', 'jog-z-minus']) {
    assert.ok(await o.locator(tid(id)).isDisabled(), `${id} disabled for an observer`);
  }
  assert.match(await o.locator('[data-why]').first().textContent(), /observer/);
  assert.match(await o.locator(tid('lock-holder')).textContent(), /operator/);
  assert.ok(Number(await o.locator(tid('plot-joints')).getAttribute('data-points')) >= 0);
  const before_state = await o.locator(tid('controller-state')).textContent();
  await o.keyboard.press('Escape'); // an observer's E-STOP key is refused on the page, with the reason
  await o.locator(tid('safety-error')).filter({ hasText: 'observer' }).waitFor({ timeout: 2000 });
  await o.waitForTimeout(300);
  assert.equal(await o.locator(tid('controller-state')).textContent(), before_state);

  const ctx2 = await browser.newContext({ ignoreHTTPSErrors: true });
  contexts.push(ctx2);
  const p2 = await ctx2.newPage();
  await p2.goto(server.url + '/');
  await p2.locator(tid('token-input')).fill(SECOND_OPERATOR_TOKEN);
  await p2.locator(tid('login-button')).click();
  await p2.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  await p2.locator(tid('lock-holder')).filter({ hasText: 'operator' }).waitFor({ timeout: 5000 });
  assert.equal(await p2.locator(tid('lock-holder')).getAttribute('data-mine'), 'false');
  assert.ok(await p2.locator(tid('lock-take')).isDisabled());
  assert.ok(await p2.locator(tid('execute-button')).isDisabled());
  assert.match(await p2.locator('[data-why]').first().textContent(), /held by operator/);
  assert.ok(await p2.locator(tid('estop-button')).isEnabled(), 'any operator may always E-STOP');

  await op.locator(tid('lock-release')).click();
  await p2.locator(tid('lock-holder')).filter({ hasText: 'nobody' }).waitFor({ timeout: 5000 });
  assert.ok(await p2.locator(tid('lock-take')).isEnabled());
});

it('the waypoint editor adds, reorders, deletes and exports what it shows', async () => {
  const { page } = await operator();
  await import_request(page, { mode: 'low', waypoints: [[0.3, 0, 0.34], [0.3, 0.04, 0.31]], increment: 0.01, velocity: 0.02, policy: 'blend' });
  assert.equal(await page.locator(tid('mode-select')).inputValue(), 'low');
  assert.ok(await page.locator(tid('increment-input')).isVisible());
  assert.ok(!(await page.locator(tid('allowance-input')).isVisible()), 'allowance is for high mode only');
  assert.equal(await page.locator(tid('policy-select')).inputValue(), 'blend');
  await page.locator(tid('waypoint-add')).click();
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 3);
  await page.locator(tid('wp-z-2')).fill('0.29');
  await page.locator(tid('wp-z-2')).press('Tab');
  await page.locator(tid('wp-up-2')).click(); // the new point becomes the second
  assert.equal(await page.locator(tid('wp-z-1')).inputValue(), '0.29');
  await page.locator(tid('wp-delete-0')).click();
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 2);
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator(tid('export-button')).click()]);
  const req = JSON.parse(readFileSync(await download.path(), 'utf8'));
  assert.deepEqual(req, { mode: 'low', waypoints: [[0.3, 0.04, 0.29], [0.3, 0.04, 0.31]], velocity: 0.02, increment: 0.01, policy: 'blend' });
  await import_request(page, { waypoints: 'nonsense' }, 'bad.json');
  assert.match(await page.locator(tid('editor-error')).textContent(), /waypoints/);
});

it('labelled controls; STOP and E-STOP stay on screen on a tablet; plots pause and resume', async () => {
  const { page } = await operator({ viewport: { width: 820, height: 1180 } });
  const unlabelled = await page.evaluate(() => [...document.querySelectorAll('button, input, select')]
    .filter((el) => el.offsetParent !== null || el.type === 'file')
    .filter((el) => !(el.getAttribute('aria-label') || el.labels?.[0]?.textContent.trim() || el.textContent.trim() || el.title))
    .map((el) => el.outerHTML.slice(0, 80)));
  assert.deepEqual(unlabelled, []);
  const no_overflow = await page.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth + 1);
  assert.ok(no_overflow, 'no sideways scrolling on a tablet');
  for (const y of [0, 2000, 100000]) {
    await page.evaluate((y) => window.scrollTo(0, y), y);
    await page.waitForTimeout(100);
    for (const id of ['stop-button', 'estop-button']) {
      const box = await page.locator(tid(id)).boundingBox();
      assert.ok(box && box.y >= 0 && box.y + box.height <= 1180 && box.height >= 40, `${id} on screen at scroll ${y}`);
    }
  }
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.locator(tid('plot-pause')).click();
  assert.equal(await page.locator(tid('plot-pause')).getAttribute('aria-pressed'), 'true');
  const drawn = await page.evaluate(() => window.telerobot.plots.drawn.version);
  await page.waitForTimeout(600);
  assert.equal(await page.evaluate(() => window.telerobot.plots.drawn.version), drawn, 'paused plots do not redraw');
  await page.locator(tid('plot-pause')).click();
  await page.waitForTimeout(600);
  assert.notEqual(await page.evaluate(() => window.telerobot.plots.drawn.version), drawn, 'resumed plots follow the stream');
});

it('an unreachable waypoint: the server message, worded for people, next to Plan and in the banner; its row marked; the code in the log', async () => {
  const { page } = await operator();
  const req = { mode: 'high', waypoints: [[0.30, 0.0, 0.34], [0.30, 0.02, 0.34], [1.5, 0.0, 0.3]], velocity: 0.05, allowance: 0.002 };
  await import_request(page, req, 'unreachable.json');
  const expected = await page.evaluate(async (body) => {
    const r = await fetch('/api/v1/plans', { method: 'POST', credentials: 'same-origin', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    return { status: r.status, body: await r.json() };
  }, req);
  assert.ok(expected.status >= 400, `the server refuses the plan (${expected.status})`);
  const { message, code } = expected.body.error;
  assert.match(message, /waypoint 3/, 'the server names the waypoint');
  await page.locator(tid('plan-button')).click();
  await page.locator(tid('motion-error')).filter({ hasText: message }).waitFor({ timeout: 10000 });
  const shown = await page.locator(tid('motion-error')).textContent();
  assert.match(shown, /^Waypoint 3/, `a sentence for people: ${shown}`);
  assert.ok(!shown.includes(code), 'the code is not in the sentence');
  assert.ok(await page.locator(tid('error-banner')).isVisible());
  assert.ok((await page.locator(tid('error-banner')).textContent()).toLowerCase().includes(message.toLowerCase()));
  const marked = await page.locator(`${tid('waypoints-table')} tbody tr`).evaluateAll((rows) => rows.map((r) => r.classList.contains('bad')));
  assert.deepEqual(marked, [false, false, true], 'the row of waypoint 3 is marked');
  await page.locator(tid('event-log')).filter({ hasText: code }).waitFor({ timeout: 2000 });
  assert.equal(await page.locator(tid('plan-info')).getAttribute('data-state'), 'failed', 'no "Planned" left from before');
});

it('a low-mode motion file (blend, 3 waypoints) imports, runs, and shows its increments per leg in the history', async () => {
  const { page, errors } = await operator();
  await take_lock(page);
  // Legs of 0.05 m and 0.03 m, cut into live increments of about 0.01 m each.
  const req = { mode: 'low', waypoints: [[0.30, 0.0, 0.34], [0.30, 0.04, 0.31], [0.27, 0.04, 0.31]], increment: 0.01, velocity: 0.02, policy: 'blend' };
  const legs = [0.05, 0.03];
  await import_request(page, req, 'low-blend.json');
  assert.equal(await page.locator(tid('mode-select')).inputValue(), 'low');
  assert.equal(await page.locator(tid('policy-select')).inputValue(), 'blend');
  assert.equal(await page.locator(tid('increment-input')).inputValue(), '0.01');
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 3);

  await page.locator(tid('plan-button')).click();
  await page.locator(tid('plan-info')).filter({ hasText: 'Planned' }).waitFor({ timeout: 20000 });
  const planned = (await page.locator(tid('plan-info')).textContent()).match(/increments ([\d /]+)/);
  assert.ok(planned, 'the plan shows its increments per leg');
  const planned_incs = planned[1].trim().split(' / ').map(Number);
  const planned_s = Number(await page.locator(tid('plan-info')).getAttribute('data-duration'));

  await page.locator(tid('execute-button')).click();
  const progress = page.locator(tid('motion-progress-text'));
  await progress.filter({ hasText: ': done' }).waitFor({ timeout: 60000 + planned_s * 1000 });
  const id = (await progress.textContent()).split(':')[0].trim();
  const row = page.locator(`${tid('motion-row')}[data-motion-id="${id}"][data-status=done]`);
  await row.waitFor({ timeout: 10000 });
  assert.equal(await row.locator('td').nth(1).textContent(), 'low');
  const incs = (await row.locator(tid('motion-increments')).textContent()).split(' / ').map(Number);
  assert.equal(incs.length, legs.length, `one count per leg: ${incs}`);
  incs.forEach((n, i) => {
    assert.ok(Number.isInteger(n) && Math.abs(n - legs[i] / req.increment) <= 1, `leg ${i}: ${n} increments for ${legs[i]} m`);
  });
  assert.deepEqual(incs, planned_incs, 'the run used the planned increments');
  assert.ok(Number(await row.locator(tid('motion-completion')).textContent()) > 0, 'completion time in the summary');
  assert.deepEqual(errors, []);
});

it('a low-level motion starts where the arm already stands, at its first waypoint, in both policies', async () => {
  const { page, errors } = await operator();
  await take_lock(page);
  const start = [0.30, 0.0, 0.34];
  // Bring the arm to the first waypoint: a short high-level motion that ends there.
  await import_request(page, { mode: 'high', waypoints: [[0.29, 0.01, 0.33], start], velocity: 0.05, allowance: 0.002 }, 'to-start.json');
  await page.locator(tid('execute-button')).click();
  const progress = page.locator(tid('motion-progress-text'));
  await progress.filter({ hasText: ': done' }).waitFor({ timeout: 60000 });
  await settle(page);
  for (const policy of ['move_and_wait', 'blend']) {
    const at = await measured(page);
    assert.ok(dist(at, start) < 1e-4, `the arm stands at the first waypoint (${dist(at, start)} m)`);
    const before = await progress.textContent();
    await import_request(page, { mode: 'low', waypoints: [start, [0.30, 0.03, 0.34], start], increment: 0.01, velocity: 0.05, policy }, `${policy}.json`);
    await page.locator(tid('execute-button')).click();
    await progress.filter({ hasNotText: before }).filter({ hasText: ': done' }).waitFor({ timeout: 60000 });
    await settle(page);
  }
  assert.deepEqual(errors, []);
});
