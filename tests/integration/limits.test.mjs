// Limits on what a stranger can send: commands per second, connections per address, failed
// logins, handshake and idle timeouts. Each refusal is the contract's JSON error.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import tls from 'node:tls';
import { startServer, api, TOKENS, sleep } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

let s;
before(async () => {
  s = await startServer({ config: {
    limits: { commands_per_s: 2, command_burst: 3, max_connections_per_address: 4, handshake_timeout_s: 1, idle_timeout_s: 1 },
    auth: { login_failures_per_minute: 3 },
  } });
});
after(async () => { assert.equal(await s.stop(), 0); });

test('commands beyond the per-second budget get 429 and change nothing', async () => {
  const codes = [];
  for (let i = 0; i < 6; i++) codes.push((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: { lease_s: 5 } })).status);
  assert.ok(codes.includes(429), codes.join(','));
  const r = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: {} });
  if (r.status === 429) { expectSchema('error', r.json); assert.equal(r.json.error.code, 'rate_limited'); }
  // estop is never rate limited.
  for (let i = 0; i < 5; i++) assert.equal((await api(s, 'POST', '/api/v1/estop', { token: TOKENS.alice, body: {} })).status, 200);
  await sleep(1500);
  assert.equal((await api(s, 'POST', '/api/v1/reset', { token: TOKENS.alice, body: {} })).status, 200);
  assert.equal((await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.alice })).status, 200);
});

// A TLS socket that has sent one authenticated keep-alive request and read its answer.
async function authenticatedSocket() {
  const c = tls.connect({ host: '127.0.0.1', port: s.port, ca: s.ca, servername: 'localhost' });
  await new Promise((r, e) => { c.once('secureConnect', r); c.once('error', e); });
  c.write(`GET /api/v1/state HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer ${TOKENS.observer}\r\n\r\n`);
  await new Promise((r) => { let got = ''; c.on('data', (d) => { got += d; if (/\r\n\r\n[\s\S]*\}$/.test(got)) r(); }); });
  return c;
}

test('idle unauthenticated connections at the per-address cap make room: the oldest is evicted', async () => {
  const socks = [];
  const closed = [];
  for (let i = 0; i < 4; i++) {
    const c = tls.connect({ host: '127.0.0.1', port: s.port, ca: s.ca, servername: 'localhost' });
    await new Promise((r) => c.once('secureConnect', r));
    c.on('close', () => closed.push(i));
    socks.push(c);
  }
  const r = await api(s, 'GET', '/api/v1/health');
  assert.equal(r.status, 200, 'a new connection is served, not refused');
  await sleep(100);
  assert.deepEqual(closed, [0], 'the oldest idle connection was closed to make room');
  for (const c of socks) c.destroy();
});

test('when every connection at the cap has authenticated, a new one is closed at accept, before TLS', async () => {
  const socks = [];
  for (let i = 0; i < 4; i++) socks.push(await authenticatedSocket());
  const extra = tls.connect({ host: '127.0.0.1', port: s.port, ca: s.ca, servername: 'localhost' });
  const outcome = await new Promise((r) => {
    extra.once('secureConnect', () => r('handshaken'));
    extra.once('error', () => r('closed'));
    extra.once('close', () => r('closed'));
  });
  assert.equal(outcome, 'closed');
  const m = await api(s, 'GET', '/metrics', { token: TOKENS.observer }).catch(() => null);
  assert.equal(m, null, 'still full: even this request finds no room');
  for (const c of socks) c.destroy();
  await sleep(200);
  const metrics = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  assert.match(metrics.body, /telerobot_connections_refused_total [1-9]/);
  assert.equal((await api(s, 'GET', '/api/v1/health')).status, 200);
});

test('a client that never handshakes, or trickles its request, is cut off', async () => {
  const raw = net.connect(s.port, '127.0.0.1');
  const t0 = Date.now();
  await new Promise((r) => raw.once('close', r));
  const handshake = Date.now() - t0;
  const slow = tls.connect({ host: '127.0.0.1', port: s.port, ca: s.ca, servername: 'localhost' });
  await new Promise((r) => slow.once('secureConnect', r));
  const t1 = Date.now();
  slow.write('GET /api/v1/health HTTP/1.1\r\nHost: x\r\n');
  const timer = setInterval(() => slow.write('X-a: b\r\n'), 200);
  await new Promise((r) => slow.once('close', r));
  clearInterval(timer);
  const idle = Date.now() - t1;
  console.log(`timeouts: no handshake closed after ${handshake} ms, trickled request after ${idle} ms`);
  assert.ok(handshake < 3000);
  assert.ok(idle < 3000);
});

test('invalid tokens are rate limited per address (429); valid tokens from that address are still served', async () => {
  const codes = [];
  for (let i = 0; i < 5; i++) codes.push((await api(s, 'POST', '/api/v1/login', { body: { token: `wrong-${i}-xxxxxxxxxx` } })).status);
  assert.deepEqual(codes, [401, 401, 401, 429, 429]);
  const bad = await api(s, 'GET', '/api/v1/state', { token: 'not-the-token-xxxxxxxx' });
  assert.equal(bad.status, 429);
  expectSchema('error', bad.json);
  assert.equal(bad.json.error.code, 'too_many_attempts');
  const r = await api(s, 'POST', '/api/v1/login', { body: { token: TOKENS.operator } });
  assert.equal(r.status, 200, 'the right token is never locked out by the wrong ones');
  assert.equal((await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).status, 200);
  const e = await api(s, 'POST', '/api/v1/estop', { token: TOKENS.operator, body: {} });
  assert.equal(e.status, 200);
  assert.equal(e.json.controller, 'estop');
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: {} })).status, 200);
  assert.equal((await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} })).status, 200);
  assert.equal((await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator })).status, 200);
});

test('realtime.require: a loop that cannot get real-time scheduling does not run; the reason is given', async () => {
  // priority 0 asks for a normal thread: with `require` telerobotd refuses to start.
  await assert.rejects(startServer({ config: { realtime: { priority: 0, require: true } } }),
    (e) => /exited 1/.test(e.message) && /realtime\.require/.test(e.message) && /normal thread/.test(e.message));
  // Without `require` the fallback runs, says so at start and in /metrics.
  const soft = await startServer({ config: { realtime: { priority: 0 } } });
  try {
    assert.match(soft.stderr(), /control loop: normal thread by request/);
    const m = await api(soft, 'GET', '/metrics', { token: TOKENS.observer });
    assert.match(m.body, /telerobot_control_realtime_scheduling 0/);
  } finally { assert.equal(await soft.stop(), 0); }
});
