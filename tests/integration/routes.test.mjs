// Every route for no token, observer and operator; the lock between two operators; static
// files; answers checked against proto/.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFile } from 'node:child_process';
import { promisify } from 'node:util';
import { startServer, api, rawTls, TOKENS, PAPER_PATH, sleep } from './lib/server.mjs';
import { expectSchema, openapi, schemaNames } from './lib/schemas.mjs';

const run = promisify(execFile);
let s;
before(async () => { s = await startServer(); });
after(async () => { assert.equal(await s.stop(), 0, 'telerobotd exits 0 on SIGTERM'); });

const HIGH = { mode: 'high', waypoints: PAPER_PATH.slice(0, 2), velocity: 0.05, allowance: 0.002 };

// [method, path, body, schema of the success answer, minimum role, needs the lock]
const ROUTES = [
  ['GET', '/api/v1/robot', undefined, 'robot', 'observer', false],
  ['GET', '/api/v1/state', undefined, 'state', 'observer', false],
  ['GET', '/api/v1/session', undefined, 'session', 'observer', false],
  ['GET', '/api/v1/motions', undefined, 'motion_list', 'observer', false],
  ['GET', '/metrics', undefined, null, 'observer', false],
  ['POST', '/api/v1/plans', HIGH, 'plan', 'operator', false],
  ['POST', '/api/v1/lock', { lease_s: 30 }, 'lock', 'operator', false],
  ['DELETE', '/api/v1/lock', undefined, 'lock', 'operator', false],
  ['POST', '/api/v1/stop', {}, 'state', 'operator', true],
  ['POST', '/api/v1/reset', {}, 'state', 'operator', true],
  ['POST', '/api/v1/heartbeat', {}, 'ok', 'operator', true],
  ['POST', '/api/v1/increments', { seq: 1, position: [0.3, 0.0, 0.34], velocity: 0.02 }, 'increment_ack', 'operator', true],
  ['POST', '/api/v1/motions', HIGH, 'motion_info', 'operator', true],
];

test('health needs no token and matches its schema', async () => {
  const r = await api(s, 'GET', '/api/v1/health');
  assert.equal(r.status, 200);
  expectSchema('health', r.json);
  assert.match(r.headers['strict-transport-security'], /max-age=\d+/);
  assert.equal(r.headers['x-content-type-options'], 'nosniff');
});

test('every route without a token answers 401 with the error schema', async () => {
  for (const [m, p, body] of [...ROUTES, ['POST', '/api/v1/estop', {}], ['GET', '/api/v1/motions/m-000001'], ['GET', '/api/v1/motions/m-000001/record.csv']]) {
    const r = await api(s, m, p, { body });
    assert.equal(r.status, 401, `${m} ${p}`);
    expectSchema('error', r.json);
  }
  const bad = await api(s, 'GET', '/api/v1/state', { token: 'not-a-token-at-all' });
  assert.equal(bad.status, 401);
  assert.equal(bad.json.error.code, 'bad_token');
});

test('observer reads but may not command', async () => {
  for (const [m, p, body, schema, role] of [...ROUTES, ['POST', '/api/v1/estop', {}, 'state', 'operator']]) {
    const r = await api(s, m, p, { token: TOKENS.observer, body });
    if (role === 'observer') {
      assert.equal(r.status, 200, `${m} ${p}: ${r.body}`);
      if (schema) expectSchema(schema, r.json);
    } else {
      assert.equal(r.status, 403, `${m} ${p}`);
      expectSchema('error', r.json);
      assert.equal(r.json.error.code, 'forbidden');
    }
  }
});

test('operator commands need the lock (409) and succeed with it', async () => {
  for (const [m, p, body, schema, , needsLock] of ROUTES) {
    if (!needsLock) continue;
    const r = await api(s, m, p, { token: TOKENS.operator, body });
    assert.equal(r.status, 409, `${m} ${p} without the lock: ${r.body}`);
    assert.equal(r.json.error.code, 'lock_required');
  }
  const lock = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } });
  assert.equal(lock.status, 200);
  expectSchema('lock', lock.json);
  assert.equal(lock.json.holder, 'operator');
  for (const [m, p, body, schema, , needsLock] of ROUTES) {
    if (!needsLock || p === '/api/v1/increments') continue;
    const r = await api(s, m, p, { token: TOKENS.operator, body });
    assert.ok(r.status >= 200 && r.status < 300, `${m} ${p}: ${r.status} ${r.body}`);
    if (schema) expectSchema(schema, r.json);
    if (p === '/api/v1/motions') {
      assert.equal(r.status, 201);
      assert.equal(r.headers.location, `/api/v1/motions/${r.json.id}`);
      const one = await api(s, 'GET', r.headers.location, { token: TOKENS.observer });
      expectSchema('motion_info', one.json);
      const busy = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body: HIGH });
      assert.equal(busy.status, 409);
      assert.equal(busy.json.error.code, 'motion_running');
      const stop = await api(s, 'POST', '/api/v1/stop', { token: TOKENS.operator, body: {} });
      assert.equal(stop.status, 200);
      expectSchema('state', stop.json);
      for (let i = 0; i < 100; i++) {
        const st = await api(s, 'GET', '/api/v1/state', { token: TOKENS.operator });
        if (st.json.motion_id === null) break;
        await sleep(50);
      }
      const ended = await api(s, 'GET', r.headers.location, { token: TOKENS.observer });
      expectSchema('motion_info', ended.json);
      assert.equal(ended.json.status, 'stopped');
      const csv = await api(s, 'GET', `${r.headers.location}/record.csv`, { token: TOKENS.observer });
      assert.equal(csv.status, 200);
      assert.match(csv.headers['content-type'], /^text\/csv/);
      assert.match(csv.body.split('\n')[0], /^cycle,t,/);
    }
  }
  const est = await api(s, 'POST', '/api/v1/estop', { token: TOKENS.operator, body: {} });
  assert.equal(est.status, 200);
  expectSchema('state', est.json);
  assert.equal(est.json.controller, 'estop');
  const reset = await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} });
  assert.equal(reset.status, 200);
  assert.notEqual(reset.json.controller, 'estop');
  const rel = await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
  assert.equal(rel.status, 200);
  assert.equal(rel.json.holder, null);
});

test('two operators contend for the lock: the second gets 409 and cannot command', async () => {
  const a = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.alice, body: { lease_s: 2 } });
  assert.equal(a.status, 200);
  assert.equal(a.json.holder, 'alice');
  const b = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.bob, body: {} });
  assert.equal(b.status, 409);
  assert.equal(b.json.error.code, 'lock_held');
  expectSchema('error', b.json);
  const cmd = await api(s, 'POST', '/api/v1/stop', { token: TOKENS.bob, body: {} });
  assert.equal(cmd.status, 409);
  const rel = await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.bob });
  assert.equal(rel.status, 409, 'bob cannot release alice\'s lock');
  const st = await api(s, 'GET', '/api/v1/state', { token: TOKENS.bob });
  assert.equal(st.json.lock.holder, 'alice');
  // estop needs only the operator role, never the lock.
  const est = await api(s, 'POST', '/api/v1/estop', { token: TOKENS.bob, body: {} });
  assert.equal(est.status, 200);
  const reset = await api(s, 'POST', '/api/v1/reset', { token: TOKENS.alice, body: {} });
  assert.equal(reset.status, 200);
  // The lease runs out: bob may take it.
  await sleep(2200);
  const b2 = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.bob, body: {} });
  assert.equal(b2.status, 200);
  assert.equal(b2.json.holder, 'bob');
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.bob });
});

test('unknown routes 404, wrong methods 405, both as JSON errors', async () => {
  const r = await api(s, 'GET', '/api/v1/nope', { token: TOKENS.operator });
  assert.equal(r.status, 404);
  expectSchema('error', r.json);
  const m = await api(s, 'GET', '/api/v1/motions/does-not-exist', { token: TOKENS.operator });
  assert.equal(m.status, 404);
  assert.equal(m.json.error.code, 'motion_not_found');
  const w = await api(s, 'PUT', '/api/v1/state', { token: TOKENS.operator });
  assert.equal(w.status, 405);
  expectSchema('error', w.json);
  assert.equal(w.headers.allow, 'GET, HEAD', 'a 405 says which methods the route takes');
});

test('metrics are Prometheus text with loop, connection and stream figures', async () => {
  const r = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  assert.equal(r.status, 200);
  assert.match(r.headers['content-type'], /^text\/plain/);
  for (const name of ['telerobot_control_wake_latency_microseconds', 'telerobot_control_compute_microseconds',
    'telerobot_control_deadline_misses_total', 'telerobot_connections_open', 'telerobot_stream_messages_sent_total',
    'telerobot_stream_messages_dropped_total', 'telerobot_http_requests_total{status="200"}']) {
    assert.ok(r.body.includes(name), name);
  }
});

test('metrics have a request-latency histogram by route class, cumulative, made-up paths folded', async () => {
  for (const p of ['/api/v1/state', '/api/v1/state', '/api/v1/motions/m-424242', '/api/v1/no-such-route-xyz']) {
    await api(s, 'GET', p, { token: TOKENS.observer });
  }
  const r = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  const series = (route) => r.body.split('\n').filter((l) => l.startsWith(`telerobot_http_request_duration_seconds_bucket{route="${route}",`))
    .map((l) => Number(l.split(' ').at(-1)));
  assert.match(r.body, /# TYPE telerobot_http_request_duration_seconds histogram/);
  for (const route of ['state', 'motion', 'other']) {
    const b = series(route);
    assert.ok(b.length >= 2, `buckets for ${route}`);
    for (let i = 1; i < b.length; i++) assert.ok(b[i] >= b[i - 1], `${route}: cumulative`);
    const count = Number(r.body.match(new RegExp(`telerobot_http_request_duration_seconds_count\\{route="${route}"\\} (\\d+)`))[1]);
    assert.equal(b.at(-1), count, `${route}: +Inf bucket is the count`);
  }
  assert.ok(!r.body.includes('no-such-route-xyz'), 'paths never become labels');
  const state = r.body.match(/telerobot_http_request_duration_seconds_sum\{route="state"\} ([0-9.e-]+)/)[1];
  const count = r.body.match(/telerobot_http_request_duration_seconds_count\{route="state"\} (\d+)/)[1];
  console.log(`latency: GET state ${count} requests, mean ${(Number(state) / Number(count) * 1e6).toFixed(0)} µs`);
});

test('static console files: index, vendor packages only, no traversal, content types and CSP', async () => {
  const index = await api(s, 'GET', '/');
  assert.equal(index.status, 200);
  assert.match(index.headers['content-type'], /^text\/html/);
  assert.match(index.headers['content-security-policy'], /default-src 'self'/);
  const vendor = await api(s, 'GET', '/vendor/uplot/package.json');
  assert.equal(vendor.status, 200);
  assert.match(vendor.headers['content-type'], /^application\/json/);
  for (const p of ['/vendor/playwright-core/package.json', '/node_modules/uplot/package.json', '/../config/robot.json',
    '/%2e%2e/config/robot.json', '/vendor/uplot/../../package.json', '/.hidden', '/package-lock.json/../x']) {
    const r = await api(s, 'GET', p);
    assert.equal(r.status, 404, p);
  }
});

test('HEAD is answered wherever GET is: the same status and headers, no body, and the connection goes on', async () => {
  for (const [p, token] of [['/', undefined], ['/vendor/uplot/package.json', undefined], ['/api/v1/health', undefined],
    ['/api/v1/state', TOKENS.observer], ['/api/v1/state', undefined], ['/api/v1/nope', TOKENS.observer], ['/nope.html', undefined]]) {
    const get = await api(s, 'GET', p, { token });
    const head = await api(s, 'HEAD', p, { token });
    assert.equal(head.status, get.status, `HEAD ${p}`);
    assert.equal(head.body, '', `HEAD ${p}: no body`);
    assert.equal(head.headers['content-type'], get.headers['content-type'], `HEAD ${p}`);
    assert.equal(head.headers['content-security-policy'], get.headers['content-security-policy'], `HEAD ${p}`);
    // The length GET's body has (a state changes between the two requests; its length may too).
    if (!p.startsWith('/api/v1/state') || !token) assert.equal(Number(head.headers['content-length']), Buffer.byteLength(get.body), `HEAD ${p}: Content-Length`);
  }
  // On one connection: the next response follows the HEAD's headers at once (no body between).
  const index = await api(s, 'GET', '/');
  const raw = (await rawTls(s, 'HEAD / HTTP/1.1\r\nHost: localhost\r\n\r\nGET /api/v1/health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n', { timeoutMs: 5000 })).toString('latin1');
  const end = raw.indexOf('\r\n\r\n');
  assert.match(raw, /^HTTP\/1\.1 200 /);
  assert.equal(Number(raw.slice(0, end).match(/^content-length: *(\d+)/im)?.[1]), Buffer.byteLength(index.body));
  assert.match(raw.slice(end + 4), /^HTTP\/1\.1 200 [^]*"status":"ok"/, 'the next response comes right after the headers');
  // A route without GET: 405, as for any other method it does not take.
  const post = await api(s, 'HEAD', '/api/v1/estop', { token: TOKENS.operator });
  assert.equal(post.status, 405);
  assert.equal(post.headers.allow, 'POST');
  assert.equal(post.body, '');
});

test('login sets a Secure HttpOnly SameSite=Strict cookie; bad logins are refused', async () => {
  const bad = await api(s, 'POST', '/api/v1/login', { body: { token: 'wrong-wrong-wrong' } });
  assert.equal(bad.status, 401);
  expectSchema('error', bad.json);
  const ok = await api(s, 'POST', '/api/v1/login', { body: { token: TOKENS.observer } });
  assert.equal(ok.status, 200);
  expectSchema('session', ok.json);
  const cookie = ok.headers['set-cookie'][0];
  assert.match(cookie, /HttpOnly/);
  assert.match(cookie, /Secure/);
  assert.match(cookie, /SameSite=Strict/);
  const who = await api(s, 'GET', '/api/v1/session', { headers: { cookie: cookie.split(';')[0] } });
  assert.equal(who.status, 200);
  assert.equal(who.json.role, 'observer');
});

test('curl speaks to it with the printed CA; TLS 1.1 is refused', async () => {
  const { stdout } = await run('curl', ['-sS', '--cacert', s.caPath, `${s.url}/api/v1/health`]);
  assert.deepEqual(JSON.parse(stdout), { status: 'ok' });
  await assert.rejects(run('curl', ['-sS', '--cacert', s.caPath, '--tlsv1.1', '--tls-max', '1.1', `${s.url}/api/v1/health`]));
});

test('openapi.json names every route tested and every schema it refers to exists', () => {
  assert.equal(openapi.openapi, '3.1.0');
  for (const [m, p] of ROUTES) assert.ok(openapi.paths[p]?.[m.toLowerCase()], `${m} ${p} in openapi.json`);
  for (const p of ['/api/v1/health', '/api/v1/estop', '/api/v1/stream', '/api/v1/login', '/api/v1/motions/{id}', '/api/v1/motions/{id}/record.csv', '/'])
    assert.ok(openapi.paths[p], p);
  const refs = JSON.stringify(openapi).match(/schemas\/[a-z_]+\.json/g);
  for (const r of refs) assert.ok(schemaNames.includes(r.slice(8, -5)), r);
});
