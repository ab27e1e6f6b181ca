// A disk that hangs while files are read from it holds up no I/O thread: a record and a
// console file are served from a FUSE file whose reads get no answer until the test lets them
// through (tests/tools/stall_file.c, TELEROBOT_STALL_FILE), as from a hung disk. More such
// requests than the server has threads of any kind then wait, and meanwhile the state,
// E-STOP over HTTP and over a stream, and the metrics (which show the waiting reads) are all
// answered; once the disk answers, every waiting request gets its file, whole; and SIGTERM
// stops the server while reads still wait (it exits 0 once the disk answers).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { once } from 'node:events';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, api, openStream, TOKENS, SOURCE_DIR, sleep, waitIdle } from './lib/server.mjs';

const op = TOKENS.operator;
const STALL = process.env.TELEROBOT_STALL_FILE;

// Mounts the stalling file system over `target` with the bytes of `source`.
async function stallFile(target, source) {
  const proc = spawn(STALL, [target, source], { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  let err = '';
  proc.stdout.on('data', (d) => { out += d; });
  proc.stderr.on('data', (d) => { err += d; });
  for (const t0 = Date.now(); !out.includes('mounted'); await sleep(20)) {
    if (proc.exitCode !== null) throw new Error(`stall_file exited ${proc.exitCode}: ${err}`);
    if (Date.now() - t0 > 5000) throw new Error(`stall_file did not mount over ${target}: ${err}`);
  }
  return {
    release: () => proc.kill('SIGUSR1'),
    stall: () => proc.kill('SIGUSR2'),
    async end() {
      if (proc.exitCode === null) { proc.kill('SIGTERM'); await once(proc, 'exit'); }
      spawnSync('umount', ['-l', target]);  // should it have been left mounted
    },
  };
}

const gauge = (body, name) => Number(body.match(new RegExp(`^${name} (\\S+)$`, 'm'))?.[1]);

// Whether this machine lets the test mount a FUSE file (root and /dev/fuse): the reason if not.
async function fuseUnusable() {
  if (!STALL) return 'TELEROBOT_STALL_FILE is not set (fuse3 was missing when built)';
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'telerobot-fuse-probe-'));
  try {
    fs.writeFileSync(path.join(dir, 'a'), 'a');
    fs.writeFileSync(path.join(dir, 'b'), 'probe');
    const mount = await stallFile(path.join(dir, 'a'), path.join(dir, 'b'));
    await mount.end();
    return null;
  } catch (e) {
    return `cannot mount a FUSE file here: ${e.message}`;
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}
const unusable = await fuseUnusable();
if (unusable) console.log(`# skipped: ${unusable}`);

test('a disk that hangs while a record and a console file are read holds up no I/O thread; the reads finish when it answers', { skip: unusable ?? false }, async () => {
  // A web root of the test's own, so that a file of it can be hung.
  const web = fs.mkdtempSync(path.join(os.tmpdir(), 'telerobot-web-'));
  fs.copyFileSync(path.join(SOURCE_DIR, 'web/index.html'), path.join(web, 'index.html'));
  const s = await startServer({ config: { paths: { web_root: web } } });
  const mounts = [];
  const pending = [];
  try {
    // A motion, for a record.
    assert.equal((await api(s, 'POST', '/api/v1/lock', { token: op, body: {} })).status, 200);
    const here = (await api(s, 'GET', '/api/v1/state', { token: op })).json.x;
    const m = await api(s, 'POST', '/api/v1/motions', { token: op, body: { mode: 'high', waypoints: [here, [here[0] + 0.01, here[1], here[2]]], velocity: 0.05 } });
    assert.equal(m.status, 201, m.body);
    for (let st; (st = (await api(s, 'GET', `/api/v1/motions/${m.json.id}`, { token: op })).json.status) === 'running' || st === 'queued';) await sleep(50);
    const recordFile = path.join(s.dataDir, 'records', `${m.json.id}.csv`);
    const recordCopy = path.join(s.dir, 'record-copy.csv');
    fs.copyFileSync(recordFile, recordCopy);
    const pageCopy = path.join(s.dir, 'index-copy.html');
    fs.copyFileSync(path.join(web, 'index.html'), pageCopy);
    mounts.push(await stallFile(recordFile, recordCopy));
    mounts.push(await stallFile(path.join(web, 'index.html'), pageCopy));

    // More reads than the server has I/O, planner and disk threads, all waiting for the disk.
    const t0 = Date.now();
    for (let i = 0; i < 6; i++) pending.push(api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer, timeoutMs: 30000 }).then((r) => ({ kind: 'record', r })));
    for (let i = 0; i < 3; i++) pending.push(api(s, 'GET', '/', { timeoutMs: 30000 }).then((r) => ({ kind: 'page', r })));
    await sleep(500);
    let answered = 0;
    for (const p of pending) p.then(() => { answered++; }, () => { answered++; });
    await sleep(0);
    assert.equal(answered, 0, 'the reads wait for the disk');

    // Everything else is answered meanwhile.
    const t1 = Date.now();
    const states = await Promise.all(Array.from({ length: 6 }, () => api(s, 'GET', '/api/v1/state', { token: TOKENS.observer, timeoutMs: 3000 })));
    for (const st of states) assert.equal(st.status, 200, st.body);
    const metrics = (await api(s, 'GET', '/metrics', { token: TOKENS.observer, timeoutMs: 3000 })).body;
    assert.ok(gauge(metrics, 'telerobot_disk_reads_waiting') >= 2, 'the waiting reads show in the metrics');
    assert.ok(gauge(metrics, 'telerobot_disk_read_wait_seconds') >= 0.4, metrics.match(/^telerobot_disk.*$/mg)?.join('; '));
    const busy = await api(s, 'GET', '/api/v1/motions', { token: TOKENS.observer, timeoutMs: 3000 });
    assert.equal(busy.status, 200);
    const e0 = Date.now();
    const estop = await api(s, 'POST', '/api/v1/estop', { token: op, body: {}, timeoutMs: 3000 });
    const estopMs = Date.now() - e0;
    assert.equal(estop.status, 200, estop.body);
    assert.equal(estop.json.controller, 'estop');
    assert.ok(estopMs < 250, `E-STOP answered in ${estopMs} ms`);
    assert.equal((await api(s, 'POST', '/api/v1/reset', { token: op, body: {}, timeoutMs: 3000 })).status, 200);
    const ws = openStream(s, { token: op });
    await ws.opened;
    ws.send({ type: 'estop' });
    await ws.waitFor((x) => x.type === 'event' && x.event === 'estop', 3000);
    ws.close();
    const meanwhileMs = Date.now() - t1;
    assert.equal(answered, 0, 'the reads still wait');
    console.log(`hung disk, ${pending.length} reads waiting: 6 states, the metrics, the motion list, E-STOP by POST (${estopMs} ms) and by stream answered in ${meanwhileMs} ms`);
    assert.equal((await api(s, 'POST', '/api/v1/reset', { token: op, body: {}, timeoutMs: 3000 })).status, 200);

    // The disk answers: every read gets its file, whole.
    for (const mount of mounts) mount.release();
    const results = await Promise.all(pending);
    const record = fs.readFileSync(recordCopy, 'utf8');
    const page = fs.readFileSync(pageCopy, 'utf8');
    for (const { kind, r } of results) {
      assert.equal(r.status, 200, `${kind}: ${r.status} ${r.body.slice(0, 200)}`);
      assert.equal(r.body, kind === 'record' ? record : page, `${kind}: the whole file`);
    }
    console.log(`once the disk answered: ${results.length} reads served whole, ${Date.now() - t0} ms after they were asked`);
    await waitIdle(s);

    // Hung again, with reads waiting: SIGTERM still ends the server, in a bounded time.
    for (const mount of mounts) mount.stall();
    const late = [api(s, 'GET', `/api/v1/motions/${m.json.id}/record.csv`, { token: TOKENS.observer, timeoutMs: 30000 }).catch((e) => e),
      api(s, 'GET', '/index.html', { timeoutMs: 30000 }).catch((e) => e)];
    await sleep(300);
    // The server stops; the threads whose reads the disk holds cannot end before it answers
    // (a read the kernel has handed to a hung disk waits even through SIGKILL), so the process
    // exits once the disk answers.
    const t2 = Date.now();
    const exited = once(s.proc, 'exit');
    s.proc.kill('SIGTERM');
    while (!/\] stopped$/m.test(s.stderr()) && Date.now() - t2 < 8000) await sleep(20);
    const stopMs = Date.now() - t2;
    console.log(`SIGTERM with 2 reads waiting for a hung disk: stopped in ${stopMs} ms`);
    assert.match(s.stderr(), /\] stopped$/m, 'SIGTERM: the server stops');
    assert.match(s.stderr(), /disk reads still wait for the disk: left behind/);
    assert.match(s.stderr(), /disk reads are still held by the disk: the process ends without its destructors/);
    for (const mount of mounts) mount.release();
    const [code] = await exited;
    assert.equal(code, 0, 'exit 0 once the disk answered');
    await Promise.all(late);
  } finally {
    for (const mount of mounts) await mount.end();
    const killer = setTimeout(() => s.proc.kill('SIGKILL'), 10000);
    await s.stop();
    clearTimeout(killer);
    fs.rmSync(web, { recursive: true, force: true });
  }
});
