// What an operator sees of a motion (issue 11, items 1-3): a motion runs from wherever the arm
// is, also exactly at its first waypoint; the approach moves at no more than the assigned
// speed, is in the plan's preview and is reported apart; progress comes from the loop, is
// monotonic, reaches 1 only at the end and reaches observers too.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, api, openStream, TOKENS, SOURCE_DIR, sleep } from './lib/server.mjs';

let s;
before(async () => {
  s = await startServer();
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 600 } })).status, 200);
});
after(async () => { assert.equal(await s.stop(), 0); });

const experiment = (name) => JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'config/experiments', name), 'utf8'));

async function runToEnd(body, timeoutS = 90) {
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body });
  assert.equal(m.status, 201, m.body);
  let info;
  for (let i = 0; i < timeoutS * 10; i++) {
    info = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).json;
    if (!['queued', 'running'].includes(info.status)) return info;
    await sleep(100);
  }
  throw new Error(`motion ${m.json.id} still ${info.status} (progress ${info.progress}) after ${timeoutS} s`);
}

// Peak speed of a record's reference over a centred 20-cycle window, in the rows of `phase`.
function peakRefSpeed(csv, phase) {
  const rows = csv.trim().split('\n').slice(1).map((r) => r.split(',').map(Number)).filter((r) => r[2] === phase);
  let peak = 0;
  for (let k = 10; k + 10 < rows.length; k++) {
    const a = rows[k - 10]; const b = rows[k + 10];
    peak = Math.max(peak, Math.hypot(b[9] - a[9], b[10] - a[10], b[11] - a[11]) / 0.02);
  }
  return { peak, cycles: rows.length };
}

test('the approach from home moves at no more than the assigned speed, is planned and previewed, and reported apart', async () => {
  const high = experiment('paper-high.json');
  const plan = await api(s, 'POST', '/api/v1/plans', { token: TOKENS.operator, body: high });
  assert.equal(plan.status, 200);
  assert.ok(plan.json.approach_duration_s > 0.5);
  assert.ok(plan.json.approach_peak_speed_m_s <= high.velocity * 1.001, `planned approach ${plan.json.approach_peak_speed_m_s} m/s`);
  const ap = plan.json.preview.approach;
  assert.ok(ap && ap.t.length > 10 && ap.t[0] < 0 && ap.t.at(-1) <= 0, 'the preview has the approach before t = 0');
  const info = await runToEnd(high);
  assert.equal(info.status, 'done');
  const csv = (await api(s, 'GET', `/api/v1/motions/${info.id}/record.csv`, { token: TOKENS.observer })).body;
  const approach = peakRefSpeed(csv, 0);  // record phases: 0 approach, 1 motion, 2 settle
  const motion = peakRefSpeed(csv, 1);
  console.log(`approach from home at ${high.velocity} m/s: ${approach.cycles} cycles, reference peak ${approach.peak.toFixed(4)} m/s (summary: ${info.summary.approach_duration_s} s, measured peak ${info.summary.approach_peak_speed_m_s.toFixed(4)} m/s); motion reference peak ${motion.peak.toFixed(4)} m/s, summary peak ${info.summary.peak_speed_m_s.toFixed(4)} m/s`);
  assert.ok(approach.cycles > 500, 'the record has the approach');
  assert.ok(approach.peak <= high.velocity * 1.01, `the approach's reference peaks at ${approach.peak} m/s`);
  assert.ok(info.summary.approach_peak_speed_m_s <= high.velocity * 1.03);
  assert.ok(Math.abs(info.summary.approach_duration_s - approach.cycles / 1000) < 0.05);
  assert.ok(motion.peak <= high.velocity * 1.01);
});

test('a low-level motion that starts exactly where the arm stands runs to its end, in both policies', async () => {
  // The paper's high-level run ended at its first waypoint, which is the low-level path's first.
  for (const policy of ['move_and_wait', 'blend']) {
    const low = { ...experiment('paper-low.json'), velocity: 0.05, policy };
    const here = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.x;
    const d = Math.hypot(...here.map((v, i) => v - low.waypoints[0][i]));
    const info = await runToEnd(low);
    console.log(`low ${policy} from ${(d * 1e6).toFixed(2)} µm of its first waypoint: ${info.status}, ${info.summary.completion_time_s} s, increments ${info.summary.increments}`);
    assert.ok(d < 1e-5, `the arm stood at the first waypoint (${d} m)`);
    assert.equal(info.status, 'done', info.message);
    assert.deepEqual(info.summary.increments, [14, 17, 15]);
    assert.equal(info.summary.approach_duration_s, 0);
  }
});

test('progress comes from the loop: monotonic, below 1 until the motion is done, and every observer gets it', async () => {
  const watcher = openStream(s, { token: TOKENS.observer });
  await watcher.opened;
  const body = { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.3, 0.05, 0.3], [0.26, -0.02, 0.33]], velocity: 0.05 };
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body });
  assert.equal(m.status, 201);
  const done = await watcher.waitFor((x) => x.type === 'event' && x.event === 'motion_done' && x.motion_id === m.json.id, 60000);
  const progress = watcher.messages.filter((x) => x.type === 'event' && x.event === 'progress' && x.motion_id === m.json.id).map((x) => x.progress);
  const doneAt = watcher.messages.indexOf(done);
  const before = watcher.messages.slice(0, doneAt).filter((x) => x.event === 'progress').length;
  console.log(`progress events: ${progress.length}, first ${progress[0]}, last ${progress.at(-1)}`);
  assert.ok(progress.length > 20, 'about ten a second');
  assert.deepEqual(progress, [...progress].sort((a, b) => a - b), 'monotonic');
  assert.ok(progress.every((p) => p < 1), 'below 1 until done');
  assert.ok(progress.at(-1) > 0.95);
  assert.equal(before, progress.length, 'none after motion_done');
  const info = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).json;
  assert.equal(info.progress, 1);
  assert.ok(info.summary.distance_m > 0.1);
  watcher.close();
});

test('a stopped motion reports the distance it moved, and its path while it ran', async () => {
  const body = { mode: 'high', waypoints: [[0.26, -0.02, 0.33], [0.32, 0.06, 0.26]], velocity: 0.02 };
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator, body });
  assert.equal(m.status, 201);
  await sleep(1200);
  const running = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).json;
  assert.ok(running.path.length > 10 && running.path.length <= 256, 'the running motion has its path');
  assert.ok(running.progress > 0 && running.progress < 1);
  assert.equal((await api(s, 'POST', '/api/v1/stop', { token: TOKENS.operator, body: {} })).status, 200);
  let info;
  for (let i = 0; i < 100; i++) {
    info = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).json;
    if (info.status !== 'running' && info.status !== 'queued') break;
    await sleep(50);
  }
  console.log(`stopped after ${info.summary.completion_time_s} s: moved ${info.summary.distance_m.toFixed(4)} m of ${info.path_length_m.toFixed(4)} m planned`);
  assert.equal(info.status, 'stopped');
  assert.ok(info.summary.distance_m < info.path_length_m * 0.8 && info.summary.distance_m > 0.005);
  assert.equal(info.path, undefined, 'the path is for running motions only');
});

test('safety zones: GET /robot lists them; a path or an increment that crosses one is refused with 422 naming it, and nothing moves', async () => {
  // A robot with a keep-out box right beside its home pose.
  const robotFile = path.join(s.dir, 'robot-zoned.json');
  const robotJson = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'config/robot.json'), 'utf8'));
  robotJson.safety = { workspace: { min: [-0.55, -0.55, 0.2], max: [0.55, 0.55, 0.8] },
    keep_out: [{ name: 'fixture', min: [0.37, -0.02, 0.32], max: [0.41, 0.02, 0.36] }], margin_m: 0.005 };
  fs.writeFileSync(robotFile, JSON.stringify(robotJson));
  const z = await startServer({ config: { paths: { robot_config: robotFile } } });
  try {
    assert.equal((await api(z, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: {} })).status, 200);
    const robot = (await api(z, 'GET', '/api/v1/robot', { token: TOKENS.observer })).json;
    assert.deepEqual(robot.safety.keep_out.map((b) => b.name), ['fixture']);
    assert.deepEqual(robot.safety.workspace.min, [-0.55, -0.55, 0.2]);
    const before = (await api(z, 'GET', '/api/v1/state', { token: TOKENS.observer })).json;
    const plan = await api(z, 'POST', '/api/v1/plans', { token: TOKENS.operator,
      body: { mode: 'high', waypoints: [[0.3, 0.0, 0.3], [0.39, 0.0, 0.34]], velocity: 0.05 } });
    assert.equal(plan.status, 422, plan.body);
    assert.equal(plan.json.error.code, 'safety_zone');
    assert.match(plan.json.error.message, /waypoint 2 .* is inside keep-out zone 'fixture'/);
    const leg = await api(z, 'POST', '/api/v1/motions', { token: TOKENS.operator,
      body: { mode: 'high', waypoints: [[0.35, 0.0, 0.34], [0.43, 0.0, 0.34]], velocity: 0.05 } });
    assert.equal(leg.status, 422, leg.body);
    assert.match(leg.json.error.message, /leg 1 \(waypoint 1 to 2\) passes .* keep-out zone 'fixture'/);
    const below = await api(z, 'POST', '/api/v1/plans', { token: TOKENS.operator,
      body: { mode: 'low', waypoints: [[0.3, 0.0, 0.3], [0.3, 0.0, 0.15]], velocity: 0.05 } });
    assert.equal(below.status, 422, below.body);
    assert.match(below.json.error.message, /waypoint 2 .* outside the workspace \(z below 0.200 m\)/);
    const inc = await api(z, 'POST', '/api/v1/increments', { token: TOKENS.operator,
      body: { seq: (before.increments?.last_seq ?? 0) + 1, position: [0.39, 0.0, 0.34], velocity: 0.02 } });
    assert.equal(inc.status, 422, inc.body);
    assert.equal(inc.json.error.code, 'safety_zone');
    await sleep(200);
    const after = (await api(z, 'GET', '/api/v1/state', { token: TOKENS.observer })).json;
    assert.ok(Math.hypot(...after.x.map((v, i) => v - before.x[i])) < 1e-4, 'nothing moved');
    assert.equal(after.motion_id ?? null, null, 'no motion opened');
  } finally { assert.equal(await z.stop(), 0); }
});
