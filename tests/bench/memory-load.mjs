// The load of scripts/bench-memory.sh: one Node process that drives a running telerobotd
// (127.0.0.1 only) through the phases of issue 9's memory figures and reads the server's
// memory from /proc/PID/status (VmRSS, RssAnon) and /proc/PID/smaps_rollup (Private_Dirty)
// between them:
//   default    0, then each of --levels (100, 200, 400) idle WebSocket observers over TLS, each
//   full       subscribed at the default rate (hello.rate_hz), or at the full control rate,
//              reading everything; then every observer disconnects and memory is read again;
//              the same a second time. Bytes per connection is the least-squares slope of
//              memory over the number of observers connected.
//   slow       --slow N observers at the full rate that stop reading (ws.pause(): the socket is
//              no longer read, so the TCP window closes and the server's per-client queue,
//              stream.send_buffer_limit_bytes, fills and drops); memory every 2 s for --slow-s
//              seconds, the server's drop counter, then they disconnect.
//   motion     a high-level motion of the paper's path at --motion-velocity (the lock taken by
//              the operator token): memory and the record file's size every second while it runs,
//              the record's size via GET /api/v1/motions/{id}/record.csv at the end.
//
//   node tests/bench/memory-load.mjs --port P --pid PID --ca FILE --observer-token T
//        --operator-token T --data-dir DIR [--levels 100,200,400] [--settle-s 4]
//        [--slow 100] [--slow-s 20] [--motion-velocity 0.01] [--phases default,full,slow,motion]
//   → one JSON line on stdout; progress on stderr.
//
// The client is kept light: telemetry messages are recognised by their prefix and not parsed.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import https from 'node:https';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const WebSocket = createRequire(path.join(root, 'tests/integration/package.json'))('ws');

const { values: opt } = parseArgs({
  options: {
    port: { type: 'string' }, pid: { type: 'string' }, ca: { type: 'string' },
    'observer-token': { type: 'string' }, 'operator-token': { type: 'string' }, 'data-dir': { type: 'string' },
    levels: { type: 'string', default: '100,200,400' }, 'settle-s': { type: 'string', default: '4' },
    slow: { type: 'string', default: '100' }, 'slow-s': { type: 'string', default: '20' },
    'motion-velocity': { type: 'string', default: '0.015' },
    phases: { type: 'string', default: 'default,full,slow,motion' },
  },
});
const port = Number(opt.port);
const pid = Number(opt.pid);
const ca = fs.readFileSync(opt.ca);
const observerToken = opt['observer-token'];
const operatorToken = opt['operator-token'];
const levels = opt.levels.split(',').map(Number);
const settleS = Number(opt['settle-s']);
const phases = new Set(opt.phases.split(','));
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const log = (...a) => process.stderr.write(`bench-memory: ${a.join(' ')}\n`);
const round = (x, d = 0) => (x === null || x === undefined ? null : Math.round(x * 10 ** d) / 10 ** d);
// The paper's high-level path (config/experiments/paper-high.json), 0.47 m.
const PAPER_PATH = [[0.227, 0.034, 0.360], [0.318, 0.067, 0.255], [0.280, -0.100, 0.300], [0.227, 0.034, 0.360]];

// ---- the server's memory --------------------------------------------------------------
function kB(text, key) {
  const m = text.match(new RegExp(`^${key}:\\s+(\\d+) kB`, 'm'));
  return m ? Number(m[1]) * 1024 : null;
}
function memOnce() {
  const status = fs.readFileSync(`/proc/${pid}/status`, 'utf8');
  let rollup = '';
  try { rollup = fs.readFileSync(`/proc/${pid}/smaps_rollup`, 'utf8'); } catch { /* older kernels */ }
  return { rss: kB(status, 'VmRSS'), rss_anon: kB(status, 'RssAnon'), private_dirty: kB(rollup, 'Private_Dirty'),
    vm_size: kB(status, 'VmSize'), threads: Number(status.match(/^Threads:\s+(\d+)/m)[1]) };
}
// The median of a few reads 200 ms apart (bytes); the figures move with the sampler's timing.
async function mem(reads = 5) {
  const all = [];
  for (let i = 0; i < reads; i++) { all.push(memOnce()); if (i < reads - 1) await sleep(200); }
  const med = (k) => { const v = all.map((x) => x[k]).filter((x) => x !== null).sort((a, b) => a - b); return v.length ? v[v.length >> 1] : null; };
  return { rss: med('rss'), rss_anon: med('rss_anon'), private_dirty: med('private_dirty'), vm_size: med('vm_size'), threads: med('threads') };
}
const MiB = (b) => round(b / 1048576, 2);
const memMiB = (m) => ({ rss_mib: MiB(m.rss), rss_anon_mib: MiB(m.rss_anon), private_dirty_mib: MiB(m.private_dirty) });

// ---- HTTPS ------------------------------------------------------------------------------
function request(method, p, { token, body, sink } = {}) {
  return new Promise((resolve, reject) => {
    const headers = { authorization: `Bearer ${token}` };
    let data;
    if (body !== undefined) { data = Buffer.from(JSON.stringify(body)); headers['content-type'] = 'application/json'; headers['content-length'] = data.length; }
    const req = https.request({ host: '127.0.0.1', port, method, path: p, headers, ca, agent: false }, (res) => {
      let text = ''; let bytes = 0;
      res.on('data', (d) => { bytes += d.length; if (sink) sink(d); else text += d; });
      res.on('end', () => {
        let json; try { json = JSON.parse(text); } catch { json = undefined; }
        resolve({ status: res.statusCode, headers: res.headers, bytes, text, json });
      });
      res.on('error', reject);
    });
    req.on('error', reject);
    req.setTimeout(30000, () => req.destroy(new Error(`${method} ${p}: no answer in 30 s`)));
    if (data) req.write(data);
    req.end();
  });
}
async function metrics() {
  // A failed read (the server busy with hundreds of handshakes on a loaded machine) is null, not fatal.
  const r = await request('GET', '/metrics', { token: observerToken }).catch(() => ({ text: '' }));
  const get = (name) => { const m = r.text.match(new RegExp(`^${name} (\\S+)`, 'm')); return m ? Number(m[1]) : null; };
  return { streams_open: get('telerobot_streams_open'),
    dropped: get('telerobot_stream_messages_dropped_total'), sent: get('telerobot_stream_messages_sent_total'),
    bytes_sent: get('telerobot_stream_bytes_sent_total') };
}

// ---- observers --------------------------------------------------------------------------
const TELEMETRY = Buffer.from('{"type":"telemetry","seq":');
function isTelemetry(d) { return d.length > TELEMETRY.length && d.compare(TELEMETRY, 0, TELEMETRY.length, 0, TELEMETRY.length) === 0; }

// Opens `n` observers subscribed at `rate` ('default' | 'full'); resolves once each has had telemetry.
async function openObservers(n, rate, into = []) {
  const batch = [];
  for (let i = 0; i < n; i++) {
    const c = { ws: null, ready: false, closed: false, telemetry: 0, bytes: 0, dropped: 0, rate: null };
    c.ws = new WebSocket(`wss://127.0.0.1:${port}/api/v1/stream`,
      { headers: { authorization: `Bearer ${observerToken}` }, ca, perMessageDeflate: false });
    c.ws.on('message', (d) => {
      if (isTelemetry(d)) { c.telemetry++; c.bytes += d.length; c.ready = true; return; }
      const m = JSON.parse(d);
      if (m.type === 'hello') c.ws.send(JSON.stringify({ type: 'subscribe', rate_hz: rate === 'full' ? m.control_rate_hz : m.rate_hz }));
      else if (m.type === 'subscribed') c.rate = m.rate_hz;
      else if (m.type === 'dropped') c.dropped += m.count;
    });
    c.ws.on('error', () => {});
    c.ws.on('close', () => { c.closed = true; });
    batch.push(c); into.push(c);
    if (i % 20 === 19) await sleep(20);  // small bursts, not hundreds of handshakes at once
  }
  const deadline = Date.now() + 60000;
  while (batch.some((c) => !c.ready && !c.closed) && Date.now() < deadline) await sleep(100);
  return into;
}
async function closeAll(clients) {
  for (const c of clients) if (!c.closed) c.ws.close(1000);
  const deadline = Date.now() + 10000;
  while (clients.some((c) => !c.closed) && Date.now() < deadline) await sleep(100);
  for (const c of clients) if (!c.closed) c.ws.terminate();
  clients.length = 0;
}
function slope(points, key) {  // least squares: bytes per observer
  const n = points.length;
  const mx = points.reduce((a, p) => a + p.observers, 0) / n;
  const my = points.reduce((a, p) => a + p[key], 0) / n;
  let sxy = 0; let sxx = 0;
  for (const p of points) { sxy += (p.observers - mx) * (p[key] - my); sxx += (p.observers - mx) ** 2; }
  return sxx ? sxy / sxx : null;
}

async function observerRound(rate) {
  log(`observers at the ${rate} rate`);
  const clients = [];
  const before = await mem();
  const points = [{ observers: 0, ...before }];
  const levelsOut = [{ observers: 0, connected: 0, ...memMiB(before) }];
  for (const level of levels) {
    await openObservers(level - clients.length, rate, clients);
    await sleep(settleS * 1000);
    const t0 = clients.reduce((a, c) => a + c.telemetry, 0); const s0 = Date.now();
    const m = await mem();
    const rateOut = (clients.reduce((a, c) => a + c.telemetry, 0) - t0) / ((Date.now() - s0) / 1000) / clients.length;
    const connected = clients.filter((c) => c.ready && !c.closed).length;
    points.push({ observers: connected, ...m });
    levelsOut.push({ observers: level, connected, messages_per_s_each: round(rateOut, 1),
      streams_open: (await metrics()).streams_open, ...memMiB(m) });
    log(`  ${level}: ${connected} connected, RssAnon ${MiB(m.rss_anon)} MiB`);
  }
  const peak = points.at(-1);
  const bytesPerMessage = (() => { const t = clients.reduce((a, c) => a + c.telemetry, 0); return t ? Math.round(clients.reduce((a, c) => a + c.bytes, 0) / t) : null; })();
  const subscribedHz = clients.find((c) => c.rate !== null)?.rate ?? null;
  await closeAll(clients);
  await sleep(3000);
  const after = await mem();
  const after10 = (await sleep(5000), await mem());
  return {
    rate_hz: subscribedHz, bytes_per_message: bytesPerMessage, levels: levelsOut,
    bytes_per_observer: { rss: round(slope(points, 'rss')), rss_anon: round(slope(points, 'rss_anon')),
      private_dirty: round(slope(points, 'private_dirty')) },
    after_disconnect: { ...memMiB(after10), streams_open: (await metrics()).streams_open,
      rss_anon_above_before_mib: MiB(after10.rss_anon - before.rss_anon),
      share_returned_of_peak_growth: round((peak.rss_anon - after10.rss_anon) / (peak.rss_anon - before.rss_anon), 2),
      rss_anon_3s_after_mib: MiB(after.rss_anon) },
    _before: before, _after: after10,
  };
}

async function slowRound(n, seconds) {
  log(`${n} slow readers at the full rate for ${seconds} s`);
  const before = await mem(); const m0 = await metrics();
  const clients = await openObservers(n, 'full');
  const connected0 = clients.filter((c) => c.ready && !c.closed).length;
  for (const c of clients) c.ws.pause();  // stop reading: the socket is no longer read
  const series = [];
  const t0 = Date.now();
  while (Date.now() - t0 < seconds * 1000) {
    await sleep(2000);
    const m = memOnce(); const x = await metrics();
    series.push({ t_s: round((Date.now() - t0) / 1000, 1), rss_anon_mib: MiB(m.rss_anon), private_dirty_mib: MiB(m.private_dirty),
      dropped: x.dropped === null || m0.dropped === null ? null : x.dropped - m0.dropped, streams_open: x.streams_open });
  }
  const during = await mem(); const m1 = await metrics();
  const peak = Math.max(...series.map((s) => s.rss_anon_mib));
  // Growth over the second half of the window: ~0 when the queues are bounded.
  const half = series.filter((s) => s.t_s >= seconds / 2);
  const lateGrowth = half.length > 1 ? half.at(-1).rss_anon_mib - half[0].rss_anon_mib : null;
  const stillOpen = clients.filter((c) => !c.closed).length;
  for (const c of clients) c.ws.resume();
  await closeAll(clients);
  await sleep(5000);
  const after = await mem();
  return {
    slow_readers: n, connected: connected0, still_open_at_end: stillOpen, window_s: seconds,
    before: memMiB(before), end: memMiB(during), peak_rss_anon_mib: peak,
    rss_anon_growth_second_half_mib: round(lateGrowth, 2),
    bytes_per_slow_reader: { rss_anon: round((during.rss_anon - before.rss_anon) / n), private_dirty: round((during.private_dirty - before.private_dirty) / n) },
    server_dropped_messages: m1.dropped === null || m0.dropped === null ? null : m1.dropped - m0.dropped,
    series,
    after_disconnect: { ...memMiB(after), rss_anon_above_before_mib: MiB(after.rss_anon - before.rss_anon) },
  };
}

async function motionRound(velocity) {
  log(`a motion of the paper's path at ${velocity} m/s`);
  const robot = (await request('GET', '/api/v1/robot', { token: observerToken })).json;
  await request('DELETE', '/api/v1/lock', { token: operatorToken });
  const lock = await request('POST', '/api/v1/lock', { token: operatorToken, body: { lease_s: 600 } });
  if (lock.status !== 200) throw new Error(`lock: ${lock.status} ${lock.text}`);
  const before = await mem();
  const t0 = Date.now();
  const created = await request('POST', '/api/v1/motions', { token: operatorToken, body: { mode: 'high', waypoints: PAPER_PATH, velocity } });
  if (created.status !== 201) throw new Error(`motion: ${created.status} ${created.text}`);
  const id = created.json.id;
  const recordFile = path.join(opt['data-dir'], 'records', `${id}.csv`);
  const series = [];
  let info = created.json;
  let atStart = null;
  while (true) {
    const m = memOnce();
    info = (await request('GET', `/api/v1/motions/${id}`, { token: observerToken })).json;
    let size = 0; try { size = fs.statSync(recordFile).size; } catch { /* not yet */ }
    const s = { t_s: round((Date.now() - t0) / 1000, 1), status: info.status, progress: round(info.progress, 3),
      rss_anon: m.rss_anon, private_dirty: m.private_dirty, record_bytes: size };
    series.push(s);
    if (atStart === null && info.status === 'running') atStart = m;
    if (info.status !== 'queued' && info.status !== 'running') break;
    if (Date.now() - t0 > 900000) throw new Error('motion did not end in 15 min');
    await sleep(1000);
  }
  const end = await mem();
  let rows = 0;
  const rec = await request('GET', `/api/v1/motions/${id}/record.csv`, { token: observerToken,
    sink: (d) => { for (let i = d.indexOf(10); i >= 0; i = d.indexOf(10, i + 1)) rows++; } });
  await sleep(3000);
  const after = await mem();
  await request('DELETE', '/api/v1/lock', { token: operatorToken });
  const list = (await request('GET', '/api/v1/motions', { token: observerToken })).json;
  // The growth while running: least squares of RssAnon over time (the samples once running).
  const running = series.filter((s) => s.status === 'running');
  const fit = (key) => {
    if (running.length < 3) return null;
    const pts = running.map((s) => ({ observers: s.t_s, [key]: s[key] }));
    return slope(pts, key);
  };
  const summary = info.summary ?? {};
  const duration = summary.completion_time_s ?? info.planned_duration_s;
  const samples = rows - 1;  // rows of the record, header excluded (the approach and the motion)
  const recordBytesPerS = rec.bytes / (samples / 1000);
  const peak = Math.max(...series.map((s) => s.rss_anon));
  return {
    id, status: info.status, velocity_m_s: velocity, planned_duration_s: info.planned_duration_s,
    approach_duration_s: summary.approach_duration_s ?? null, completion_time_s: summary.completion_time_s ?? null,
    planned_samples: info.samples ?? null, record_rows: samples, record_bytes: rec.bytes,
    record_complete: rec.headers['x-record-complete'] ?? null,
    record_bytes_per_row: round(rec.bytes / samples, 1),
    record_bytes_per_s_of_motion: round(recordBytesPerS),
    record_bytes_per_hour_extrapolated: round(recordBytesPerS * 3600),
    memory: {
      before: memMiB(before), at_start: atStart ? memMiB(atStart) : null, end: memMiB(end), after_3s: memMiB(after),
      peak_rss_anon_mib: MiB(peak),
      jump_at_start_bytes: atStart ? atStart.rss_anon - before.rss_anon : null,
      jump_at_start_bytes_per_s_of_motion: atStart && duration ? round((atStart.rss_anon - before.rss_anon) / duration) : null,
      rss_anon_growth_bytes_per_s_while_running: round(fit('rss_anon')),
      private_dirty_growth_bytes_per_s_while_running: round(fit('private_dirty')),
      peak_growth_bytes_per_s_of_motion: duration ? round((peak - before.rss_anon) / duration) : null,
      rss_anon_kept_after_bytes: after.rss_anon - before.rss_anon,
    },
    request_bounds: { max_duration_s: robot?.request_bounds?.max_duration_s ?? null },
    motions_listed: list?.motions?.length ?? null,
    series: series.filter((_, i) => i % 5 === 0 || i === series.length - 1).map((s) => ({ t_s: s.t_s, status: s.status,
      progress: s.progress, rss_anon_mib: MiB(s.rss_anon), record_mib: MiB(s.record_bytes) })),
  };
}

const out = { server_pid: pid, idle: null };
await sleep(1000);
out.idle = memMiB(await mem());
out.idle.threads = memOnce().threads;
for (const rate of ['default', 'full']) {
  if (!phases.has(rate)) continue;
  // Twice on the same server: memory that a connect/disconnect cycle keeps would add up in the
  // second round; memory the allocator keeps for reuse would not.
  const first = await observerRound(rate);
  const second = await observerRound(rate);
  out.observers = { first, second,
    leak_check: { rss_anon_after_round_1_mib: MiB(first._after.rss_anon), after_round_2_mib: MiB(second._after.rss_anon),
      round_2_minus_round_1_mib: MiB(second._after.rss_anon - first._after.rss_anon) } };
  for (const r of [first, second]) { delete r._before; delete r._after; }
}
if (phases.has('slow')) out.slow_readers = await slowRound(Number(opt.slow), Number(opt['slow-s']));
if (phases.has('motion')) {
  // Twice: what the second keeps above the first is what a motion leaves behind.
  out.motion = await motionRound(Number(opt['motion-velocity']));
  out.motion_again = await motionRound(Number(opt['motion-velocity']));
  delete out.motion_again.series;
}
out.final = memMiB(await mem());
console.log(JSON.stringify(out));
process.exit(0);
