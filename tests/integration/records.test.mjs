// Records across restarts and a full disk: a finished motion is listed with its summary and a complete record
// after telerobotd restarts on the same data directory, and SIGTERM during a motion brings the
// arm to rest, finishes the record (status `stopped`) and exits 0.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, api, openStream, TOKENS, PAPER_PATH, sleep, waitIdle } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';

const op = TOKENS.operator;

async function waitMotion(s, id, done, timeoutMs = 30000) {
  const t0 = Date.now();
  for (;;) {
    const r = await api(s, 'GET', `/api/v1/motions/${id}`, { token: op, timeoutMs: 10000 });
    if (done(r.json)) return r.json;
    if (Date.now() - t0 > timeoutMs) throw new Error(`motion ${id}: ${JSON.stringify(r.json)}`);
    await sleep(100);
  }
}

// The record's figures: rows, first and last cycle, gaps between consecutive cycles, and the
// speeds of the reference and of the measured point over the last cycle (m/s).
function recordFigures(csv) {
  assert.ok(csv.endsWith('\n'), 'the last row is complete');
  const lines = csv.trim().split('\n');
  const header = lines[0].split(',');
  for (const col of ['cycle', 't', 'q_ref_1', 'q_1', 'x_ref', 'y_ref', 'z_ref', 'x', 'y', 'z']) assert.ok(header.includes(col), col);
  const ix = ['x', 'y', 'z'].map((c) => header.indexOf(c));
  const ir = ['x_ref', 'y_ref', 'z_ref'].map((c) => header.indexOf(c));
  const rows = lines.slice(1).map((l) => l.split(',').map(Number));
  for (const r of rows) assert.equal(r.length, header.length, 'every row has every column');
  let gaps = 0;
  for (let i = 1; i < rows.length; i++) if (rows[i][0] !== rows[i - 1][0] + 1) gaps++;
  const a = rows.at(-2); const b = rows.at(-1);
  const dt = b[header.indexOf('t')] - a[header.indexOf('t')];
  const endSpeed = Math.hypot(...ix.map((k) => a[k] - b[k])) / dt;
  const endRefSpeed = Math.hypot(...ir.map((k) => a[k] - b[k])) / dt;
  return { rows: rows.length, first: rows[0][0], last: b[0], gaps, endSpeed, endRefSpeed };
}

test('a finished motion survives a restart: listed with its summary, record complete', async () => {
  const s1 = await startServer();
  let dir = s1.dir;
  try {
    assert.equal((await api(s1, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const m = await api(s1, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: PAPER_PATH.slice(0, 2), velocity: 0.08 } });
    assert.equal(m.status, 201, m.body);
    const before = await waitMotion(s1, m.json.id, (j) => j.status !== 'queued' && j.status !== 'running');
    assert.equal(before.status, 'done');
    const csv1 = (await api(s1, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: op })).body;
    const t0 = Date.now();
    assert.equal(await s1.stop({ keep: true }), 0, 'SIGTERM: exit 0');
    const stopMs = Date.now() - t0;

    const s2 = await startServer({ dir });
    dir = null;
    try {
      const list = await api(s2, 'GET', '/api/v1/motions', { token: TOKENS.observer });
      expectSchema('motion_list', list.json);
      const listed = list.json.motions.find((x) => x.id === m.json.id);
      assert.ok(listed, `${m.json.id} is listed after the restart: ${list.body}`);
      assert.equal(listed.status, 'done');
      const after = await api(s2, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer });
      expectSchema('motion_info', after.json);
      assert.deepEqual(after.json.summary, before.summary, 'the same summary');
      const rec = await api(s2, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
      assert.equal(rec.status, 200);
      assert.equal(rec.headers['x-record-complete'], 'true');
      assert.equal(rec.body, csv1, 'the same record');
      const f = recordFigures(rec.body);
      console.log(`restart: exit 0 after ${stopMs} ms; after restart ${m.json.id} listed "${listed.status}", summary identical, record ${f.rows} rows, cycles ${f.first}..${f.last}, gaps ${f.gaps}, summary samples ${after.json.summary.samples}`);
      assert.equal(f.gaps, 0);
      assert.ok(f.rows >= after.json.summary.samples);
      // New motions do not reuse the old ids.
      await api(s2, 'POST', '/api/v1/lock', { token: op, body: {} });
      const next = await api(s2, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: [PAPER_PATH[1], PAPER_PATH[0]], velocity: 0.1 } });
      assert.equal(next.status, 201, next.body);
      assert.notEqual(next.json.id, m.json.id);
      assert.ok(next.json.id > m.json.id, `${next.json.id} after ${m.json.id}`);
    } finally {
      assert.equal(await s2.stop(), 0);
    }
  } finally {
    if (dir) await s1.stop();
  }
});

test('HEAD of a record gives its length; a record removed from the disk answers 404 record_not_found, counted as a 404', async () => {
  const s = await startServer();
  try {
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: PAPER_PATH.slice(0, 2), velocity: 0.1 } });
    assert.equal(m.status, 201, m.body);
    await waitMotion(s, m.json.id, (j) => j.status !== 'queued' && j.status !== 'running');
    // HEAD first: the length GET's record has, and no body.
    const whole = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
    const head = await api(s, 'HEAD', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
    assert.equal(head.status, 200);
    assert.equal(head.body, '');
    assert.equal(Number(head.headers['content-length']), Buffer.byteLength(whole.body), 'HEAD: the record\'s length');
    assert.equal(head.headers['x-record-complete'], 'true');
    fs.rmSync(path.join(s.dataDir, 'records', `${m.json.id}.csv`));
    const count = (body, status) => Number(body.match(new RegExp(`^telerobot_http_requests_total\\{status="${status}"\\} (\\d+)$`, 'm'))?.[1] ?? 0);
    const before = (await api(s, 'GET', '/metrics', { token: TOKENS.observer })).body;
    const rec = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
    assert.equal(rec.status, 404, rec.body);
    assert.equal(rec.json.error.code, 'record_not_found');
    assert.match(rec.json.error.message, /has no record/);
    const after = (await api(s, 'GET', '/metrics', { token: TOKENS.observer })).body;
    console.log(`removed record: ${rec.status} ${rec.json.error.code}; metrics 404 ${count(before, 404)} -> ${count(after, 404)}, 200 ${count(before, 200)} -> ${count(after, 200)}`);
    assert.equal(count(after, 404) - count(before, 404), 1, 'the 404 is counted as a 404');
    assert.equal(count(after, 200) - count(before, 200), 1, 'only the first metrics read is counted as a 200');
    // The connection and the server go on: the motion itself is still listed.
    assert.equal((await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer })).status, 200);
  } finally {
    assert.equal(await s.stop(), 0);
  }
});

test('SIGTERM during a motion: the arm comes to rest, the record is finished with status stopped, exit 0', async () => {
  const s1 = await startServer();
  let dir = s1.dir;
  try {
    await api(s1, 'POST', '/api/v1/lock', { token: op, body: {} });
    const m = await api(s1, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: PAPER_PATH, velocity: 0.05 } });
    assert.equal(m.status, 201, m.body);
    // Past the approach, into the path itself.
    await waitMotion(s1, m.json.id, (j) => j.status === 'running' && j.progress > 0.15);
    const t0 = Date.now();
    assert.equal(await s1.stop({ keep: true }), 0, 'SIGTERM during a motion: exit 0');
    const stopMs = Date.now() - t0;

    const s2 = await startServer({ dir });
    dir = null;
    try {
      const info = await api(s2, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer });
      assert.equal(info.status, 200, info.body);
      expectSchema('motion_info', info.json);
      assert.equal(info.json.status, 'stopped', JSON.stringify(info.json));
      assert.ok(info.json.summary, 'the stopped motion has its summary');
      assert.equal(info.json.summary.status, 'stopped');
      const rec = await api(s2, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
      assert.equal(rec.status, 200);
      assert.equal(rec.headers['x-record-complete'], 'true');
      const f = recordFigures(rec.body);
      console.log(`SIGTERM mid-motion: exit 0 after ${stopMs} ms; after restart ${m.json.id} "${info.json.status}" ("${info.json.message ?? ''}"), completion ${info.json.summary.completion_time_s} s of ${info.json.summary.planned_duration_s} s planned, record ${f.rows} rows, cycles ${f.first}..${f.last}, gaps ${f.gaps}, speed in its last cycle: reference ${(f.endRefSpeed * 1e3).toFixed(3)} mm/s, measured ${(f.endSpeed * 1e3).toFixed(3)} mm/s`);
      assert.equal(f.gaps, 0);
      assert.ok(f.rows >= info.json.summary.samples, `${f.rows} rows for ${info.json.summary.samples} samples`);
      assert.ok(f.endRefSpeed < 0.001, `the record ends with the reference at rest (${f.endRefSpeed} m/s)`);
      assert.ok(f.endSpeed < 0.005, `and the arm all but at rest (${f.endSpeed} m/s)`);
      assert.ok(info.json.summary.completion_time_s > 0 && info.json.summary.completion_time_s < info.json.summary.planned_duration_s);
    } finally {
      assert.equal(await s2.stop(), 0);
    }
  } finally {
    if (dir) await s1.stop();
  }
});

// A full disk, for real: telerobotd in a mount namespace of its own, its records directory a
// 192 KB tmpfs (gone when it exits). Needs root's CAP_SYS_ADMIN, as the network namespace
// tests do; skipped, saying why, where it is missing.
const FULL_DISK_KB = 192;
function canMountTmpfs() {
  const r = spawnSync('unshare', ['--mount', '--propagation', 'private', 'sh', '-c',
    'd=$(mktemp -d) && mount -t tmpfs -o size=4k tmpfs "$d" && umount "$d"; rc=$?; rmdir "$d"; exit $rc']);
  return r.status === 0 ? null : `no tmpfs in a mount namespace here (${(r.stderr ?? '').toString().trim() || r.error})`;
}

test('a full disk: the motion goes on and says its record ends early; the record has only whole rows; the server stays up', async (t) => {
  const why = canMountTmpfs();
  if (why) { t.skip(why); return; }
  const s = await startServer({
    wrap: (dataDir) => ['unshare', '--mount', '--propagation', 'private', 'sh', '-c',
      `mkdir -p "$0/records" && mount -t tmpfs -o size=${FULL_DISK_KB}k tmpfs "$0/records" && exec "$@"`, dataDir],
  });
  const watcher = openStream(s, { token: TOKENS.observer });
  try {
    await watcher.opened;
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    // About 9 s of cycles at about 190 bytes each: far more than the disk takes.
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: PAPER_PATH.slice(0, 2), velocity: 0.02 } });
    assert.equal(m.status, 201, m.body);
    const event = await watcher.waitFor((x) => x.type === 'event' && x.event === 'record_failed', 30000);
    expectSchema('stream_event', event);
    assert.equal(event.motion_id, m.json.id);
    assert.match(event.message, /No space left on device/);
    // Said while it runs, and it runs on.
    const running = await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: TOKENS.observer });
    assert.equal(running.json.record_error, event.message);
    const info = await waitMotion(s, m.json.id, (j) => j.status !== 'queued' && j.status !== 'running', 60000);
    expectSchema('motion_info', info);
    assert.equal(info.status, 'done', JSON.stringify(info));
    // (and, should the disk not take its summary either, that it will be listed as unfinished
    // after a restart)
    assert.ok(info.record_error.startsWith(event.message), info.record_error);
    assert.ok(info.summary.completion_time_s > 5, 'the motion ran to its end');

    const rec = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
    assert.equal(rec.status, 200);
    assert.equal(rec.headers['x-record-complete'], 'false');
    // (the history's thread adds "its summary could not be saved" when the disk refuses that
    // too, which may come after the motion was listed as done)
    assert.ok(rec.headers['x-record-error'].startsWith(info.record_error), rec.headers['x-record-error']);
    const f = recordFigures(rec.body); // whole rows only, every column
    assert.equal(f.gaps, 0, 'no row after a gap');
    assert.ok(f.rows > 100 && f.rows * 150 < FULL_DISK_KB * 1024, `${f.rows} rows: what fitted`);
    assert.ok(f.rows < info.summary.samples, `${f.rows} rows of a motion of ${info.summary.samples} samples`);

    const metrics = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
    assert.match(metrics.body, /^telerobot_record_failures_total 1$/m);
    assert.match(s.stderr(), new RegExp(`motion ${m.json.id}: writing the record failed`));
    // The rest of the server is untouched: telemetry still flows and the arm still moves.
    const seen = watcher.messages.filter((x) => x.type === 'telemetry').length;
    await sleep(300);
    assert.ok(watcher.messages.filter((x) => x.type === 'telemetry').length > seen, 'telemetry goes on');
    const back = await api(s, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: [PAPER_PATH[1], PAPER_PATH[0]], velocity: 0.1 } });
    assert.equal(back.status, 201, back.body);
    const after = await waitMotion(s, back.json.id, (j) => j.status !== 'queued' && j.status !== 'running', 60000);
    assert.equal(after.status, 'done');
    console.log(`full disk (${FULL_DISK_KB} KB): ${m.json.id} done in ${info.summary.completion_time_s} s; record ${f.rows} whole rows of ${info.summary.samples} samples, X-Record-Complete false; "${info.record_error}"; next motion ${after.status}`);
  } finally {
    watcher.close();
    assert.equal(await s.stop(), 0);
  }
});

// A disk that stalls when a motion ends (its summary file is a FIFO nobody reads yet: opening
// it to write waits, as a hung disk does). The motion's end must not hold the controller: the
// state answers, every connection's requests are served, E-STOP is answered, and the arm
// moves again; the summary is written when the disk takes it, and SIGTERM still ends the
// server.
test('a disk that stalls at a motion\'s end holds up nothing: state, E-STOP and the next motion are answered at once', async () => {
  const s = await startServer();
  try {
    const records = path.join(s.dataDir, 'records');
    const fifo = path.join(records, 'm-000001.json');
    assert.equal(spawnSync('mkfifo', [fifo]).status, 0, 'mkfifo');
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const short = { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.237, 0.034, 0.36]], velocity: 0.02 };
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: short });
    assert.equal(m.status, 201, m.body);
    assert.equal(m.json.id, 'm-000001');
    const done = await waitMotion(s, m.json.id, (j) => j.status !== 'queued' && j.status !== 'running');
    assert.equal(done.status, 'done');
    // More requests than the server has I/O threads, each of which needs the controller.
    const t0 = Date.now();
    const answers = await Promise.all([
      ...Array.from({ length: 6 }, () => api(s, 'GET', '/api/v1/state', { token: TOKENS.observer, timeoutMs: 3000 })),
      api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer, timeoutMs: 3000 }),
    ]);
    for (const a of answers) assert.equal(a.status, 200, a.body);
    const listed = answers.at(-1).json.motions.find((x) => x.id === m.json.id);
    assert.equal(listed?.status, 'done', 'listed from memory while its summary waits for the disk');
    const gauge = (body, name) => Number(body.match(new RegExp(`^${name} (\\S+)$`, 'm'))?.[1]);
    const stalled = (await api(s, 'GET', '/metrics', { token: TOKENS.observer, timeoutMs: 3000 })).body;
    assert.equal(gauge(stalled, 'telerobot_record_summaries_waiting'), 1, 'the stall shows in the metrics');
    assert.ok(gauge(stalled, 'telerobot_record_disk_wait_seconds') > 0, stalled);
    const estop = await api(s, 'POST', '/api/v1/estop', { token: op, timeoutMs: 3000 });
    assert.equal(estop.status, 200, estop.body);
    assert.equal(estop.json.controller, 'estop');
    const answeredMs = Date.now() - t0;
    assert.equal((await api(s, 'POST', '/api/v1/reset', { token: op, timeoutMs: 3000 })).status, 200);
    await waitIdle(s);
    const next = await api(s, 'POST', '/api/v1/motions', { token: op, timeoutMs: 3000, body: { ...short, waypoints: [...short.waypoints].reverse() } });
    assert.equal(next.status, 201, next.body);
    const nextDone = await waitMotion(s, next.json.id, (j) => j.status !== 'queued' && j.status !== 'running');
    assert.equal(nextDone.status, 'done');
    const record = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer, timeoutMs: 3000 });
    assert.equal(record.status, 200);
    assert.equal(record.headers['x-record-complete'], 'true');
    // The disk comes back: the first summary, then the second, are written.
    const summary = JSON.parse(fs.readFileSync(fifo, 'utf8'));
    assert.equal(summary.id, m.json.id);
    assert.equal(summary.status, 'done');
    // Then the second, once the history's thread has caught up (the gauge back to 0).
    const metricsNow = async () => (await api(s, 'GET', '/metrics', { token: TOKENS.observer, timeoutMs: 3000 })).body;
    let after = await metricsNow();
    for (const t1 = Date.now(); gauge(after, 'telerobot_record_summaries_waiting') !== 0 && Date.now() - t1 < 5000; after = await metricsNow()) await sleep(20);
    assert.equal(gauge(after, 'telerobot_record_summaries_waiting'), 0);
    const second = path.join(records, `${next.json.id}.json`);
    assert.equal(JSON.parse(fs.readFileSync(second, 'utf8')).id, next.json.id);
    assert.equal(gauge(after, 'telerobot_record_disk_wait_seconds'), 0);
    console.log(`stalled summary: 6 states, the list and E-STOP answered in ${answeredMs} ms; next motion ${nextDone.status}; summaries written once the disk took them`);

    // Stalled again, then SIGTERM: the server ends all the same, in a bounded time.
    const fifo3 = path.join(records, 'm-000003.json');
    assert.equal(spawnSync('mkfifo', [fifo3]).status, 0, 'mkfifo');
    const third = await api(s, 'POST', '/api/v1/motions', { token: op, timeoutMs: 3000, body: short });
    assert.equal(third.status, 201, third.body);
    assert.equal(third.json.id, 'm-000003');
    await waitMotion(s, third.json.id, (j) => j.status !== 'queued' && j.status !== 'running');
    const t2 = Date.now();
    assert.equal(await s.stop({ keep: true }), 0, 'SIGTERM: exit 0');
    const stopMs = Date.now() - t2;
    assert.ok(stopMs < 8000, `stopped in ${stopMs} ms`);
    console.log(`SIGTERM with a stalled summary: exit 0 in ${stopMs} ms`);
  } finally {
    // A server wedged by the disk would not end on SIGTERM.
    const killer = setTimeout(() => s.proc.kill('SIGKILL'), 10000);
    await s.stop();
    clearTimeout(killer);
  }
});

// A disk that stalls the record's last rows when a motion ends (the record is a FIFO held
// open but not read: the rows fill the pipe, then each write waits, as on a hung disk). Every
// request that needs the controller is answered while the motion waits for its record; the
// motion ends once the disk gives up (about a second), saying its record may end early, and
// the rows follow once the disk takes them.
test('a disk that stalls a record\'s last rows at a motion\'s end holds up no request; the motion ends and says so', async () => {
  const s = await startServer();
  const watcher = openStream(s, { token: TOKENS.observer });
  let reader;
  try {
    await watcher.opened;
    const fifo = path.join(s.dataDir, 'records', 'm-000001.csv');
    assert.equal(spawnSync('mkfifo', [fifo]).status, 0, 'mkfifo');
    reader = fs.openSync(fifo, fs.constants.O_RDONLY | fs.constants.O_NONBLOCK);
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const here = (await api(s, 'GET', '/api/v1/state', { token: op })).json.x;
    // 1 cm from where the arm is at 1 cm/s: about 1.2 s, more rows than a pipe takes.
    const slow = { mode: 'high', waypoints: [here, [here[0] + 0.01, here[1], here[2]]], velocity: 0.01 };
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: slow });
    assert.equal(m.status, 201, m.body);
    assert.equal(m.json.id, 'm-000001');
    // GET /state, six at a time (more than the server's I/O threads), from the start until the
    // motion has ended: the slowest answer.
    let slowest = 0;
    let ended;
    const t0 = Date.now();
    while (!ended && Date.now() - t0 < 20000) {
      const asked = Date.now();
      const answers = await Promise.all(Array.from({ length: 6 }, () => api(s, 'GET', '/api/v1/state', { token: TOKENS.observer, timeoutMs: 5000 })));
      slowest = Math.max(slowest, Date.now() - asked);
      for (const a of answers) assert.equal(a.status, 200, a.body);
      const j = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: op, timeoutMs: 5000 })).json;
      if (j.status !== 'queued' && j.status !== 'running') ended = j;
      await sleep(20);
    }
    console.log(`stalled record: the slowest of the states asked during the motion and its end answered in ${slowest} ms; the motion ended ${ended?.status} after ${Date.now() - t0} ms`);
    assert.ok(ended, 'the motion ended');
    assert.equal(ended.status, 'done');
    assert.match(ended.record_error, /the disk stalled/);
    assert.ok(slowest < 500, `a state waited ${slowest} ms for the disk`);
    const failed = await watcher.waitFor((x) => x.type === 'event' && x.event === 'record_failed', 3000);
    assert.equal(failed.motion_id, m.json.id);
    await watcher.waitFor((x) => x.type === 'event' && x.event === 'motion_done' && x.motion_id === m.json.id, 3000);
    // The disk comes back: every row is written, whole.
    const csv = spawnSync('cat', [fifo], { encoding: 'utf8', timeout: 10000 }).stdout;
    const f = recordFigures(csv);
    assert.equal(f.gaps, 0);
    assert.ok(f.rows >= ended.summary.samples, `${f.rows} rows for ${ended.summary.samples} samples`);
    // And the arm moves again.
    await waitIdle(s);
    const next = await api(s, 'POST', '/api/v1/motions', { token: op, timeoutMs: 3000, body: { ...slow, velocity: 0.02, waypoints: [...slow.waypoints].reverse() } });
    assert.equal(next.status, 201, next.body);
    assert.equal((await waitMotion(s, next.json.id, (j) => j.status !== 'queued' && j.status !== 'running')).status, 'done');
  } finally {
    if (reader !== undefined) fs.closeSync(reader);
    watcher.close();
    const killer = setTimeout(() => s.proc.kill('SIGKILL'), 10000);
    await s.stop();
    clearTimeout(killer);
  }
});

// A live session's record grows as long as the session runs: `records.max_record_bytes` ends
// it with the last whole row, and the session goes on, as the arm does not depend on its record.
test('a live session whose record reaches records.max_record_bytes goes on, unrecorded, and says how to record longer ones', async () => {
  const LIMIT = 20000; // about 0.1 s of rows
  const s = await startServer({ config: { records: { max_record_bytes: LIMIT } } });
  const watcher = openStream(s, { token: TOKENS.observer });
  try {
    await watcher.opened;
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const from = (await api(s, 'GET', '/api/v1/state', { token: op })).json.x;
    const leg = [0.04, 0, -0.02];
    const n = 10;
    let p = [...from];
    let failed = null;
    watcher.waitFor((x) => x.type === 'event' && x.event === 'record_failed', 30000).then((e) => { failed = e; }, () => {});
    let acceptedAfter = 0;
    for (let k = 1; k <= n; k++) {
      p = from.map((v, i) => v + (leg[i] * k) / n);
      const r = await api(s, 'POST', '/api/v1/increments', { token: op, body: { seq: k, position: p, velocity: 0.03 } });
      assert.equal(r.status, 202, r.body);
      if (failed) acceptedAfter++;
      await sleep(100);
    }
    const id = (await api(s, 'GET', '/api/v1/state', { token: op })).json.motion_id;
    assert.ok(id, 'a live session runs');
    const info = await waitMotion(s, id, (j) => j.status !== 'queued' && j.status !== 'running', 60000);
    assert.equal(info.status, 'done', JSON.stringify(info));
    assert.ok(failed, 'record_failed was said');
    assert.equal(failed.motion_id, id);
    assert.ok(acceptedAfter > 0, 'increments were taken after the record ended');
    assert.match(info.record_error, new RegExp(`^the record ends early \\(the record reached its size limit of ${LIMIT} bytes at cycle \\d+`));
    assert.match(info.record_error, /Raise records\.max_record_bytes/);
    // The arm went where it was sent, its record ended or not.
    const end = (await api(s, 'GET', '/api/v1/state', { token: op })).json.x;
    assert.ok(Math.hypot(...end.map((v, i) => v - p[i])) < 0.002, `at ${end}, sent to ${p}`);
    const rec = await api(s, 'GET', `/api/v1/motions/${id}/record.csv`, { token: op });
    assert.equal(rec.status, 200);
    assert.equal(rec.headers['x-record-complete'], 'false');
    assert.ok(rec.headers['x-record-error'].startsWith(info.record_error));
    assert.ok(Buffer.byteLength(rec.body) <= LIMIT, `${Buffer.byteLength(rec.body)} bytes`);
    const f = recordFigures(rec.body);
    assert.equal(f.gaps, 0);
    assert.ok(f.rows < info.summary.samples, `${f.rows} rows of ${info.summary.samples} samples`);
    console.log(`max_record_bytes ${LIMIT}: live session ${id} done, ${info.summary.samples} samples, record ${f.rows} whole rows (${Buffer.byteLength(rec.body)} bytes); ${acceptedAfter} increments taken after it ended`);
  } finally {
    watcher.close();
    assert.equal(await s.stop(), 0);
  }
});
