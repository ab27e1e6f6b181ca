// The telemetry stream: full rate without gaps, slow readers dropped-and-told, estop latency,
// the watchdog after the operator's client is killed and when it falls silent, cookie
// upgrades and Origin, oversized messages.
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

const dist = (a, b) => Math.hypot(...a.map((v, i) => v - b[i]));
// The point `len` metres from `from` towards `to`.
const towards = (from, to, len) => {
  const d = dist(from, to);
  return from.map((v, i) => v + (to[i] - v) * (len / d));
};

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

test('estop takes effect within one control period; after reset live increments move the arm again', async () => {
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
  assert.notEqual(r.json.controller, 'estop');
  await waitIdle();
  // Reset leaves estop for good: a live increment moves the arm again.
  const op = openStream(s, { token: TOKENS.operator });
  await op.opened;
  const here = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.operator })).json;
  const target = towards(here.x, dist(here.x, PAPER_PATH[0]) > 0.02 ? PAPER_PATH[0] : PAPER_PATH[1], 0.01);
  const seq = here.increments.last_seq + 1;
  op.send({ type: 'increment', seq, position: target, velocity: 0.02, policy: 'blend' });
  const ack = await op.waitFor((x) => (x.type === 'ack' || x.type === 'error') && x.seq === seq);
  assert.equal(ack.type, 'ack', JSON.stringify(ack));
  const hb = setInterval(() => op.send({ type: 'heartbeat' }), 100);
  try {
    await op.waitFor((x) => x.type === 'event' && x.event === 'increment_done' && x.seq === seq, 5000);
  } finally { clearInterval(hb); }
  const there = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.operator })).json;
  const moved = dist(here.x, there.x);
  console.log(`after estop and reset: a 10 mm live increment moved the arm ${(moved * 1000).toFixed(3)} mm, ${(dist(there.x, target) * 1000).toFixed(3)} mm from its target`);
  assert.ok(Math.abs(moved - 0.01) < 0.0005, `moved ${moved} m`);
  op.close();
  await waitIdle();
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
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

// Brings the arm to `to` with live increments of at most 2 cm (and heartbeats) over `op`;
// returns the next free seq.
async function moveLive(op, token, to, velocity = 0.05) {
  const st = (await api(s, 'GET', '/api/v1/state', { token })).json;
  let seq = st.increments.last_seq;
  const n = Math.max(1, Math.ceil(dist(st.x, to) / 0.02));
  const hb = setInterval(() => op.send({ type: 'heartbeat' }), 100);
  try {
    for (let k = 1; k <= n; k++) {
      op.send({ type: 'increment', seq: ++seq, position: st.x.map((v, i) => v + (to[i] - v) * (k / n)), velocity, policy: 'blend' });
    }
    const last = seq;
    await op.waitFor((m) => m.type === 'event' && m.event === 'increment_done' && m.seq === last, 15000);
  } finally { clearInterval(hb); }
  return seq + 1;
}

test('the watchdog halts the arm when a connected operator falls silent, never past the last increment', async () => {
  const timeoutMs = 500;  // watchdog.timeout_s of the default config
  await waitIdle();
  const watcher = openStream(s, { token: TOKENS.observer });
  const op = openStream(s, { token: TOKENS.bob });
  await Promise.all([watcher.opened, op.opened]);
  watcher.send({ type: 'subscribe', rate_hz: 1000 });
  await watcher.waitFor((m) => m.type === 'subscribed');
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.bob, body: { lease_s: 60 } })).status, 200);
  const p0 = PAPER_PATH[0];
  let seq = await moveLive(op, TOKENS.bob, p0);

  // Four 1 cm increments along the first leg at 3 cm/s (1.3 s of motion), then silence: no
  // increment, no heartbeat, the stream stays open.
  const u = PAPER_PATH[1].map((v, i) => v - p0[i]).map((v, _, a) => v / Math.hypot(...a));
  const along = (x) => x.reduce((acc, v, i) => acc + (v - p0[i]) * u[i], 0);
  const lastS = 0.04;
  const from = telemetry(watcher).length;
  for (let k = 1; k <= 4; k++) op.send({ type: 'increment', seq: seq++, position: p0.map((v, i) => v + u[i] * 0.01 * k), velocity: 0.03, policy: 'blend' });
  const silentFrom = Date.now();
  const wd = await watcher.waitFor((m) => m.type === 'event' && m.event === 'watchdog', 3000);
  const latency = Date.now() - silentFrom;
  expectSchema('stream_event', wd);
  const wdIndex = watcher.messages.indexOf(wd);
  const atEvent = watcher.messages.slice(0, wdIndex).filter((m) => m.type === 'telemetry').at(-1).samples.at(-1);
  await op.waitFor((m) => m.type === 'event' && m.event === 'watchdog', 1000);  // the operator is told too
  await sleep(1500);
  const samples = telemetry(watcher).slice(from).flatMap((m) => m.samples);
  const rest = samples.at(-1);
  const window = samples.slice(-300);  // the last 0.3 s
  const restMove = dist(window[0].x, rest.x);
  const maxS = Math.max(...samples.map((x) => along(x.x)));
  const maxRefS = Math.max(...samples.map((x) => along(x.x_ref)));
  const st = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.bob })).json;
  console.log(`watchdog on silence: event ${latency} ms after the last increment (timeout ${timeoutMs} ms; "${wd.message}"); ` +
    `at the event the arm was at ${(along(atEvent.x) * 1000).toFixed(2)} mm along the line, came to rest at ${(along(rest.x) * 1000).toFixed(2)} mm ` +
    `(moved ${(dist(atEvent.x, rest.x) * 1000).toFixed(2)} mm after the event); farthest measured ${(maxS * 1000).toFixed(3)} mm, reference ${(maxRefS * 1000).toFixed(3)} mm, ` +
    `last increment at ${(lastS * 1000).toFixed(0)} mm; moved ${(restMove * 1000).toFixed(4)} mm in the last 0.3 s; controller ${st.controller}, queued ${st.increments.queued}`);
  assert.ok(latency >= timeoutMs - 20, `not before the timeout (${latency} ms)`);
  assert.ok(latency <= timeoutMs + 300, `within the timeout + 300 ms (${latency} ms)`);
  assert.ok(along(atEvent.x) < lastS - 0.005, 'the increments were still executing when the watchdog tripped');
  assert.ok(maxS <= lastS + 1e-5, `never past the last increment: ${maxS} m > ${lastS} m`);
  assert.ok(maxRefS <= lastS + 1e-6, `the reference never past the last increment: ${maxRefS} m`);
  assert.ok(restMove < 5e-5, `at rest, moved ${restMove} m in 0.3 s`);
  assert.equal(st.increments.queued, 0);
  assert.equal(op.ws.readyState, op.ws.OPEN, 'the silent operator\'s stream stays open');
  // Talking again resumes control: a new increment is taken and executed.
  await moveLive(op, TOKENS.bob, p0);
  op.close(); watcher.close();
  await waitIdle();
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.bob });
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
  // Too large a message is answered message_too_large, then the stream closes with 1009.
  const closed = new Promise((resolve) => op.ws.once('close', (code, reason) => resolve({ code, reason: reason.toString() })));
  op.ws.send('x'.repeat(70 * 1024));
  const tooLarge = await op.waitFor((m) => m.type === 'error' && m.error.code === 'message_too_large');
  expectSchema('stream_error', tooLarge);
  const { code, reason } = await closed;
  console.log(`70 KiB stream message: error "${tooLarge.error.message}", then close ${code} ("${reason}")`);
  assert.equal(code, 1009);
  assert.equal(op.messages.at(-1), tooLarge, 'the error is the last message before the close');
  const metrics = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  assert.match(metrics.body, /telerobot_stream_messages_too_large_total [1-9]/);
  c.send({ type: 'heartbeat' });
  c.send({ type: 'subscribe', rate_hz: 10 });
  await c.waitFor((m) => m.type === 'subscribed');
  c.close();
});
