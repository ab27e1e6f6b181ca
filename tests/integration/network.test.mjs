// What the network may do to a low-level operator (issue 7, and the paper's premise): the
// operator's client killed mid-motion without a close frame, many times at different points,
// leaves the arm at rest on the increments' path and never past the last increment the
// controller acknowledged; and a 350 ms round trip (a delay proxy on loopback) does not slow
// the paper's low-level path in blend.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFile } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { promisify } from 'node:util';
import { startServer, api, openStream, TOKENS, TELEROBOTCTL, PAPER_PATH, sleep } from './lib/server.mjs';

const exec = promisify(execFile);
let s;
before(async () => { s = await startServer(); });
after(async () => { assert.equal(await s.stop(), 0); });

const dist = (a, b) => Math.hypot(...a.map((v, i) => v - b[i]));

// The paper's rule: each leg in floor(L/inc) equal increments.
function split(waypoints, inc) {
  const pts = [];
  for (let k = 0; k + 1 < waypoints.length; k++) {
    const a = waypoints[k]; const b = waypoints[k + 1];
    const n = Math.max(1, Math.floor(dist(a, b) / inc + 1e-9));
    for (let j = 1; j <= n; j++) pts.push(a.map((v, i) => v + (b[i] - v) * (j / n)));
  }
  return pts;
}

// Distance of `x` to the polyline and its arc length there.
function onPath(poly, x) {
  let best = { d: Infinity, s: 0 }; let s0 = 0;
  for (let k = 0; k + 1 < poly.length; k++) {
    const a = poly[k]; const b = poly[k + 1]; const L = dist(a, b);
    const t = Math.max(0, Math.min(1, a.reduce((acc, v, i) => acc + (x[i] - v) * (b[i] - v), 0) / (L * L)));
    const p = a.map((v, i) => v + (b[i] - v) * t);
    const d = dist(p, x);
    if (d < best.d) best = { d, s: s0 + t * L };
    s0 += L;
  }
  return best;
}

async function state(token = TOKENS.observer) { return (await api(s, 'GET', '/api/v1/state', { token })).json; }

async function waitRest() {
  let prev = null;
  for (let i = 0; i < 200; i++) {
    const st = await state();
    if (st.motion_id === null && prev && dist(prev.x, st.x) < 2e-6) return st;
    prev = st;
    await sleep(100);
  }
  throw new Error('the arm did not come to rest');
}

// Moves the arm to `to` over a stream of the lock holder (2 cm increments, heartbeats).
async function moveTo(to) {
  const op = openStream(s, { token: TOKENS.operator });
  await op.opened;
  const st = await state(TOKENS.operator);
  let seq = st.increments.last_seq;
  const n = Math.max(1, Math.ceil(dist(st.x, to) / 0.02));
  const hb = setInterval(() => op.send({ type: 'heartbeat' }), 100);
  for (let k = 1; k <= n; k++) op.send({ type: 'increment', seq: ++seq, position: st.x.map((v, i) => v + (to[i] - v) * (k / n)), velocity: 0.05, policy: 'blend' });
  const last = seq;
  await op.waitFor((m) => m.type === 'event' && m.event === 'increment_done' && m.seq === last, 20000).finally(() => clearInterval(hb));
  op.close();
  await waitRest();
}

test('an operator killed mid-motion (no close frame) at six different points: at rest on the path, never past the last acknowledged increment', async () => {
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 600 } })).status, 200);
  const points = split(PAPER_PATH, 0.01);
  const arc = [0]; for (let k = 1; k < PAPER_PATH.length; k++) arc.push(arc[k - 1] + dist(PAPER_PATH[k - 1], PAPER_PATH[k]));
  const arcOf = (k) => onPath(PAPER_PATH, points[k]).s;
  const rows = [];
  for (const killAfterMs of [400, 900, 1700, 2600, 3500, 4700]) {
    await moveTo(PAPER_PATH[0]);
    const victim = openStream(s, { token: TOKENS.operator });
    await victim.opened;
    const base = (await state(TOKENS.operator)).increments.last_seq;
    let next = 0; let acked = -1;
    const send = () => {
      victim.send({ type: 'increment', seq: base + 1 + next, position: points[next], velocity: 0.05, policy: 'blend' });
      next++;
    };
    victim.ws.on('message', (d) => {
      const m = JSON.parse(d.toString());
      if (m.type === 'ack') acked = Math.max(acked, m.seq - base - 1);
      if (m.type === 'event' && m.event === 'increment_done' && next < points.length) send();
    });
    const hb = setInterval(() => victim.send({ type: 'heartbeat' }), 100);
    for (let k = 0; k < 4; k++) send();
    await sleep(killAfterMs);
    clearInterval(hb);
    victim.ws.terminate();  // no close frame, as a killed process
    // What the controller took (and acknowledged), whether or not the ack reached the client.
    const received = (await state(TOKENS.operator)).increments.last_seq - base - 1;
    assert.ok(received >= acked);
    const rest = await waitRest();
    const at = onPath(PAPER_PATH, rest.x);
    const lastAcked = arcOf(received);
    rows.push(`${killAfterMs} ms: ${received + 1} acknowledged (${acked + 1} seen), rest ${(at.s * 1000).toFixed(2)} mm along (${(at.d * 1e6).toFixed(1)} µm off), last at ${(lastAcked * 1000).toFixed(2)} mm`);
    assert.ok(at.d < 3e-4, `on the path: ${at.d} m off`);
    assert.ok(at.s <= lastAcked + 2e-5, `never past the last acknowledged increment: ${at.s} > ${lastAcked}`);
    assert.ok(at.s > 0.002, 'it had moved');
  }
  console.log(`kills: ${rows.join('; ')}`);
});

// A TCP proxy that delays every chunk by `oneWayMs` in each direction, keeping their order.
// Its close() also ends the connections it relays, so a failed test never leaves it holding the process.
function delayProxy(targetPort, oneWayMs) {
  const sockets = new Set();
  const server = net.createServer((client) => {
    const upstream = net.connect(targetPort, '127.0.0.1');
    for (const sock of [client, upstream]) { sockets.add(sock); sock.on('close', () => sockets.delete(sock)); }
    const relay = (from, to) => from.on('data', (d) => setTimeout(() => { if (!to.destroyed) to.write(d); }, oneWayMs));
    relay(client, upstream); relay(upstream, client);
    const end = () => { client.destroy(); upstream.destroy(); };
    client.on('close', () => setTimeout(end, oneWayMs)); upstream.on('close', () => setTimeout(end, oneWayMs));
    client.on('error', end); upstream.on('error', end);
  });
  const close = () => { server.close(); for (const sock of sockets) sock.destroy(); };
  return new Promise((r) => server.listen(0, '127.0.0.1', () => r({ port: server.address().port, close })));
}

test('the paper\'s low-level path in blend through a 350 ms round trip takes as long as direct (within 2 %)', async () => {
  await moveTo(PAPER_PATH[0]);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
  const file = path.join(s.dir, 'paper-low-blend.json');
  fs.writeFileSync(file, JSON.stringify({ mode: 'low', waypoints: PAPER_PATH, increment: 0.01, velocity: 0.02, policy: 'blend' }));
  const proxy = await delayProxy(s.port, 175);
  const run = async (port) => {
    const { stdout } = await exec(TELEROBOTCTL, ['-q', '--url', `https://127.0.0.1:${port}`, '--token', TOKENS.operator, '--ca', s.caPath, 'increments', file]);
    return JSON.parse(stdout);
  };
  let rtt, direct, delayed;
  try {
    const t0 = Date.now();
    const ping = await api({ ...s, port: proxy.port }, 'GET', '/api/v1/health');
    rtt = Date.now() - t0;
    assert.equal(ping.status, 200);
    direct = await run(s.port);
    delayed = await run(proxy.port);
  } finally { proxy.close(); }
  const d = direct.summary.completion_time_s; const p = delayed.summary.completion_time_s;
  console.log(`paper low blend: direct ${d.toFixed(3)} s, through the delay proxy (a request took ${rtt} ms) ${p.toFixed(3)} s (${((p / d - 1) * 100).toFixed(2)} %); stops ${direct.summary.stops} / ${delayed.summary.stops}`);
  assert.deepEqual(delayed.increments, [14, 17, 15]);
  assert.ok(rtt >= 600, 'the proxy delays: a TLS connection and a request take several round trips');
  assert.ok(Math.abs(p / d - 1) < 0.02, `within 2 %: ${d} s direct, ${p} s delayed`);
});

test('5 mm increments at 0.03 m/s (0.17 s each) through a 1 s round trip take as long as direct (within 2 %): the window covers the round trip', async () => {
  const legs = PAPER_PATH.slice(0, 3);
  await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: {} });
  await moveTo(legs[0]);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
  const file = path.join(s.dir, 'fine-blend.json');
  fs.writeFileSync(file, JSON.stringify({ mode: 'low', waypoints: legs, increment: 0.005, velocity: 0.03, policy: 'blend' }));
  const run = async (port) => {
    const { stdout } = await exec(TELEROBOTCTL, ['-q', '--url', `https://127.0.0.1:${port}`, '--token', TOKENS.operator, '--ca', s.caPath, 'increments', file]);
    return JSON.parse(stdout);
  };
  const direct = await run(s.port);
  await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: {} });
  await moveTo(legs[0]);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
  const proxy = await delayProxy(s.port, 500);
  let delayed;
  try { delayed = await run(proxy.port); } finally { proxy.close(); }
  const d = direct.summary.completion_time_s; const p = delayed.summary.completion_time_s;
  console.log(`5 mm blend: direct ${d.toFixed(3)} s (in flight ≤ ${direct.max_in_flight}), 1 s round trip ${p.toFixed(3)} s (${((p / d - 1) * 100).toFixed(2)} %, rtt estimate ${delayed.rtt_s.toFixed(3)} s, in flight ≤ ${delayed.max_in_flight}); stops ${direct.summary.stops} / ${delayed.summary.stops}`);
  assert.ok(delayed.rtt_s >= 0.9, `the operator measured the round trip: ${delayed.rtt_s} s`);
  assert.ok(delayed.max_in_flight * 0.005 / 0.03 > 1.0, 'more than a round trip of increments in flight');
  assert.equal(delayed.summary.stops, direct.summary.stops);
  assert.ok(Math.abs(p / d - 1) < 0.02, `within 2 %: ${d} s direct, ${p} s delayed`);
});
