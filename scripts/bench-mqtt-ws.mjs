// The WebSocket side of scripts/bench-mqtt.sh: N observers of telerobotd's own stream at 50 Hz,
// each checking its telemetry seq (the stream's seq has no gaps; the server says `dropped` when
// it had to drop for a slow reader).
//   node scripts/bench-mqtt-ws.mjs PORT TOKEN N SECONDS   → {"observers","seconds","connected","received","lost","dropped"}
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const WebSocket = createRequire(path.join(root, 'tests/integration/package.json'))('ws');
const [port, token, n, seconds] = process.argv.slice(2);
const N = Number(n);
const clients = [];
let counting = false;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
for (let i = 0; i < N; i++) {
  const c = { received: 0, lost: 0, dropped: 0, last: null, open: false };
  c.ws = new WebSocket(`wss://127.0.0.1:${port}/api/v1/stream`, { headers: { authorization: `Bearer ${token}` }, rejectUnauthorized: false });
  c.ws.on('open', () => { c.open = true; c.ws.send(JSON.stringify({ type: 'subscribe', rate_hz: 50 })); });
  c.ws.on('message', (data) => {
    const m = JSON.parse(data);
    if (m.type === 'dropped') { if (counting) c.dropped += m.count; return; }
    if (m.type !== 'telemetry') return;
    if (counting) {
      c.received++;
      if (c.last !== null && m.seq > c.last + 1) c.lost += m.seq - c.last - 1;
    }
    c.last = m.seq;
  });
  c.ws.on('error', () => {});
  clients.push(c);
}
// A fixed 3 s to connect and subscribe, so that the counting window is known to the script.
await sleep(3000);
counting = true;
await sleep(Number(seconds) * 1000);
counting = false;
const sum = (k) => clients.reduce((a, c) => a + c[k], 0);
console.log(JSON.stringify({ observers: N, seconds: Number(seconds), connected: clients.filter((c) => c.open).length,
  received: sum('received'), lost: sum('lost'), dropped: sum('dropped') }));
for (const c of clients) c.ws.terminate();
process.exit(0);
