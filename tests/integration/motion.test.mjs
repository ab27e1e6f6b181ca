// A short high-level motion end to end through telerobotctl, its record, the paper's low-level
// increments, and telerobotctl's other commands and errors.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFile } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { promisify } from 'node:util';
import { startServer, api, TOKENS, TELEROBOTCTL, PAPER_PATH, sleep } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

const exec = promisify(execFile);
let s;
let ctl;
before(async () => {
  s = await startServer();
  ctl = (args, token = TOKENS.operator) => exec(TELEROBOTCTL, ['-q', ...args], {
    env: { ...process.env, TELEROBOT_URL: s.url, TELEROBOT_TOKEN: token, TELEROBOT_CA: s.caPath }, maxBuffer: 64 * 1024 * 1024,
  });
});
after(async () => { assert.equal(await s.stop(), 0); });

function writeJson(name, value) {
  const f = path.join(s.dir, name);
  fs.writeFileSync(f, JSON.stringify(value));
  return f;
}

test('telerobotctl run: a short high-level motion end to end, summary within bounds, record complete', async () => {
  const file = writeJson('high.json', { mode: 'high', waypoints: PAPER_PATH.slice(0, 3), velocity: 0.05, allowance: 0.002 });
  const dry = JSON.parse((await ctl(['run', file, '--dry-run'])).stdout);
  assert.ok(dry.planned_duration_s > 0 && dry.path_length_m > 0.2);
  const { stdout } = await ctl(['run', file]);
  const summary = JSON.parse(stdout);
  expectSchema('summary', summary);
  console.log(`high-level: ${JSON.stringify(summary)}`);
  assert.equal(summary.status, 'done');
  assert.ok(Math.abs(summary.path_length_m - dry.path_length_m) < 1e-9);
  assert.ok(summary.completion_time_s >= summary.planned_duration_s - 0.01 && summary.completion_time_s < summary.planned_duration_s + 0.5);
  assert.ok(summary.max_tracking_error_m < 0.005, 'tracking error within the motion core bound (5 mm)');
  assert.ok(summary.max_contour_error_m < 0.002, 'contour error within 2 mm');
  assert.ok(summary.max_corner_deviation_m <= 0.002 + 1e-6, 'corners within the allowance');
  assert.ok(summary.peak_speed_m_s <= 0.05 * 1.1);
  assert.ok(summary.peak_joint_velocity_ratio <= 1.0 && summary.peak_joint_acceleration_ratio <= 1.0 + 1e-6);

  const csv = (await ctl(['record', summary.id])).stdout.trim().split('\n');
  const header = csv[0].split(',');
  for (const col of ['cycle', 't', 'q_ref_1', 'q_ref_3', 'q_1', 'q_3', 'x_ref', 'y_ref', 'z_ref', 'x', 'y', 'z']) assert.ok(header.includes(col), col);
  const cycles = csv.slice(1).map((l) => Number(l.split(',')[0]));
  let gaps = 0;
  for (let i = 1; i < cycles.length; i++) if (cycles[i] !== cycles[i - 1] + 1) gaps++;
  console.log(`record: ${cycles.length} rows, cycles ${cycles[0]}..${cycles.at(-1)}, gaps ${gaps}`);
  assert.equal(gaps, 0);
  assert.ok(cycles.length >= summary.samples, `${cycles.length} rows for ${summary.samples} samples`);
  const one = await api(s, 'GET', `/api/v1/motions/${summary.id}`, { token: TOKENS.observer });
  expectSchema('motion_info', one.json);
  assert.equal(one.json.status, 'done');
  const listed = await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer });
  assert.ok(listed.json.motions.some((m) => m.id === summary.id));
});

const dist = (a, b) => Math.hypot(...a.map((v, i) => v - b[i]));
const legsLength = (w) => w.slice(1).reduce((acc, p, i) => acc + dist(w[i], p), 0);

// A live session's summary (the controller's own, measured on the arm): every increment the
// session took is counted (the approach's too), its length is the sum of the increments', and
// `stops` counts the reference's rests inside the session.
function checkLiveSummary(out, approachM, legsM) {
  assert.ok(out.summary, 'telerobotctl prints the session\'s summary');
  expectSchema('summary', out.summary);
  assert.equal(out.summary.mode, 'low');
  assert.equal(out.summary.status, 'done');
  assert.deepEqual(out.summary.increments, [out.sent]);
  assert.ok(Math.abs(out.summary.path_length_m - (approachM + legsM)) < 1e-4,
    `path length ${out.summary.path_length_m} m, increments add up to ${approachM + legsM} m`);
  assert.ok(Number.isInteger(out.summary.stops) && out.summary.stops >= 0);
  assert.ok(out.summary.max_tracking_error_m < 0.005);
}

test('the paper\'s low-level path gives 14, 17 and 15 increments, planned and streamed live', async () => {
  const file = writeJson('low.json', { mode: 'low', waypoints: PAPER_PATH, increment: 0.01, velocity: 0.05, policy: 'blend' });
  const plan = JSON.parse((await ctl(['run', file, '--dry-run'])).stdout);
  assert.deepEqual(plan.increments, [14, 17, 15]);
  const here = JSON.parse((await ctl(['state'])).stdout).x;
  const { stdout } = await ctl(['increments', file, '--increment', '0.01', '--velocity', '0.05', '--policy', 'blend']);
  const out = JSON.parse(stdout);
  console.log(`increments (blend, 0.05 m/s): ${JSON.stringify({ ...out, summary: undefined })}; summary ${JSON.stringify(out.summary)}`);
  assert.deepEqual(out.increments, [14, 17, 15]);
  assert.ok(out.completion_time_s > 0.47 / 0.05 * 0.9);
  const approach = dist(here, PAPER_PATH[0]);
  checkLiveSummary(out, approach > 1e-4 ? approach : 0, legsLength(PAPER_PATH));
  // Blend keeps the arm moving between increments: it rests at most at the path's corners
  // (three, with the approach's), briefly.
  assert.ok(out.summary.stops <= 3, `blend stops ${out.summary.stops} times`);
  assert.ok(out.summary.wait_time_s < 0.5);
  await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: {} });
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
});

test('move_and_wait waits for each increment to finish before sending the next', async () => {
  const line = [PAPER_PATH[0], [0.247, 0.034, 0.36]];
  const file = writeJson('mw.json', { mode: 'low', waypoints: line, increment: 0.01, velocity: 0.05 });
  await ctl(['increments', file, '--policy', 'blend', '--velocity', '0.05']);  // to the start
  const here = JSON.parse((await ctl(['state'])).stdout).x;
  const t0 = Date.now();
  const { stdout } = await ctl(['increments', file, '--policy', 'move_and_wait', '--velocity', '0.05']);
  const out = JSON.parse(stdout);
  console.log(`increments (move_and_wait): sent ${out.sent}, summary ${JSON.stringify(out.summary)}`);
  assert.deepEqual(out.increments, [2]);
  assert.ok(Date.now() - t0 > 400);
  const approach = dist(here, line[0]);
  checkLiveSummary(out, approach > 1e-4 ? approach : 0, legsLength(line));
  // The arm rests after every increment but the last (the session ends there).
  assert.equal(out.summary.stops, out.sent - 1);
  assert.ok(out.summary.wait_time_s > 0);
});

test('a low-level request is verified whole before the first increment is sent: a refused one sends nothing', async () => {
  const before = JSON.parse((await ctl(['state'])).stdout);
  // The second waypoint is out of reach: refused by the planner, not met halfway.
  const file = writeJson('far.json', { mode: 'low', waypoints: [PAPER_PATH[0], [0.9, 0.0, 0.3]], increment: 0.01, velocity: 0.05 });
  await assert.rejects(ctl(['increments', file, '--policy', 'blend']),
    (e) => e.code === 1 && /waypoint 2/.test(e.stderr) && /reach/.test(e.stderr));
  const after = JSON.parse((await ctl(['state'])).stdout);
  assert.equal(after.increments?.last_seq ?? 0, before.increments?.last_seq ?? 0, 'no increment was sent');
  assert.ok(dist(after.x, before.x) < 1e-4, 'the arm did not move');
});

test('telerobotctl state, lock, unlock, stop, estop, reset; errors are the server\'s message and exit 1', async () => {
  const st = JSON.parse((await ctl(['state'])).stdout);
  expectSchema('state', st);
  const lk = JSON.parse((await ctl(['lock', '--lease', '20'])).stdout);
  assert.equal(lk.holder, 'operator');
  await assert.rejects(ctl(['lock'], TOKENS.alice), (e) => e.code === 1 && /held by operator/.test(e.stderr));
  await assert.rejects(ctl(['stop'], TOKENS.observer), (e) => e.code === 1 && /operator role/.test(e.stderr));
  await assert.rejects(ctl(['state'], 'wrong-token-xxxxxxxx'), (e) => e.code === 1 && /not valid/.test(e.stderr));
  assert.equal(JSON.parse((await ctl(['stop'])).stdout).lock.holder, 'operator');
  assert.equal(JSON.parse((await ctl(['estop'], TOKENS.alice)).stdout).controller, 'estop');
  assert.notEqual(JSON.parse((await ctl(['reset'])).stdout).controller, 'estop');
  assert.equal(JSON.parse((await ctl(['unlock'])).stdout).holder, null);
  await assert.rejects(ctl(['record', 'm-999999']), (e) => e.code === 1 && /no motion/.test(e.stderr));
  const { stdout } = await ctl(['watch', '--rate', '20', '--duration', '0.5']);
  assert.ok(stdout.split('\n').filter((l) => l.startsWith('cycle=')).length >= 5);
});
