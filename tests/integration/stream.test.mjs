// The telemetry stream: full rate without gaps, slow readers dropped-and-told, estop latency,
// the watchdog after the operator's client is killed, cookie upgrades and Origin.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, api, openStream, TOKENS, TELEROBOTCTL, PAPER_PATH, sleep } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

let s;
before(async () => { s = await startServer(); });
after(async () => { assert.equal(await s.stop(), 0); });

const telemetry = (c) => c.messages.filter((m) => m.type === 'telemetry');

// Checks seq and cycle continuity over a client's telemetry; returns the figures.
function continuity(msgs) {
  let seqGaps = 0; let cycleGaps = 0; let samples = 0;
  for (let i = 0; i < msgs.length; i++) {
    if (i > 0 && msgs[i].seq !== msgs[i - 1].seq + 1) seqGaps++;
    for (let k = 0; k < msgs[i].samples.length; k++) {
      const prev = k > 0 ? msgs[i].samples[k - 1] : (i > 0 ? msgs[i - 1].samples.at(-1) : null);
      if (prev && msgs[i].samples[k].cycle !== prev.cycle + 1) cycleGaps++;
      samples++;
    }
  }
  return { seqGaps, cycleGaps, samples, messages: msgs.length };
}

async function waitIdle(token = TOKENS.operator) {
  for (let i = 0; i < 200; i++) {
    const st = await api(s, 'GET', '/api/v1/state', { token });
    if (st.json.motion_id === null && st.json.controller !== 'running') return st.json;
    await sleep(50);
  }
  throw new Error('the controller did not come to rest');
}

test('the stream at the full control rate for 10 s has no gap in seq or cycle', async () => {
  const c = openStream(s, { token: TOKENS.observer });
  await c.opened;
  const hello = await c.waitFor((m) => m.type === 'hello');
  expectSchema('stream_hello', hello);
  c.send({ type: 'subscribe', rate_hz: 1000 });
  const sub = await c.waitFor((m) => m.type === 'subscribed');
  expectSchema('stream_subscribed', sub);
  assert.equal(sub.rate_hz, 1000);
  await sleep(300);
  const start = telemetry(c).length;
  await sleep(10000);
  const msgs = telemetry(c).slice(start);
  c.close();
  const f = continuity(msgs);
  console.log(`full rate, 10 s: ${f.messages} messages, ${f.samples} samples, seq gaps ${f.seqGaps}, cycle gaps ${f.cycleGaps}`);
  assert.equal(f.seqGaps, 0);
  assert.equal(f.cycleGaps, 0);
  assert.ok(f.samples >= 9500, `about 10000 samples in 10 s, got ${f.samples}`);
  assert.ok(!c.messages.some((m) => m.type === 'dropped'));
  for (const m of msgs.slice(0, 20)) expectSchema('stream_telemetry', m);
  for (const m of c.messages) expectSchema('stream_server_message', m);
});

test('a slow reader is dropped-and-told while a fast one keeps every message', async () => {
  const fast = openStream(s, { token: TOKENS.observer });
  const slow = openStream(s, { token: TOKENS.observer });
  await Promise.all([fast.opened, slow.opened]);
  fast.send({ type: 'subscribe', rate_hz: 1000 });
  slow.send({ type: 'subscribe', rate_hz: 1000 });
  await Promise.all([fast.waitFor((m) => m.type === 'subscribed'), slow.waitFor((m) => m.type === 'subscribed')]);
  await sleep(200);
  const fastStart = telemetry(fast).length;
  slow.ws._socket.pause();  // stops reading: the kernel buffers fill, then the server's queue
  await sleep(7000);
  slow.ws._socket.resume();
  await sleep(1500);
  const dropped = await slow.waitFor((m) => m.type === 'dropped', 5000);
  expectSchema('stream_dropped', dropped);
  fast.close(); slow.close();
  const f = continuity(telemetry(fast).slice(fastStart));
  const sl = continuity(telemetry(slow));
  const lost = slow.messages.filter((m) => m.type === 'dropped').reduce((a, m) => a + m.count, 0);
  console.log(`fast: ${f.messages} messages, cycle gaps ${f.cycleGaps}; slow: ${sl.messages} messages, dropped ${lost} (told ${slow.messages.filter((m) => m.type === 'dropped').length} times), seq gaps ${sl.seqGaps}`);
  assert.equal(f.seqGaps, 0);
  assert.equal(f.cycleGaps, 0);
  assert.ok(!fast.messages.some((m) => m.type === 'dropped'));
  assert.ok(lost > 0);
  assert.equal(sl.seqGaps, 0, 'seq counts the messages sent, so it stays gapless for the slow client too');
  const metrics = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  assert.match(metrics.body, /telerobot_stream_messages_dropped_total [1-9]/);
});

test('the watchdog brings the arm to rest after the operator\'s client is killed mid-stream', async () => {
  const watcher = openStream(s, { token: TOKENS.observer });
  await watcher.opened;
  watcher.send({ type: 'subscribe', rate_hz: 100 });
  const file = path.join(s.dir, 'path.json');
  fs.writeFileSync(file, JSON.stringify({ mode: 'low', waypoints: PAPER_PATH, increment: 0.01, velocity: 0.02 }));
  const ctl = spawn(TELEROBOTCTL, ['--url', s.url, '--token', TOKENS.alice, '--ca', s.caPath, '-q', 'increments', file, '--policy', 'blend'], { stdio: ['ignore', 'ignore', 'pipe'] });
  let ctlErr = '';
  ctl.stderr.on('data', (d) => { ctlErr += d; });
  await watcher.waitFor((m) => m.type === 'event' && m.event === 'increment_done', 20000)
    .catch((e) => { throw new Error(`${e.message}; telerobotctl: ${ctlErr}`); });
  await sleep(300);
  const killedAt = Date.now();
  ctl.kill('SIGKILL');
  const wd = await watcher.waitFor((m) => m.type === 'event' && m.event === 'watchdog', 5000);
  const reaction = Date.now() - killedAt;
  expectSchema('stream_event', wd);
  // At rest: the measured position stops changing.
  await sleep(1500);
  const a = await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer });
  await sleep(300);
  const b = await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer });
  const moved = Math.hypot(...a.json.x.map((v, i) => v - b.json.x[i]));
  console.log(`watchdog: event ${reaction} ms after the kill ("${wd.message}"); moved ${(moved * 1000).toFixed(3)} mm in 0.3 s afterwards`);
  assert.ok(reaction < 2000);
  assert.ok(moved < 0.0005, `at rest, moved ${moved} m`);
  assert.equal(b.json.increments.queued, 0);
  watcher.close();
  await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: {} });
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.alice });
});

test('a cookie-authenticated upgrade needs the server\'s own Origin', async () => {
  const login = await api(s, 'POST', '/api/v1/login', { body: { token: TOKENS.observer } });
  const cookie = login.headers['set-cookie'][0].split(';')[0];
  const foreign = openStream(s, { cookie, origin: 'https://evil.example' });
  await assert.rejects(foreign.opened, (e) => e.status === 403 && JSON.parse(e.body).error.code === 'origin_not_allowed');
  const none = openStream(s, { cookie });
  await assert.rejects(none.opened, (e) => e.status === 403);
  const own = openStream(s, { cookie, origin: s.url });
  await own.opened;
  const hello = await own.waitFor((m) => m.type === 'hello');
  assert.equal(hello.role, 'observer');
  own.close();
  const noAuth = openStream(s, {});
  await assert.rejects(noAuth.opened, (e) => e.status === 401);
});

test('bad stream messages are answered with errors and the stream goes on', async () => {
  const c = openStream(s, { token: TOKENS.observer });
  await c.opened;
  c.ws.send('{not json');
  const e1 = await c.waitFor((m) => m.type === 'error');
  expectSchema('stream_error', e1);
  assert.equal(e1.error.code, 'malformed_json');
  c.send({ type: 'increment', seq: 7, position: [0.3, 0, 0.34], velocity: 0.02 });
  const e2 = await c.waitFor((m) => m.type === 'error' && m.seq === 7);
  assert.equal(e2.error.code, 'forbidden');
  c.send({ type: 'subscribe', rate_hz: -5 });
  const e3 = await c.waitFor((m) => m.type === 'error' && m.error.code === 'invalid_field');
  expectSchema('stream_error', e3);
  const op = openStream(s, { token: TOKENS.operator });
  await op.opened;
  op.send({ type: 'increment', seq: 1, position: [0.3, 0, 0.34], velocity: 0.02 });
  const e4 = await op.waitFor((m) => m.type === 'error' && m.seq === 1);
  assert.equal(e4.error.code, 'lock_required');
  // Too large a message closes the stream with 1009 (message too big).
  const closed = new Promise((resolve) => op.ws.once('close', resolve));
  op.ws.send('x'.repeat(70 * 1024));
  assert.equal(await closed, 1009);
  c.send({ type: 'heartbeat' });
  c.send({ type: 'subscribe', rate_hz: 10 });
  await c.waitFor((m) => m.type === 'subscribed');
  c.close();
});

// Last: after estop and reset the controller is left holding where it stopped.
test('estop takes effect within one control period', async () => {
  await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } });
  const c = openStream(s, { token: TOKENS.operator });
  await c.opened;
  c.send({ type: 'subscribe', rate_hz: 1000 });
  await c.waitFor((m) => m.type === 'subscribed');
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body: { mode: 'high', waypoints: PAPER_PATH, velocity: 0.05, allowance: 0.002 } });
  assert.equal(m.status, 201, m.body);
  await c.waitFor((x) => x.type === 'telemetry' && x.samples.some((smp) => smp.controller === 'running'));
  await sleep(500);
  const e = await api(s, 'POST', '/api/v1/estop', { token: TOKENS.operator, body: {} });
  assert.equal(e.status, 200);
  assert.equal(e.json.controller, 'estop');
  const at = e.json.requested_at_cycle;
  await c.waitFor((x) => x.type === 'telemetry' && x.samples.some((smp) => smp.controller === 'estop'));
  const first = telemetry(c).flatMap((x) => x.samples).find((smp) => smp.controller === 'estop');
  const latency = first.cycle - at;
  console.log(`estop: requested at cycle ${at}, first estop cycle ${first.cycle}: ${latency} period(s)`);
  assert.ok(latency <= 1, `estop within one period, took ${latency}`);
  await c.waitFor((x) => x.type === 'event' && x.event === 'estop');
  c.close();
  const busy = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body: { mode: 'high', waypoints: PAPER_PATH, velocity: 0.05 } });
  assert.equal(busy.status, 409, 'only reset leaves estop');
  const r = await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} });
  assert.equal(r.status, 200);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
  await waitIdle();
});
