// A valid operator can always stop the arm (issue 7): E-STOP is answered 200 within 250 ms
// after failed logins from the operator's own address (made by a foreign page), with 150 idle
// connections from it, while three heavy plans are being computed, and over the stream.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import { once } from 'node:events';
import { execFileSync } from 'node:child_process';
import { startServer, api, openStream, heavyRequest, TOKENS, sleep } from './lib/server.mjs';

let s;
before(async () => { s = await startServer(); });
after(async () => { assert.equal(await s.stop(), 0); });

async function timedEstop() {
  const t0 = process.hrtime.bigint();
  const r = await api(s, 'POST', '/api/v1/estop', { token: TOKENS.operator, body: {} });
  return { r, ms: Number(process.hrtime.bigint() - t0) / 1e6 };
}

async function reset() {
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } })).status, 200);
  const r = await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} });
  assert.equal(r.status, 200, r.body);
  assert.notEqual(r.json.controller, 'estop');
}

test('E-STOP within 250 ms after failed logins, with 150 idle connections, during three heavy plans, and over the stream', async (t) => {
  // The console's stream, open before the attack (as an operator's would be).
  const op = openStream(s, { token: TOKENS.operator });
  const idle = [];
  // Should an assertion fail, the next tests still start from an idle server.
  t.after(async () => { for (const c of idle) c.destroy(); op.close(); await reset().catch(() => {}); });
  await op.opened;

  // Eleven failed logins from the operator's address, sent with a foreign Origin.
  const failed = [];
  for (let i = 0; i < 11; i++) {
    failed.push((await api(s, 'POST', '/api/v1/login', { body: { token: `guess-${i}-xxxxxxxxxxxx` }, headers: { origin: 'https://evil.example' } })).status);
  }
  assert.ok(failed.slice(-1)[0] === 429, `the guesser is limited: ${failed}`);

  // 150 idle TCP connections from the same address: no TLS, no request.
  for (let i = 0; i < 150; i++) {
    const c = net.connect(s.port, '127.0.0.1');
    c.on('error', () => {});
    idle.push(c);
  }
  await Promise.all(idle.map((c) => once(c, 'connect').catch(() => {})));

  // Three heavy plans (a few hundred ms each), one from each operator identity.
  const plans = [TOKENS.operator, TOKENS.alice, TOKENS.bob].map((token, k) => {
    const t0 = Date.now();
    return api(s, 'POST', '/api/v1/plans', { token, body: heavyRequest(1000, k + 1), timeoutMs: 120000 })
      .then((r) => ({ status: r.status, ms: Date.now() - t0 }));
  });
  await sleep(150);  // the first is being computed, the others wait in the planner's queue

  const rest = await timedEstop();
  console.log(`estop by POST under attack: ${rest.r.status} in ${rest.ms.toFixed(1)} ms, controller ${rest.r.json?.controller}`);
  assert.equal(rest.r.status, 200, rest.r.body);
  assert.equal(rest.r.json.controller, 'estop');
  assert.ok(rest.ms < 250, `answered in ${rest.ms} ms`);

  await reset();
  // The estop by POST sent its event to this stream too: wait for the one that follows.
  const seen = op.messages.length;
  const t0 = process.hrtime.bigint();
  op.send({ type: 'estop' });
  const ev = await op.waitFor((m) => m.type === 'event' && m.event === 'estop' && op.messages.indexOf(m) >= seen, 2000);
  const streamMs = Number(process.hrtime.bigint() - t0) / 1e6;
  console.log(`estop by stream message under attack: event in ${streamMs.toFixed(1)} ms ("${ev.message}")`);
  assert.ok(streamMs < 250, `event after ${streamMs} ms`);
  const st = await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer });
  assert.equal(st.json.controller, 'estop');

  const results = await Promise.all(plans);
  console.log(`heavy plans: ${results.map((p) => `${p.status} in ${p.ms} ms`).join(', ')}`);
  assert.ok(results.every((p) => p.status === 200 || p.status === 503), JSON.stringify(results));
  const metrics = (await api(s, 'GET', '/metrics', { token: TOKENS.observer })).body;
  const evicted = Number(metrics.match(/^telerobot_connections_evicted_total (\d+)/m)[1]);
  console.log(`connections evicted to make room: ${evicted}`);
  assert.ok(evicted > 0, 'the idle connections were evicted, not the operator refused');
});

test('observers may not E-STOP over the stream; an estop while in estop is answered at once', async () => {
  const ob = openStream(s, { token: TOKENS.observer });
  await ob.opened;
  ob.send({ type: 'estop' });
  const err = await ob.waitFor((m) => m.type === 'error');
  assert.equal(err.error.code, 'forbidden');
  assert.equal((await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.controller, 'idle');
  const op = openStream(s, { token: TOKENS.operator });
  await op.opened;
  op.send({ type: 'estop' });
  await op.waitFor((m) => m.type === 'event' && m.event === 'estop');
  const before = op.messages.filter((m) => m.event === 'estop').length;
  op.send({ type: 'estop' });
  await sleep(300);
  assert.equal(op.messages.filter((m) => m.event === 'estop').length, before + 1, 'a second estop is acknowledged too');
  await reset();
  ob.close(); op.close();
});

test('out of file descriptors the server backs off, frees unauthenticated sockets and still answers E-STOP', async () => {
  // Leave the server only a few spare descriptors (it holds about twenty of its own).
  const fds = (await import('node:fs')).readdirSync(`/proc/${s.proc.pid}/fd`).length;
  const limit = fds + 8;
  execFileSync('prlimit', ['--pid', String(s.proc.pid), `--nofile=${limit}:`]); // the soft limit only
  const idle = [];
  for (let i = 0; i < 40; i++) {
    const c = net.connect(s.port, '127.0.0.1');
    c.on('error', () => {});
    idle.push(c);
  }
  await sleep(500);
  const rest = await timedEstop();
  console.log(`estop with ${limit} descriptors and 40 idle connections: ${rest.r.status} in ${rest.ms.toFixed(1)} ms`);
  assert.equal(rest.r.status, 200);
  assert.ok(rest.ms < 250 + 100, `answered in ${rest.ms} ms (a 50 ms back-off at most twice)`);
  const metrics = (await api(s, 'GET', '/metrics', { token: TOKENS.observer })).body;
  const backoffs = Number(metrics.match(/^telerobot_accept_backoffs_total (\d+)/m)[1]);
  console.log(`accept back-offs: ${backoffs}`);
  assert.ok(backoffs > 0, 'the limit was reached');
  for (const c of idle) c.destroy();
  execFileSync('prlimit', ['--pid', String(s.proc.pid), '--nofile=2048:']);
  await reset();
});
