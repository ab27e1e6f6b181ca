// Under load (issue 8): with two busy processes competing for this machine's cores, a planned
// motion and a live session still run to their end, and their records' reference never
// accelerates a joint beyond its limit: no step when the non-real-time side is late. The
// reference acceleration is the second difference of the recorded q_ref over consecutive
// cycles. telerobotd runs with the production real-time setting (SCHED_FIFO) when the tests
// run as root, as on the shipped config; otherwise at normal priority, which can end a motion
// in a controlled stop (late samples), and then only the acceleration bound is asserted.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { startServer, api, TOKENS, PAPER_PATH, sleep } from './lib/server.mjs';

const op = TOKENS.operator;
const realtime = process.getuid?.() === 0;

function busyProcesses(n) {
  const procs = [];
  for (let i = 0; i < n; i++) procs.push(spawn(process.execPath, ['-e', 'for(;;){}'], { stdio: 'ignore' }));
  return { stop: () => { for (const p of procs) p.kill('SIGKILL'); } };
}

async function waitEnded(s, id, timeoutMs = 60000) {
  const t0 = Date.now();
  for (;;) {
    const r = await api(s, 'GET', `/api/v1/motions/${id}`, { token: op });
    if (r.json && !['queued', 'running'].includes(r.json.status)) return r.json;
    if (Date.now() - t0 > timeoutMs) throw new Error(`motion ${id} did not end: ${r.body}`);
    await sleep(100);
  }
}

// Peak |second difference of q_ref| / dt² per joint over consecutive cycles, the cycles
// with a gap (none expected), and the rows.
function referenceAcceleration(csv, period) {
  const lines = csv.trim().split('\n');
  const header = lines[0].split(',');
  const ic = header.indexOf('cycle');
  const iq = ['q_ref_1', 'q_ref_2', 'q_ref_3'].map((c) => header.indexOf(c));
  const rows = lines.slice(1).map((l) => l.split(',').map(Number));
  const peak = [0, 0, 0];
  let gaps = 0;
  for (let k = 1; k + 1 < rows.length; k++) {
    const [a, b, c] = [rows[k - 1], rows[k], rows[k + 1]];
    if (b[ic] !== a[ic] + 1 || c[ic] !== b[ic] + 1) { gaps++; continue; }
    for (let j = 0; j < 3; j++) {
      const qdd = (c[iq[j]] - 2 * b[iq[j]] + a[iq[j]]) / (period * period);
      peak[j] = Math.max(peak[j], Math.abs(qdd));
    }
  }
  return { peak, gaps, rows: rows.length };
}

function checkRecord(name, csv, robot) {
  const { peak, gaps, rows } = referenceAcceleration(csv, robot.control_period_s);
  const limits = robot.joints.map((j) => j.max_acceleration);
  console.log(`${name}: ${rows} cycles, peak reference acceleration ${peak.map((p, j) => `${p.toFixed(3)}/${limits[j]}`).join(', ')} rad/s², gaps ${gaps}`);
  assert.ok(rows > 1000, `${name}: a record of the motion (${rows} rows)`);
  assert.equal(gaps, 0, `${name}: one row per cycle`);
  // The record's 1e-9 rad rounding gives 2e-3 rad/s² of second difference at 1 kHz.
  for (let j = 0; j < 3; j++) assert.ok(peak[j] <= limits[j] * 1.001 + 0.01, `${name}: joint ${j + 1} reference acceleration ${peak[j]} > limit ${limits[j]}`);
}

function checkEnd(name, info) {
  console.log(`${name}: ${info.status} ${info.message ?? ''} (${info.summary?.completion_time_s} s)`);
  if (realtime) assert.equal(info.status, 'done', `${name}: ${info.message}`);
  else assert.ok(info.status === 'done' || /late/.test(info.message ?? ''), `${name}: ${info.status} ${info.message}`);
}

test('two busy processes: a planned motion and a live session keep their reference within the joint acceleration limits', async () => {
  const s = await startServer({ config: realtime ? { realtime: { priority: 80 } } : {} });
  const load = busyProcesses(2);
  try {
    const robot = (await api(s, 'GET', '/api/v1/robot', { token: op })).json;
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    await sleep(500);  // the busy processes are running

    // A planned motion: the paper's path, high level.
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: PAPER_PATH, velocity: 0.1 } });
    assert.equal(m.status, 201, m.body);
    const planned = await waitEnded(s, m.json.id);
    checkEnd('planned motion', planned);
    checkRecord('planned motion', (await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: op })).body, robot);

    // A live session: 5 mm increments along two legs, sent faster than the arm moves them.
    const from = (await api(s, 'GET', '/api/v1/state', { token: op })).json.x;
    const legs = [[0.06, 0, 0], [0, 0.06, -0.03]];
    let p = [...from];
    let seq = 0;
    let id = null;
    for (const d of legs) {
      const n = Math.ceil(Math.hypot(...d) / 0.005);
      for (let k = 0; k < n; k++) {
        p = p.map((v, i) => v + d[i] / n);
        const r = await api(s, 'POST', '/api/v1/increments', { token: op, body: { seq: ++seq, position: p, velocity: 0.05 } });
        assert.equal(r.status, 202, r.body);
        if (!id) id = (await api(s, 'GET', '/api/v1/state', { token: op })).json.motion_id;
        await sleep(40);
      }
    }
    assert.ok(id, 'the live session is a motion');
    const live = await waitEnded(s, id);
    checkEnd('live session', live);
    checkRecord('live session', (await api(s, 'GET', `/api/v1/motions/${id}/record.csv`, { token: op })).body, robot);
    const metrics = (await api(s, 'GET', '/metrics', { token: op })).body;
    console.log(metrics.split('\n').filter((l) => /^telerobot_control_(deadline_misses|late_sample_stops|underruns|realtime_scheduling)/.test(l)).join('; '));
  } finally {
    load.stop();
    await s.stop();
  }
});
