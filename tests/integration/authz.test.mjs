// Authorization holes closed (issue 7): heartbeats count only from the lock holder, cookie
// writes need an allowed Origin, the lock is checked again when a planned motion starts, and
// logout or session expiry closes that session's streams.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, openStream, heavyRequest, TOKENS, PAPER_PATH, sleep } from './lib/server.mjs';
import { waitIdle as waitIdleOf } from './lib/server.mjs';

let s;
before(async () => { s = await startServer({ config: { auth: { session_ttl_s: 3 } } }); });
after(async () => { assert.equal(await s.stop(), 0); });

const origin = () => `https://127.0.0.1:${s.port}`;

async function login(token = TOKENS.operator) {
  const r = await api(s, 'POST', '/api/v1/login', { body: { token }, headers: { origin: origin() } });
  assert.equal(r.status, 200);
  return r.headers['set-cookie'][0].split(';')[0];
}

const waitIdle = () => waitIdleOf(s);

test('heartbeats from an operator who does not hold the lock do not keep the watchdog fed', async () => {
  const alice = openStream(s, { token: TOKENS.alice });
  const bob = openStream(s, { token: TOKENS.bob });
  await Promise.all([alice.opened, bob.opened]);
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: { lease_s: 60 } })).status, 200);
  const st = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.alice })).json;
  // Slow increments that take seconds to run, then alice falls silent; bob keeps beating.
  let seq = st.increments.last_seq;
  for (let k = 1; k <= 5; k++) alice.send({ type: 'increment', seq: ++seq, position: [st.x[0], st.x[1], st.x[2] - 0.004 * k], velocity: 0.005, policy: 'blend' });
  const acks = await alice.waitFor((m) => m.type === 'ack' && m.seq === seq);
  assert.ok(acks);
  const beat = setInterval(() => bob.send({ type: 'heartbeat' }), 50);
  const t0 = Date.now();
  const wd = await alice.waitFor((m) => m.type === 'event' && m.event === 'watchdog', 3000).finally(() => clearInterval(beat));
  const latency = Date.now() - t0;
  console.log(`watchdog tripped ${latency} ms after alice fell silent, bob beating all along ("${wd.message}")`);
  assert.ok(latency < 1500, `tripped after ${latency} ms`);
  await waitIdle();
  // The holder's own heartbeats do keep it fed.
  const st2 = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.alice })).json;
  seq = st2.increments.last_seq;
  alice.messages.length = 0;
  alice.send({ type: 'increment', seq: ++seq, position: [st2.x[0], st2.x[1], st2.x[2] + 0.006], velocity: 0.005, policy: 'blend' });
  const own = setInterval(() => alice.send({ type: 'heartbeat' }), 50);
  await alice.waitFor((m) => m.type === 'event' && m.event === 'increment_done' && m.seq === seq, 5000).finally(() => clearInterval(own));
  assert.ok(!alice.messages.some((m) => m.event === 'watchdog'), 'no watchdog while the holder beats');
  await waitIdle();
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.alice });
  alice.close(); bob.close();
});

test('a write made with a session cookie needs an allowed Origin, or Sec-Fetch-Site: same-origin', async () => {
  const cookie = await login();
  const post = (headers) => api(s, 'POST', '/api/v1/lock', { body: { lease_s: 5 }, headers: { cookie, ...headers } });
  const none = await post({});
  assert.equal(none.status, 403);
  assert.equal(none.json.error.code, 'origin_not_allowed');
  assert.equal((await post({ origin: 'https://evil.example' })).status, 403);
  assert.equal((await post({ 'sec-fetch-site': 'cross-site' })).status, 403);
  assert.equal((await post({ 'sec-fetch-site': 'same-origin' })).status, 200);
  assert.equal((await post({ origin: origin() })).status, 200);
  // Reads need no Origin.
  assert.equal((await api(s, 'GET', '/api/v1/state', { headers: { cookie } })).status, 200);
  // Logout is a write too: a foreign page cannot end the session.
  assert.equal((await api(s, 'POST', '/api/v1/logout', { headers: { cookie, origin: 'https://evil.example' } })).status, 403);
  assert.equal((await api(s, 'GET', '/api/v1/session', { headers: { cookie } })).status, 200);
  await api(s, 'DELETE', '/api/v1/lock', { headers: { cookie, origin: origin() } });
});

test('the lock is checked again when a planned motion starts: lost while planning, the motion is refused', async () => {
  await waitIdle();
  const before = (await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer })).json.motions.length;
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: { lease_s: 60 } })).status, 200);
  // Bob's three heavy plans keep the one planner thread busy (a few hundred ms each) well past
  // the lock changing hands; alice's motion waits behind them in the queue (4 places).
  const heavies = [3, 4, 5].map((k) => api(s, 'POST', '/api/v1/plans', { token: TOKENS.bob, body: heavyRequest(1000, k) }));
  await sleep(100);
  const motion = api(s, 'POST', '/api/v1/motions', { token: TOKENS.alice, body: { mode: 'high', waypoints: PAPER_PATH, velocity: 0.05 } });
  await sleep(100);
  assert.equal((await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.alice })).status, 200);
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.bob, body: { lease_s: 60 } })).status, 200);
  const [m, ...hs] = await Promise.all([motion, ...heavies]);
  for (const h of hs) assert.equal(h.status, 200);
  assert.equal(m.status, 409, m.body);
  assert.equal(m.json.error.code, 'lock_held');
  const after = (await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer })).json.motions.length;
  assert.equal(after, before, 'no motion started');
  assert.equal((await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.motion_id, null);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.bob });
});

test('logout closes the session\'s streams; a bearer-token stream stays open', async () => {
  const cookie = await login();
  const browser = openStream(s, { cookie, origin: origin() });
  const script = openStream(s, { token: TOKENS.operator });
  await Promise.all([browser.opened, script.opened]);
  const closed = new Promise((r) => browser.ws.once('close', r));
  assert.equal((await api(s, 'POST', '/api/v1/logout', { headers: { cookie, origin: origin() } })).status, 200);
  await Promise.race([closed, sleep(2000).then(() => { throw new Error('the stream stayed open after logout'); })]);
  assert.equal((await api(s, 'GET', '/api/v1/session', { headers: { cookie } })).status, 401);
  await sleep(200);
  assert.equal(script.ws.readyState, script.ws.OPEN);
  script.close();
});

test('an expired session\'s streams are closed (session_ttl_s 3)', async () => {
  const cookie = await login();
  const browser = openStream(s, { cookie, origin: origin() });
  await browser.opened;
  const t0 = Date.now();
  await new Promise((r) => browser.ws.once('close', r));
  const lived = Date.now() - t0;
  console.log(`a stream of a 3 s session closed after ${lived} ms`);
  assert.ok(lived < 5000);
  assert.equal((await api(s, 'GET', '/api/v1/session', { headers: { cookie } })).status, 401);
});
