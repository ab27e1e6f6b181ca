// Hostile input (issue 7): no request line, header, body or frame kills or wedges telerobotd.
// Each case that once killed the process is sent here as raw bytes; afterwards the server
// still answers, a motion still runs to its end and its memory stays bounded.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { once } from 'node:events';
import net from 'node:net';
import WebSocket from 'ws';
import {
  startServer, api, openStream, rawTls, parseRawResponse, memoryOf, heavyRequest, TOKENS, TELEROBOTD, SOURCE_DIR, sleep,
} from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

let s;
before(async () => {
  s = await startServer();
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 600 } })).status, 200);
});
after(async () => { if (s.proc.exitCode === null) assert.equal(await s.stop(), 0); });

const FF = Buffer.from([0xff]);
const cat = (...parts) => Buffer.concat(parts.map((p) => (Buffer.isBuffer(p) ? p : Buffer.from(p, 'latin1'))));
const request = (line, headers, body = Buffer.alloc(0)) =>
  cat(line, '\r\n', 'Host: localhost\r\n', ...headers.map((h) => cat(h, '\r\n')), `Content-Length: ${body.length}\r\n`, 'Connection: close\r\n\r\n', body);
const auth = `Authorization: Bearer ${TOKENS.operator}`;

async function alive() {
  assert.equal(s.proc.exitCode, null, `telerobotd died: ${s.stderr().slice(-2000)}`);
  const r = await api(s, 'GET', '/api/v1/health');
  assert.equal(r.status, 200);
}

// Every raw case: the answer is an HTTP error with the contract's JSON body (or a closed
// connection), carries no raw 0xFF byte, and the process lives on.
const RAW = [
  ['login with a 0xFF token', request('POST /api/v1/login HTTP/1.1', ['Content-Type: application/json'], cat('{"token":"', FF, '"}')), [400]],
  ['a 0xFF path', request(cat('GET /api/', FF, ' HTTP/1.1'), []), [400, 404]],
  ['a 0xFF path with a token', request(cat('GET /api/v1/', FF, FF, ' HTTP/1.1'), [auth]), [400, 404]],
  ['a 0xFF static path', request(cat('GET /', FF, '.html HTTP/1.1'), []), [400, 404]],
  ['a 0xFF field name in a plan', request('POST /api/v1/plans HTTP/1.1', [auth], cat('{"mode":"high","waypoints":[[0.3,0,0.3],[0.31,0,0.3]],"velocity":0.03,"', FF, '":1}')), [400]],
  ['a 0xFF field name in a plan, valid UTF-8 escape', request('POST /api/v1/plans HTTP/1.1', [auth], cat('{"mode":"high","waypoints":[[0.3,0,0.3],[0.31,0,0.3]],"velocity":0.03,"\\udcff":1}')), [400]],
  ['a 0xFF mode', request('POST /api/v1/motions HTTP/1.1', [auth], cat('{"mode":"', FF, '"}')), [400]],
  ['a 0xFF policy', request('POST /api/v1/plans HTTP/1.1', [auth], cat('{"mode":"low","waypoints":[[0.3,0,0.3],[0.31,0,0.3]],"velocity":0.02,"policy":"\\udcff"}')), [400]],
  ['a 0xFF increment field', request('POST /api/v1/increments HTTP/1.1', [auth], cat('{"seq":1,"position":[0.3,0,0.3],"velocity":0.02,"\\ud800x":1}')), [400]],
  ['a 0xFF bearer token', request('GET /api/v1/state HTTP/1.1', [cat('Authorization: Bearer ', FF, FF)]), [401, 429]],
  ['a 0xFF Authorization scheme', request('GET /api/v1/state HTTP/1.1', [cat('Authorization: ', FF)]), [401, 429]],
  ['a 0xFF session cookie', request('GET /api/v1/state HTTP/1.1', [cat('Cookie: telerobot_session=', FF)]), [401]],
  ['a 0xFF Origin on login', request('POST /api/v1/login HTTP/1.1', [cat('Origin: https://', FF)], Buffer.from(`{"token":"${TOKENS.operator}"}`)), [403]],
  ['a 0xFF method', request(cat(FF, 'GET /api/v1/health HTTP/1.1'), []), [400, 405]],
  ['a lone surrogate in a login', request('POST /api/v1/login HTTP/1.1', [], Buffer.from('{"token":"\\ud800"}')), [400]],
  ['NUL bytes in a body', request('POST /api/v1/plans HTTP/1.1', [auth], Buffer.from('{"mode":"\u0000high"}')), [400]],
  ['NUL in the path', request('GET /api/v1/\u0000state HTTP/1.1', [auth]), [400, 404]],
  ['a huge number', request('POST /api/v1/plans HTTP/1.1', [auth], Buffer.from('{"mode":"high","waypoints":[[1e308,0,0.3],[0.3,0,0.3]],"velocity":1e400}')), [400]],
  ['a huge integer seq', request('POST /api/v1/increments HTTP/1.1', [auth], Buffer.from('{"seq":123456789012345678901234567890,"position":[0.3,0,0.3],"velocity":0.02}')), [400]],
  ['a deep document', request('POST /api/v1/lock HTTP/1.1', [auth], Buffer.from('{"a":'.repeat(5000) + '1' + '}'.repeat(5000))), [400, 413]],
  ['a Content-Length that lies', request('POST /api/v1/plans HTTP/1.1', [auth, 'Content-Length: 999999999'], Buffer.from('{}')), [400, 413]],
  ['a bad chunked body', cat('POST /api/v1/plans HTTP/1.1\r\nHost: x\r\n', auth, '\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n{}\r\n0\r\n\r\n'), [400]],
  ['a request line of junk', cat(FF, FF, ' ', FF, '\r\n\r\n'), [400]],
  ['an upgrade to somewhere else', request('GET /api/v1/state HTTP/1.1', ['Upgrade: websocket', 'Connection: Upgrade', 'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==', 'Sec-WebSocket-Version: 13']), [404]],
  ['an upgrade with a 0xFF key', request('GET /api/v1/stream HTTP/1.1', [auth, 'Upgrade: websocket', 'Connection: Upgrade', cat('Sec-WebSocket-Key: ', FF), 'Sec-WebSocket-Version: 13']), [400]],
  ['an upgrade of version 99', request('GET /api/v1/stream HTTP/1.1', [auth, 'Upgrade: websocket', 'Connection: Upgrade', 'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==', 'Sec-WebSocket-Version: 99']), [400]],
];

test('invalid UTF-8 and other raw bytes in any part of a request are answered as errors, never kill the server', async () => {
  for (const [label, bytes, statuses] of RAW) {
    const raw = await rawTls(s, bytes);
    const r = parseRawResponse(raw);
    assert.ok(statuses.includes(r.status), `${label}: status ${r.status}: ${raw.toString('latin1').slice(0, 300)}`);
    if (r.status !== null) {
      expectSchema('error', r.json);
      assert.ok(!raw.includes(0xff), `${label}: the answer carries no raw client byte`);
      assert.ok(r.json.error.message.length > 10, `${label}: a sentence`);
    }
    await alive();
  }
});

// One stream message of raw bytes; resolves the close code (or null while still open).
async function sendFrame(token, data, { binary }) {
  const c = openStream(s, { token });
  await c.opened;
  const closed = new Promise((r) => c.ws.once('close', (code) => r(code)));
  c.ws.send(data, { binary });
  const code = await Promise.race([closed, sleep(1500).then(() => null)]);
  if (code === null) c.close();
  return { code, messages: c.messages };
}

test('binary frames are refused with close 1003 and invalid UTF-8 text with 1007, for observers and operators', async () => {
  for (const token of [TOKENS.observer, TOKENS.operator]) {
    const bin = await sendFrame(token, FF, { binary: true });
    assert.equal(bin.code, 1003);
    const err = bin.messages.find((m) => m.type === 'error');
    assert.equal(err?.error.code, 'binary_not_supported');
    const bad = await sendFrame(token, FF, { binary: false });
    assert.equal(bad.code, 1007, 'Beast closes a text frame that is not UTF-8');
    await alive();
  }
});

test('stream messages with odd content are answered, never echoed raw, and the stream goes on', async () => {
  const c = openStream(s, { token: TOKENS.operator });
  await c.opened;
  const cases = [
    '{"type":"\\udcff"}', '{"type":"increment","seq":"\\ud800","position":[0,0,0],"velocity":1}',
    '{"type":"increment","seq":{"a":[[[[1]]]]},"position":[0.3,0,0.3],"velocity":0.02}',
    '{"type":"subscribe","rate_hz":1e-300}', '{"type":"subscribe","rate_hz":-1}', '{"type":"estop","x":"\\u0000"}',
    '[' .repeat(100), '{"type":"heartbeat"}'.repeat(3), 'null', '"estop"', '{"type":"increment","seq":1,"position":[1e308,1e308,1e308],"velocity":0.02}',
  ];
  for (const text of cases) c.ws.send(text);
  await sleep(500);
  assert.equal(c.ws.readyState, WebSocket.OPEN);
  const errors = c.messages.filter((m) => m.type === 'error');
  assert.ok(errors.length >= 7, `errors: ${JSON.stringify(errors)}`);
  for (const e of errors) expectSchema('stream_error', e);
  assert.ok(!errors.some((e) => typeof e.seq === 'string' || typeof e.seq === 'object'), 'a seq that is not an integer is not echoed');
  const sub = c.messages.find((m) => m.type === 'subscribed');
  assert.equal(sub.rate_hz, 1, 'a rate of 1e-300 Hz is clamped to the floor, not taken as the full rate');
  c.close();
  // The estop among them was real: leave it.
  assert.equal((await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} })).status, 200);
  await alive();
});

test('a motion at 1 µm/s, or any number beyond what the robot can do, is refused at once with the bound named', async () => {
  const P = [[0.227, 0.034, 0.36], [0.318, 0.067, 0.255]];
  const cases = [
    [{ mode: 'high', waypoints: P, velocity: 1e-6 }, 400, /velocity.*between 0\.001 and 0\.5/],
    [{ mode: 'low', waypoints: P, velocity: 1e-6, increment: 0.01 }, 400, /velocity.*between/],
    [{ mode: 'low', waypoints: P, velocity: 0.02, increment: 1e-9 }, 400, /increment.*between 0\.0005/],
    [{ mode: 'high', waypoints: P, velocity: 0.03, allowance: 1e-300 }, 400, /allowance.*between/],
    [{ mode: 'high', waypoints: P, velocity: 0.03, joint_acceleration_limit: [1e-300, 1, 1] }, 400, /joint_acceleration_limit\[0\].*at least/],
    [{ mode: 'high', waypoints: Array.from({ length: 1001 }, (_, i) => [0.3, 0, 0.3 + (i % 2) * 0.01]), velocity: 0.03 }, 400, /2 to 1000/],
    [{ mode: 'high', waypoints: Array.from({ length: 1000 }, (_, i) => [0.3, 0, 0.25 + (i % 2) * 0.1]), velocity: 0.5 }, 400, /at most 50 m/],
    [{ mode: 'high', waypoints: Array.from({ length: 300 }, (_, i) => [0.3, 0, 0.25 + (i % 2) * 0.1]), velocity: 0.01 }, 422, /at most 600 s/],
  ];
  const before = memoryOf(s.proc.pid);
  for (const [body, status, message] of cases) {
    for (const route of ['/api/v1/plans', '/api/v1/motions']) {
      const t0 = Date.now();
      const r = await api(s, 'POST', route, { token: TOKENS.operator, body });
      assert.equal(r.status, status, `${route} ${JSON.stringify(body).slice(0, 80)}: ${r.body}`);
      assert.match(r.json.error.message, message);
      assert.ok(Date.now() - t0 < 1000, 'refused before any planning');
    }
  }
  const after = memoryOf(s.proc.pid);
  console.log(`bounds: memory peak ${(before.peak / 2 ** 20).toFixed(0)} -> ${(after.peak / 2 ** 20).toFixed(0)} MiB`);
  assert.ok(after.peak - before.peak < 64 * 2 ** 20, 'the refusals allocated nothing to speak of');
  assert.equal((await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.motion_id, null);
  await alive();
});

// Random bytes of the shapes a parser meets: request lines, headers, bodies, frames.
function* battery(seed) {
  let x = seed;
  const rnd = (n) => { x = (x * 1103515245 + 12345) % 2147483648; return x % n; };
  const bytes = (n) => Buffer.from(Array.from({ length: n }, () => rnd(256)));
  const routes = ['/api/v1/login', '/api/v1/plans', '/api/v1/motions', '/api/v1/increments', '/api/v1/lock', '/api/v1/stop', '/api/v1/estop', '/api/v1/reset', '/metrics', '/', '/api/v1/motions/m-000001/record.csv'];
  const methods = ['GET', 'POST', 'DELETE', 'PUT', 'HEAD', 'OPTIONS', 'PATCH'];
  const values = ['1e308', '-0', '1e-320', '123456789012345678901234567890', 'true', 'null', '"x"', '[]', '{}', '[[[[[[1]]]]]]', '"\\ud800"', 'NaN'];
  const fields = ['mode', 'waypoints', 'velocity', 'allowance', 'increment', 'policy', 'joint_acceleration_limit', 'seq', 'position', 'token', 'lease_s'];
  for (let i = 0; i < 300; i++) {
    const kind = rnd(5);
    if (kind === 0) { yield bytes(1 + rnd(400)); continue; }
    const body = kind === 1 ? bytes(rnd(2000))
      : Buffer.from(`{${Array.from({ length: 1 + rnd(5) }, () => `"${fields[rnd(fields.length)]}":${values[rnd(values.length)]}`).join(',')}}`);
    const headers = [rnd(2) ? auth : `Authorization: Bearer ${bytes(8).toString('latin1')}`];
    if (rnd(3) === 0) headers.push(cat('X-', bytes(1 + rnd(20)), ': ', bytes(rnd(200))));
    if (rnd(4) === 0) headers.push(`Cookie: telerobot_session=${bytes(40).toString('hex')}`);
    if (rnd(4) === 0) headers.push(cat('Origin: ', bytes(10)));
    yield request(`${methods[rnd(methods.length)]} ${routes[rnd(routes.length)]}${rnd(5) === 0 ? '?' + bytes(5).toString('latin1') : ''} HTTP/1.1`, headers, body);
  }
}

test('after a battery of random requests and frames the server answers, a motion runs to its end, memory stays under 1 GiB', async () => {
  let answered = 0;
  let closed = 0;
  const queue = [...battery(7)];
  // Four at a time, as several hostile clients would.
  await Promise.all([0, 1, 2, 3].map(async (w) => {
    for (let i = w; i < queue.length; i += 4) {
      const r = parseRawResponse(await rawTls(s, queue[i], { timeoutMs: 1000 }));
      if (r.status) answered++; else closed++;
    }
  }));
  // Random frames on authenticated streams, text and binary, then raw garbage under TLS.
  for (let i = 0; i < 20; i++) {
    const c = openStream(s, { token: i % 2 ? TOKENS.observer : TOKENS.bob });
    await c.opened;
    const junk = Buffer.from(Array.from({ length: 1 + ((i * 37) % 300) }, (_, k) => (k * 91 + i) % 256));
    c.ws.send(junk, { binary: i % 3 === 0 });
    c.ws.send(JSON.stringify({ type: 'increment', seq: i, position: [0.3, 0.0, 0.3 + i * 1e-4], velocity: 0.02 }));
    await sleep(50);
    c.ws.terminate();
  }
  for (let i = 0; i < 20; i++) {
    const sock = net.connect(s.port, '127.0.0.1');
    await once(sock, 'connect');
    sock.write(Buffer.from(Array.from({ length: 200 }, (_, k) => (k * 13 + i) % 256)));
    await sleep(10);
    sock.destroy();
  }
  await alive();
  console.log(`battery: ${answered} answered, ${closed} closed without an answer`);
  assert.ok(answered > 200, 'most requests get an answer');

  // The battery may have released the lock or raised an estop (it holds the operator token).
  await sleep(2000);  // the command budget refills
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 600 } })).status, 200);
  const r = await api(s, 'POST', '/api/v1/reset', { token: TOKENS.operator, body: {} });
  assert.equal(r.status, 200);
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator,
    body: { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.25, 0.04, 0.33], [0.227, 0.034, 0.36]], velocity: 0.05 } });
  assert.equal(m.status, 201, m.body);
  let info;
  for (let i = 0; i < 300; i++) {
    info = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).json;
    if (info.status !== 'queued' && info.status !== 'running') break;
    await sleep(50);
  }
  assert.equal(info.status, 'done', JSON.stringify(info));
  const mem = memoryOf(s.proc.pid);
  console.log(`memory after the battery and a motion: peak ${(mem.peak / 2 ** 20).toFixed(0)} MiB, now ${(mem.rss / 2 ** 20).toFixed(0)} MiB`);
  assert.ok(mem.peak < 2 ** 30);
});

test('a short token stops the server at start with a message that says why', async () => {
  const p = spawn(TELEROBOTD, ['--config', `${SOURCE_DIR}/config/telerobot.json`, '--port', '0', '--data-dir', `${s.dir}/short`], {
    env: { ...process.env, TELEROBOT_OPERATOR_TOKEN: 'short' }, stdio: ['ignore', 'pipe', 'pipe'],
  });
  let err = '';
  p.stderr.on('data', (d) => { err += d; });
  const [code] = await once(p, 'exit');
  assert.equal(code, 1);
  assert.match(err, /TELEROBOT_OPERATOR_TOKEN is shorter than 16 characters/);
});

test('SIGTERM while heavy plans are being computed ends the process promptly with exit 0', async () => {
  const plans = [1, 2, 3].map((k) => api(s, 'POST', '/api/v1/plans', { token: TOKENS.operator, body: heavyRequest(1000, k) }).catch(() => null));
  await sleep(300);
  const t0 = Date.now();
  const code = await s.stop({ keep: true });
  const took = Date.now() - t0;
  await Promise.all(plans);
  console.log(`SIGTERM during three heavy plans: exit ${code} after ${took} ms`);
  assert.equal(code, 0);
  assert.ok(took < 5000);
});
