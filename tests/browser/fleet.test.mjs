// Browser test of the fleet page (issue 10): one mosquitto (Debian's, started here on free loopback
// ports, MQTT for the robots and secure WebSockets for the browser), two telerobotd publishing to
// it, and web/fleet.html in headless Chromium showing both live; a motion on one of them; robots
// that go (killed) and come (a third one started). Writes docs/screenshots/fleet.png.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import https from 'node:https';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { start_server, launch_browser, tid, repo_root, OPERATOR_TOKEN } from './harness.mjs';
import { startBroker, freePort } from '../integration/lib/mqtt.mjs';

let broker, a, b, c, browser, context, page;
const errors = [];

function rest(server, method, p, body) {
  return new Promise((resolve, reject) => {
    const data = body === undefined ? undefined : Buffer.from(JSON.stringify(body));
    const req = https.request({ host: '127.0.0.1', port: server.port, method, path: p, rejectUnauthorized: false, agent: false,
      headers: { authorization: `Bearer ${OPERATOR_TOKEN}`, ...(data ? { 'content-type': 'application/json', 'content-length': data.length } : {}) } }, (res) => {
      let text = '';
      res.on('data', (d) => { text += d; });
      res.on('end', () => resolve({ status: res.statusCode, json: text ? JSON.parse(text) : undefined }));
    });
    req.on('error', reject);
    if (data) req.write(data);
    req.end();
  });
}

const card = (id) => page.locator(`${tid('robot-card')}[data-robot-id="${id}"]`);
const in_card = (id, what) => card(id).locator(tid(what));

before(async () => {
  // The first robot's local certificate (for 127.0.0.1 and localhost) serves the broker's wss listener too.
  const mqtt_port = await freePort();
  a = await start_server({ extra_config: { mqtt: { url: `mqtt://127.0.0.1:${mqtt_port}`, robot_id: 'arm-a' } } });
  const ws_port = await freePort();
  broker = await startBroker({ port: mqtt_port, lines: [
    `listener ${ws_port} 127.0.0.1`, 'socket_domain ipv4', 'protocol websockets',
    `certfile ${path.join(a.data_dir, 'tls/server.crt')}`, `keyfile ${path.join(a.data_dir, 'tls/server.key')}`] });
  b = await start_server({ extra_config: { mqtt: { url: broker.url, robot_id: 'arm-b' } } });
  browser = await launch_browser();
  context = await browser.newContext({ ignoreHTTPSErrors: true, viewport: { width: 1100, height: 400 } });
  page = await context.newPage();
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  // Served by a robot, as it would be on a lab machine; the broker is named in the URL.
  await page.goto(`${a.url}/fleet.html?broker=${encodeURIComponent(`wss://127.0.0.1:${ws_port}/`)}`);
});

after(async () => {
  await context?.close().catch(() => {});
  await browser?.close();
  for (const s of [a, b, c]) await s?.stop();
  await broker?.stop();
});

test('the fleet page shows both robots live: online, controller, lock, a motion with its progress and speed, a link to each console', { timeout: 120_000 }, async () => {
  await page.locator(`${tid('broker-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  for (const [id, s] of [['arm-a', a], ['arm-b', b]]) {
    await card(id).locator(`${tid('robot-online')}[data-state=online]`).waitFor({ timeout: 15000 });
    await card(id).locator(`${tid('robot-controller')}[data-state=idle]`).waitFor({ timeout: 5000 });
    assert.equal(await in_card(id, 'robot-lock').textContent(), 'free');
    assert.equal(await in_card(id, 'robot-console').getAttribute('href'), `${s.url}/`, 'links to that robot\'s console');
    assert.equal(await in_card(id, 'robot-name').textContent(), 'mk3s-sim');
  }
  assert.equal(await page.locator(tid('robot-card')).count(), 2);
  assert.match(await page.locator(tid('robot-count')).textContent(), /2 robots, 2 online/);
  assert.ok(await page.locator(tid('fleet-empty')).isHidden());

  assert.equal((await rest(b, 'POST', '/api/v1/lock', { lease_s: 120 })).status, 200);
  await page.waitForFunction(() => document.querySelector('[data-robot-id="arm-b"] [data-testid=robot-lock]').textContent === 'operator', null, { timeout: 5000 });
  const m = await rest(b, 'POST', '/api/v1/motions', { mode: 'high', waypoints: [[0.30, 0.0, 0.34], [0.30, 0.06, 0.30], [0.26, 0.0, 0.30], [0.30, 0.0, 0.34]], velocity: 0.03, allowance: 0.002 });
  assert.equal(m.status, 201);
  await card('arm-b').locator(`${tid('robot-controller')}[data-state=running]`).waitFor({ timeout: 5000 });
  await page.waitForFunction((id) => document.querySelector('[data-robot-id="arm-b"] [data-testid=robot-motion]').textContent === id, m.json.id, { timeout: 5000 });
  await page.waitForFunction(() => Number(document.querySelector('[data-robot-id="arm-b"] [data-testid=robot-progress]').value) > 0.3, null, { timeout: 20000 });
  const speed = await in_card('arm-b', 'robot-speed').textContent();
  assert.match(speed, /^\d+\.\d mm\/s$/);
  assert.ok(Number.parseFloat(speed) > 5 && Number.parseFloat(speed) < 40, `the speed of a 30 mm/s motion: ${speed}`);
  assert.equal(await in_card('arm-a', 'robot-controller').textContent(), 'idle', 'the other robot stays idle');
  assert.equal(await in_card('arm-b', 'robot-speed-plot').locator('canvas').count(), 1, 'a speed plot');
  assert.match(await in_card('arm-b', 'robot-progress-text').textContent(), /^\d+ %$/);

  const out = path.join(repo_root, 'docs/screenshots');
  mkdirSync(out, { recursive: true });
  await page.screenshot({ path: path.join(out, 'fleet.png') });

  await page.waitForFunction(() => document.querySelector('[data-robot-id="arm-b"] [data-testid=robot-controller]').textContent === 'idle', null, { timeout: 30000 });
  assert.equal(await in_card('arm-b', 'robot-motion').textContent(), 'none', 'no motion now');
  await card('arm-b').locator(tid('robot-event'), { hasText: 'motion_done' }).waitFor({ timeout: 5000 });
  assert.deepEqual(errors, []);
});

test('robots come and go: a killed one turns offline (its last will), a new one appears in order, the page keeps going', { timeout: 90_000 }, async () => {
  await a.kill();
  await card('arm-a').locator(`${tid('robot-online')}[data-state=offline]`).waitFor({ timeout: 5000 });
  assert.equal(await in_card('arm-a', 'robot-controller').getAttribute('data-state'), 'stale', 'what it last said is shown as stale');
  assert.equal(await in_card('arm-a', 'robot-speed').textContent(), '–');
  assert.match(await page.locator(tid('robot-count')).textContent(), /2 robots, 1 online/);

  c = await start_server({ extra_config: { mqtt: { url: broker.url, robot_id: 'arm-aa' } } });
  await card('arm-aa').locator(`${tid('robot-online')}[data-state=online]`).waitFor({ timeout: 15000 });
  const order = await page.locator(tid('robot-card')).evaluateAll((els) => els.map((e) => e.dataset.robotId));
  assert.deepEqual(order, ['arm-a', 'arm-aa', 'arm-b'], 'sorted by id');
  assert.equal(await in_card('arm-b', 'robot-online').getAttribute('data-state'), 'online', 'the others go on');

  // A page opened now (from another robot: the one that served this page is gone) learns
  // everything from the retained messages alone.
  const late = await context.newPage();
  await late.goto(page.url().replace(a.url, b.url));
  await late.locator(`${tid('robot-card')}[data-robot-id="arm-a"] ${tid('robot-online')}[data-state=offline]`).waitFor({ timeout: 15000 });
  await late.locator(`${tid('robot-card')}[data-robot-id="arm-b"] ${tid('robot-lock')}:text-is("operator")`).waitFor({ timeout: 5000 });
  await late.close();
  assert.deepEqual(errors, []);
});
