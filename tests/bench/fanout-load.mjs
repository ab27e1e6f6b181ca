// The observers of scripts/bench-fanout.sh: N WebSocket clients in one Node process, each
// subscribed at the full rate, checking every telemetry message's seq (no gaps) and the
// cycles of its samples (consecutive at the full rate), and counting `dropped`. The server
// process's CPU (utime + stime of /proc/PID/stat) is read at the start and end of the
// counting window, so CPU and messages cover exactly the same span.
//
//   node tests/bench/fanout-load.mjs --port P --n N --seconds S --pid PID [--token T] [--ca FILE]
//        [--metrics] [--rate-hz R]
//   → one JSON line: {"connected","window_s","delivered","messages_per_s","server_cpu_s",
//      "cpu_us_per_message","seq_gaps","cycle_gaps","dropped","bytes_per_message",
//      "deadline_misses","load_client_cpu_pct"}
//
// The client is kept light: a telemetry message is not JSON-parsed, only its seq and its
// "cycle": fields are scanned from the raw bytes.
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
    port: { type: 'string' }, n: { type: 'string' }, seconds: { type: 'string' }, pid: { type: 'string' },
    token: { type: 'string', default: '' }, ca: { type: 'string' }, metrics: { type: 'boolean', default: false },
    'rate-hz': { type: 'string' }, 'connect-timeout-s': { type: 'string', default: '30' },
  },
});
const N = Number(opt.n);
const seconds = Number(opt.seconds);
const pid = Number(opt.pid);
const port = Number(opt.port);
const ca = opt.ca ? fs.readFileSync(opt.ca) : undefined;
const headers = opt.token ? { authorization: `Bearer ${opt.token}` } : {};
const clkTck = 100;  // USER_HZ: what /proc/PID/stat counts in on Linux
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function serverCpuS() {
  const stat = fs.readFileSync(`/proc/${pid}/stat`, 'utf8');
  const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');  // fields from 3 (state) on
  return (Number(f[11]) + Number(f[12])) / clkTck;  // utime (14) + stime (15)
}

function deadlineMisses() {
  return new Promise((resolve) => {
    const req = https.get({ host: '127.0.0.1', port, path: '/metrics', headers, ca, agent: false }, (res) => {
      let body = '';
      res.on('data', (d) => { body += d; });
      res.on('end', () => {
        const m = body.match(/^telerobot_control_deadline_misses_total (\d+)/m);
        resolve(m ? Number(m[1]) : null);
      });
    });
    req.on('error', () => resolve(null));
  });
}

const TELEMETRY = Buffer.from('{"type":"telemetry","seq":');
const CYCLE = Buffer.from('"cycle":');
function readUint(buf, at) {
  let v = 0;
  for (let c = buf[at]; c >= 48 && c <= 57; c = buf[++at]) v = v * 10 + (c - 48);
  return v;
}

let counting = false;
let rateHz = opt['rate-hz'] ? Number(opt['rate-hz']) : null;
const clients = [];
function onMessage(c, data) {
  if (data.length > TELEMETRY.length && data.compare(TELEMETRY, 0, TELEMETRY.length, 0, TELEMETRY.length) === 0) {
    const seq = readUint(data, TELEMETRY.length);
    if (counting) {
      c.delivered++;
      c.bytes += data.length;
      if (c.seq !== null && seq !== c.seq + 1) c.seqGaps++;
    }
    c.seq = seq;
    for (let at = data.indexOf(CYCLE); at >= 0; at = data.indexOf(CYCLE, at + CYCLE.length)) {
      const cycle = readUint(data, at + CYCLE.length);
      if (counting && c.cycle !== null && cycle !== c.cycle + 1) c.cycleGaps++;
      c.cycle = cycle;
    }
    c.ready = true;
    return;
  }
  const m = JSON.parse(data);
  if (m.type === 'hello') {
    rateHz ??= m.control_rate_hz;
    c.ws.send(JSON.stringify({ type: 'subscribe', rate_hz: rateHz }));
  } else if (m.type === 'subscribed') {
    c.rate = m.rate_hz;
  } else if (m.type === 'dropped') {
    if (counting) c.dropped += m.count;
    c.cycle = null;  // what follows a drop is not contiguous, and the drop is counted
  }
}

for (let i = 0; i < N; i++) {
  const c = { ws: null, open: false, ready: false, closed: false, seq: null, cycle: null, rate: null,
    delivered: 0, bytes: 0, seqGaps: 0, cycleGaps: 0, dropped: 0 };
  c.ws = new WebSocket(`wss://127.0.0.1:${port}/api/v1/stream`, { headers, ca, perMessageDeflate: false });
  c.ws.on('open', () => { c.open = true; });
  c.ws.on('message', (data) => onMessage(c, data));
  c.ws.on('error', () => {});
  c.ws.on('close', () => { c.closed = true; });
  clients.push(c);
  if (i % 20 === 19) await sleep(20);  // connect in small bursts, not 200 handshakes at once
}

const deadline = Date.now() + Number(opt['connect-timeout-s']) * 1000;
while (clients.some((c) => !c.ready) && Date.now() < deadline) await sleep(100);
await sleep(1000);  // every client has received telemetry; let the queues settle

const misses0 = opt.metrics ? await deadlineMisses() : null;
const self0 = process.cpuUsage();
const cpu0 = serverCpuS();
const t0 = process.hrtime.bigint();
counting = true;
await sleep(seconds * 1000);
counting = false;
const cpu1 = serverCpuS();
const t1 = process.hrtime.bigint();
const self1 = process.cpuUsage(self0);
const misses1 = opt.metrics ? await deadlineMisses() : null;

const windowS = Number(t1 - t0) / 1e9;
const sum = (k) => clients.reduce((a, c) => a + c[k], 0);
const delivered = sum('delivered');
const cpuS = cpu1 - cpu0;
const round = (x, d = 2) => Math.round(x * 10 ** d) / 10 ** d;
console.log(JSON.stringify({
  connected: clients.filter((c) => c.ready && !c.closed).length,
  rate_hz: clients.find((c) => c.rate !== null)?.rate ?? rateHz,
  window_s: round(windowS, 3),
  delivered,
  messages_per_s: round(delivered / windowS, 1),
  bytes_per_message: delivered ? Math.round(sum('bytes') / delivered) : 0,
  server_cpu_s: round(cpuS, 2),
  server_cpu_pct: round((cpuS / windowS) * 100, 1),
  cpu_us_per_message: delivered ? round((cpuS * 1e6) / delivered, 2) : null,
  seq_gaps: sum('seqGaps'),
  cycle_gaps: sum('cycleGaps'),
  dropped: sum('dropped'),
  deadline_misses: opt.metrics && misses0 !== null && misses1 !== null ? misses1 - misses0 : null,
  load_client_cpu_pct: round(((self1.user + self1.system) / 1e4) / windowS, 1),
}));
for (const c of clients) c.ws.terminate();
process.exit(0);
