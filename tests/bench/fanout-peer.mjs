// The peer of scripts/bench-fanout.sh: a Node.js `ws` bridge (what rosbridge and most web
// robot consoles amount to) broadcasting telerobotd's telemetry shape over TLS. Every control
// cycle becomes a sample (copied from a real telerobotd message, with its own cycle and t),
// and every flush interval the batch goes to every client as
// {"type":"telemetry","seq":N,"samples":[...]}: the samples serialised once per batch, the
// per-client seq spliced in front, a send-buffer limit per client with `dropped` announced, as
// telerobotd does. It answers `subscribe` like telerobotd, at the full rate only.
// --serialise per-client instead builds each client's message with JSON.stringify of the whole
// object, seq included, as rosbridge and most hand-written bridges do.
//
//   node tests/bench/fanout-peer.mjs --cert FILE --key FILE --template FILE
//        [--control-rate-hz 1000] [--flush-interval-s 0.01] [--send-buffer-limit 262144]
//        [--serialise shared|per-client]
//   prints "listening on https://127.0.0.1:PORT" when ready; runs until killed.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import https from 'node:https';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const { WebSocketServer } = createRequire(path.join(root, 'tests/integration/package.json'))('ws');

const { values: opt } = parseArgs({
  options: {
    cert: { type: 'string' }, key: { type: 'string' }, template: { type: 'string' },
    'control-rate-hz': { type: 'string', default: '1000' }, 'flush-interval-s': { type: 'string', default: '0.01' },
    'send-buffer-limit': { type: 'string', default: '262144' }, serialise: { type: 'string', default: 'shared' },
  },
});
const rateHz = Number(opt['control-rate-hz']);
const perMessage = Math.max(1, Math.round(Number(opt['flush-interval-s']) * rateHz));
const limit = Number(opt['send-buffer-limit']);
const perClient = opt.serialise === 'per-client';
const template = JSON.parse(fs.readFileSync(opt.template, 'utf8')).samples[0];

const server = https.createServer({ cert: fs.readFileSync(opt.cert), key: fs.readFileSync(opt.key) });
const wss = new WebSocketServer({ server, perMessageDeflate: false, path: '/api/v1/stream' });
const clients = new Set();
wss.on('connection', (ws) => {
  const c = { ws, seq: 0, dropped: 0 };
  clients.add(c);
  ws.on('message', (data) => {
    let m;
    try { m = JSON.parse(data); } catch { return; }
    if (m.type === 'subscribe') ws.send(JSON.stringify({ type: 'subscribed', rate_hz: rateHz }));
  });
  ws.on('close', () => clients.delete(c));
  ws.on('error', () => {});
  ws.send(JSON.stringify({ type: 'hello', rate_hz: rateHz, control_rate_hz: rateHz }));
});

let cycle = 0;
function broadcast() {
  const samples = [];
  for (let i = 0; i < perMessage; i++, cycle++) samples.push({ ...template, cycle, t: cycle / rateHz });
  const body = perClient ? null : JSON.stringify(samples);
  for (const c of clients) {
    if (c.ws.readyState !== 1) continue;
    if (c.ws.bufferedAmount > limit) { c.dropped++; continue; }
    if (c.dropped) { c.ws.send(`{"type":"dropped","count":${c.dropped}}`); c.dropped = 0; }
    if (perClient) c.ws.send(JSON.stringify({ type: 'telemetry', seq: ++c.seq, samples }));
    else c.ws.send(`{"type":"telemetry","seq":${++c.seq},"samples":${body}}`);
  }
}

// One message per flush interval on average: a late timer catches up with the batches due.
const t0 = process.hrtime.bigint();
const periodNs = (BigInt(perMessage) * 1000000000n) / BigInt(rateHz);
let sent = 0n;
function tick() {
  const due = (process.hrtime.bigint() - t0) / periodNs;
  for (; sent < due; sent++) broadcast();
  const next = Number(t0 + (sent + 1n) * periodNs - process.hrtime.bigint()) / 1e6;
  setTimeout(tick, Math.max(0, next));
}
server.listen(0, '127.0.0.1', () => {
  console.log(`listening on https://127.0.0.1:${server.address().port}`);
  tick();
});
