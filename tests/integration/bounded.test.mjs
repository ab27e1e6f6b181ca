// Bounded everything (issue 7): the live-increment queue answers queue_full, the planner's
// queue answers busy, records are retained by bytes as well as by count, and the record of a
// running motion is served from the file, complete rows only.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, api, openStream, heavyRequest, TOKENS, sleep } from './lib/server.mjs';
import { waitIdle as waitIdleOf } from './lib/server.mjs';

let s;
before(async () => {
  s = await startServer({ config: {
    // A short first-request deadline: a plan's answer comes long after it and must not be cut off.
    limits: { max_queued_increments: 16, max_queued_jobs: 2, handshake_timeout_s: 0.5 },
    records: { retention: 50, retention_bytes: 600000 },
  } });
});
after(async () => { assert.equal(await s.stop(), 0); });

const waitIdle = () => waitIdleOf(s);

test('the live-increment queue is bounded: beyond it an increment is answered queue_full (429)', async () => {
  const op = openStream(s, { token: TOKENS.operator });
  await op.opened;
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } })).status, 200);
  const st = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.operator })).json;
  let seq = st.increments.last_seq;
  const first = seq + 1;
  for (let k = 1; k <= 40; k++) op.send({ type: 'increment', seq: ++seq, position: [st.x[0], st.x[1], st.x[2] - 0.0005 * k], velocity: 0.001, policy: 'blend' });
  const last = seq;
  await op.waitFor((m) => (m.type === 'ack' || m.type === 'error') && m.seq === last);
  const replies = op.messages.filter((m) => (m.type === 'ack' || m.type === 'error') && m.seq >= first);
  const acks = replies.filter((m) => m.type === 'ack');
  const full = replies.filter((m) => m.type === 'error' && m.error.code === 'queue_full');
  console.log(`40 increments sent at once: ${acks.length} taken, ${full.length} queue_full; max queued ${Math.max(...acks.map((a) => a.queued))}`);
  assert.ok(acks.length >= 16 && acks.length <= 17, `${acks.length} taken`);
  assert.equal(full.length, 40 - acks.length);
  assert.ok(Math.max(...acks.map((a) => a.queued)) <= 16);
  assert.match(full[0].error.message, /16 increments/);
  // The REST route answers the same, with 429.
  const r = await api(s, 'POST', '/api/v1/increments', { token: TOKENS.operator, body: { seq: ++seq, position: st.x, velocity: 0.02 } });
  assert.equal(r.status, 429);
  assert.equal(r.json.error.code, 'queue_full');
  assert.equal((await api(s, 'POST', '/api/v1/stop', { token: TOKENS.operator, body: {} })).status, 200);
  await waitIdle();
  op.close();
});

test('the planner\'s queue is bounded: beyond it a plan is answered busy (503) with Retry-After', async () => {
  const started = [1, 2, 3, 4, 5].map((k) => api(s, 'POST', '/api/v1/plans', { token: k % 2 ? TOKENS.alice : TOKENS.bob, body: heavyRequest(1000, k) }));
  const results = await Promise.all(started);
  const codes = results.map((r) => r.status);
  console.log(`five heavy plans at once with one planner thread and a queue of 2: ${codes.join(', ')}`);
  assert.ok(codes.filter((c) => c === 200).length >= 2, "the queue takes two (three once the first has started)");
  for (const r of results.filter((x) => x.status === 200)) assert.ok(r.json.preview.x.length > 100, 'the whole answer arrived');
  const busy = results.filter((r) => r.status === 503);
  assert.ok(busy.length >= 1, 'at least one is refused');
  assert.equal(busy[0].json.error.code, 'busy');
  assert.equal(busy[0].headers['retry-after'], '1');
});

test('records are retained by bytes as well as by count; the newest are kept', async () => {
  await waitIdle();
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } })).status, 200);
  const ids = [];
  for (let i = 0; i < 5; i++) {
    const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator,
      body: { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.237 + 0.001 * i, 0.034, 0.36]], velocity: 0.02 } });
    assert.equal(m.status, 201, m.body);
    ids.push(m.json.id);
    await waitIdle();
  }
  const dir = path.join(s.dataDir, 'records');
  // The history's thread applies the retention by bytes once it has counted a motion's files,
  // just after the motion ends: wait until the files are those of the motions listed.
  const csvs = () => fs.readdirSync(dir).filter((f) => f.endsWith('.csv')).map((f) => f.slice(0, -4)).sort();
  const listing = async () => (await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer })).json.motions.map((m) => m.id).sort();
  let listed = await listing();
  for (const t0 = Date.now(); JSON.stringify(csvs()) !== JSON.stringify(listed) && Date.now() - t0 < 3000; listed = await listing()) await sleep(20);
  const files = csvs();
  assert.deepEqual(files, listed, 'the records on disk are those listed');
  const bytes = fs.readdirSync(dir).reduce((acc, f) => acc + fs.statSync(path.join(dir, f)).size, 0);
  console.log(`retention_bytes 600000: ${files.length} records of 5 kept, ${bytes} bytes on disk`);
  assert.ok(bytes <= 600000 + 250000, `bytes on disk ${bytes}`);
  assert.ok(files.length < 5 && files.length >= 1);
  assert.ok(listed.includes(ids.at(-1)), 'the newest is kept');
  assert.ok(!listed.includes(ids[0]), 'the oldest went first');
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
});

test('the record of a running motion is served from its file: complete rows only, marked incomplete', async () => {
  await waitIdle();
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } })).status, 200);
  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator,
    body: { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.3, 0.05, 0.3]], velocity: 0.02 } });
  assert.equal(m.status, 201, m.body);
  await sleep(1500);
  const r = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
  assert.equal(r.status, 200);
  assert.equal(r.headers['x-record-complete'], 'false');
  assert.equal(Number(r.headers['content-length']), Buffer.byteLength(r.body));
  assert.ok(r.body.endsWith('\n'), 'ends with a complete row');
  const rows = r.body.trim().split('\n');
  const width = rows[0].split(',').length;
  assert.ok(rows.length > 100);
  assert.ok(rows.every((row) => row.split(',').length === width), 'every row complete');
  assert.equal((await api(s, 'POST', '/api/v1/stop', { token: TOKENS.operator, body: {} })).status, 200);
  await waitIdle();
  const done = await api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer });
  assert.equal(done.headers['x-record-complete'], 'true');
  assert.ok(done.body.length >= r.body.length);
  await api(s, 'DELETE', '/api/v1/lock', { token: TOKENS.operator });
});
