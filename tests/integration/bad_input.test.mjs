// Bad input for every route with a body: each refusal has its status and code, and the
// robot's state, the motions and the lock are unchanged afterwards.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, TOKENS, PAPER_PATH } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

let s;
before(async () => {
  s = await startServer();
  const l = await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 300 } });
  assert.equal(l.status, 200);
});
after(async () => { assert.equal(await s.stop(), 0); });

const deep = (n) => '['.repeat(n) + ']'.repeat(n);
const big = JSON.stringify({ mode: 'high', waypoints: PAPER_PATH, velocity: 0.03, pad: 'x'.repeat(70 * 1024) });
const HIGH = { mode: 'high', waypoints: PAPER_PATH, velocity: 0.03, allowance: 0.002 };

// [label, raw body, expected status, expected code (or regex)]
const COMMON = [
  ['malformed JSON', '{"mode": "high", ', 400, 'malformed_json'],
  ['NaN literal', '{"mode":"high","waypoints":[[NaN,0,0.3],[0.3,0,0.3]],"velocity":0.03}', 400, 'malformed_json'],
  ['Infinity literal', '{"mode":"high","waypoints":[[0.3,0,0.3],[0.3,0,0.3]],"velocity":Infinity}', 400, 'malformed_json'],
  ['number overflow', '{"mode":"high","waypoints":[[1e999,0,0.3],[0.3,0,0.3]],"velocity":0.03}', 400, /invalid_number|invalid_field|malformed_json/],
  ['too deep', deep(200), 400, 'too_deep'],
  ['too large', big, 413, 'body_too_large'],
  ['not an object', '[1,2,3]', 400, /invalid/],
];
const MOTION = [
  ['missing waypoints', JSON.stringify({ mode: 'high', velocity: 0.03 }), 400, /invalid|missing/],
  ['wrong type velocity', JSON.stringify({ ...HIGH, velocity: 'fast' }), 400, /invalid/],
  ['wrong type waypoints', JSON.stringify({ ...HIGH, waypoints: 'Q1 Q2' }), 400, /invalid/],
  ['short waypoint', JSON.stringify({ ...HIGH, waypoints: [[0.2, 0.0], [0.3, 0, 0.3]] }), 400, /invalid/],
  ['unknown mode', JSON.stringify({ ...HIGH, mode: 'medium' }), 400, /invalid/],
  ['negative velocity', JSON.stringify({ ...HIGH, velocity: -0.03 }), 400, /invalid/],
  ['unreachable waypoint', JSON.stringify({ ...HIGH, waypoints: [[0.227, 0.034, 0.36], [2.0, 0.0, 0.3]] }), 422, /unreachable/],
  ['impossible limits', JSON.stringify({ ...HIGH, joint_acceleration_limit: [50, 50, 50] }), 400, /invalid|limits/],
];
const ROUTES = {
  '/api/v1/plans': [...COMMON, ...MOTION],
  '/api/v1/motions': [...COMMON, ...MOTION],
  '/api/v1/increments': [...COMMON,
    ['missing seq', JSON.stringify({ position: [0.3, 0, 0.34], velocity: 0.02 }), 400, /invalid/],
    ['wrong type position', JSON.stringify({ seq: 1, position: 'here', velocity: 0.02 }), 400, /invalid/],
    ['negative seq', JSON.stringify({ seq: -1, position: [0.3, 0, 0.34], velocity: 0.02 }), 400, /invalid/],
    ['unreachable increment', JSON.stringify({ seq: 1, position: [1.5, 0, 0.3], velocity: 0.02 }), 422, /./],
  ],
  '/api/v1/lock': COMMON.filter(([l]) => l !== 'not an object').concat([
    ['wrong type lease', JSON.stringify({ lease_s: 'long' }), 400, /invalid/],
    ['negative lease', JSON.stringify({ lease_s: -3 }), 400, /invalid/],
    ['lease too long', JSON.stringify({ lease_s: 1e6 }), 400, /invalid/],
  ]),
  '/api/v1/login': [...COMMON,
    ['missing token', JSON.stringify({}), 400, /invalid/],
    ['wrong type token', JSON.stringify({ token: 42 }), 400, /invalid/],
  ],
};

async function snapshot() {
  const st = await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer });
  const ms = await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer });
  return { controller: st.json.controller, motion_id: st.json.motion_id, holder: st.json.lock.holder,
    queued: st.json.increments?.queued, motions: ms.json.motions.length };
}

for (const [route, cases] of Object.entries(ROUTES)) {
  test(`bad input to POST ${route} is refused with its status and code and changes nothing`, async () => {
    const before = await snapshot();
    const x0 = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.x;
    for (const [label, raw, status, code] of cases) {
      const r = await api(s, 'POST', route, { token: route === '/api/v1/login' ? undefined : TOKENS.operator, raw });
      assert.equal(r.status, status, `${route} ${label}: ${r.body}`);
      expectSchema('error', r.json);
      if (code instanceof RegExp) assert.match(r.json.error.code, code, `${route} ${label}`);
      else assert.equal(r.json.error.code, code, `${route} ${label}`);
      assert.ok(r.json.error.message.length > 10, 'a sentence a person understands');
    }
    assert.deepEqual(await snapshot(), before);
    const x1 = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.x;
    assert.ok(Math.hypot(...x0.map((v, i) => v - x1[i])) < 1e-5, 'the arm did not move');
  });
}

test('too large a header is refused as JSON', async () => {
  const r = await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer, headers: { 'x-junk': 'y'.repeat(16 * 1024) } });
  assert.equal(r.status, 431);
  expectSchema('error', r.json);
});
