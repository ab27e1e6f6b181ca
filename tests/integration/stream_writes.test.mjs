// How the stream's messages reach the wire (issue 9): telemetry is written straight into the
// connection's TLS records (server/src/cipher_sink.cpp), Beast's own frames (pongs) and the
// other messages through Beast, all in one order. These check what a client would see go
// wrong if that order broke: a frame cut by another, a record out of sequence (the client's
// TLS fails), a pong lost; and that a client which stops reading cannot pile up memory.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, api, openStream, TOKENS, sleep, memoryOf, SOURCE_DIR } from './lib/server.mjs';

let s;
// 0.1 s flush windows: at the full rate a message carries 100 samples, about 25 KB, more
// than one TLS record (16 KB).
before(async () => { s = await startServer({ config: { stream: { flush_interval_s: 0.1 } } }); });
after(async () => { assert.equal(await s.stop(), 0); });

const telemetry = (c) => c.messages.filter((m) => m.type === 'telemetry');

function continuity(msgs) {
  let seqGaps = 0; let cycleGaps = 0;
  for (let i = 0; i < msgs.length; i++) {
    if (i > 0 && msgs[i].seq !== msgs[i - 1].seq + 1) seqGaps++;
    for (let k = 0; k < msgs[i].samples.length; k++) {
      const prev = k > 0 ? msgs[i].samples[k - 1] : (i > 0 ? msgs[i - 1].samples.at(-1) : null);
      if (prev && msgs[i].samples[k].cycle !== prev.cycle + 1) cycleGaps++;
    }
  }
  return { seqGaps, cycleGaps };
}

// Open streams, and open connections (the one asking included).
async function open() {
  const m = await api(s, 'GET', '/metrics', { token: TOKENS.observer });
  const gauge = (name) => Number(m.body.match(new RegExp(`^${name} (\\d+)$`, 'm'))[1]);
  return { streams: gauge('telerobot_streams_open'), connections: gauge('telerobot_connections_open') };
}

test('telemetry of several TLS records each, with pongs answered between them, arrives whole and in order', async () => {
  const c = openStream(s, { token: TOKENS.observer });
  const sizes = [];
  const pongs = [];
  let error = null;
  c.ws.on('message', (d) => sizes.push(d.length));
  c.ws.on('pong', (d) => pongs.push(d.toString()));
  c.ws.on('error', (e) => { error = e; });
  await c.opened;
  c.send({ type: 'subscribe', rate_hz: 1000 });
  await c.waitFor((m) => m.type === 'subscribed');
  await sleep(300);
  const start = telemetry(c).length;
  // 300 pings over 3 s: Beast answers each while telemetry is being written.
  for (let i = 0; i < 300; i++) {
    c.ws.ping(`ping ${i}`);
    if (i % 10 === 9) await sleep(100);
  }
  await sleep(500);
  const msgs = telemetry(c).slice(start);
  const big = sizes.filter((n) => n > 16384).length;
  const f = continuity(msgs);
  console.log(`${msgs.length} telemetry messages (${big} over 16 KB, largest ${Math.max(...sizes)} B), seq gaps ${f.seqGaps}, cycle gaps ${f.cycleGaps}; ${pongs.length} pongs`);
  assert.equal(error, null, `the client's TLS or WebSocket layer failed: ${error}`);
  assert.equal(c.ws.readyState, c.ws.OPEN);
  assert.ok(msgs.length >= 25, `about 10 messages a second for 3.5 s, got ${msgs.length}`);
  assert.ok(big >= msgs.length - 2, `the messages are over one record: ${big} of ${msgs.length}`);
  assert.equal(f.seqGaps, 0);
  assert.equal(f.cycleGaps, 0);
  assert.deepEqual(pongs, Array.from({ length: 300 }, (_, i) => `ping ${i}`), 'every ping answered once, in order');
  c.close();
});

test('a client that stops reading and floods pings is closed once its pongs pile up; a fast observer keeps every message', async () => {
  const fast = openStream(s, { token: TOKENS.observer });
  const flood = openStream(s, { token: TOKENS.observer });
  await Promise.all([fast.opened, flood.opened]);
  flood.ws.on('error', () => {});  // its writes fail once the server has closed it
  fast.send({ type: 'subscribe', rate_hz: 1000 });
  await fast.waitFor((m) => m.type === 'subscribed');
  await sleep(300);
  const was = await open();
  const fastStart = telemetry(fast).length;
  const closed = new Promise((resolve) => flood.ws.once('close', resolve));
  flood.ws._socket.pause();  // reads nothing from here on: its pongs stay with the server
  const payload = Buffer.alloc(125, 0x61);
  let sent = 0;
  let now = was;
  const deadline = Date.now() + 30000;
  // Up to 40 MB of pings, a few MB at a time, until the server has closed the stream.
  while (Date.now() < deadline && now.streams >= was.streams && sent < 300000) {
    for (let i = 0; i < 20000 && flood.ws.readyState === flood.ws.OPEN; i++) flood.ws.ping(payload);
    sent += 20000;
    await sleep(500);
    now = await open();
  }
  const rss = memoryOf(s.proc.pid);
  // What the server sent before it gave up can still be read; then the connection ends (the
  // server holds nothing of it any more: its socket is closed).
  flood.ws._socket.resume();
  const ended = await Promise.race([closed.then(() => true), sleep(10000).then(() => false)]);
  const end = await open();
  const f = continuity(telemetry(fast).slice(fastStart));
  console.log(`streams open ${was.streams} -> ${now.streams}, connections ${was.connections} -> ${end.connections} after ${sent} pings; the flooding client saw its connection end: ${ended}; fast observer: seq gaps ${f.seqGaps}, cycle gaps ${f.cycleGaps}; server RSS ${JSON.stringify(rss)}`);
  assert.equal(now.streams, was.streams - 1, 'the flooding client\'s stream was closed');
  assert.equal(end.connections, was.connections - 1, 'and the server holds nothing of its connection');
  assert.ok(ended, 'the flooding client sees its connection end');
  assert.equal(f.seqGaps, 0);
  assert.equal(f.cycleGaps, 0);
  assert.ok(!fast.messages.some((m) => m.type === 'dropped'));
  assert.equal(fast.ws.readyState, fast.ws.OPEN);
  const health = await api(s, 'GET', '/api/v1/health');
  assert.equal(health.status, 200);
  fast.close();
});

// Batched sends (server/src/send_batch.hpp): a flush's telemetry for many streams goes to the
// kernel through io_uring, many sends in one system call. What a client sees must not change.
async function counters(server) {
  const m = await api(server, 'GET', '/metrics', { token: TOKENS.observer });
  const value = (name) => Number(m.body.match(new RegExp(`^${name} (\\d+)$`, 'm'))[1]);
  return { batches: value('telerobot_stream_send_batches_total'), sends: value('telerobot_stream_batched_sends_total'),
    sent: value('telerobot_stream_messages_sent_total') };
}

async function fanOut(server, n, seconds) {
  const clients = Array.from({ length: n }, () => openStream(server, { token: TOKENS.observer }));
  await Promise.all(clients.map((c) => c.opened));
  for (const c of clients) c.send({ type: 'subscribe', rate_hz: 1000 });
  await Promise.all(clients.map((c) => c.waitFor((m) => m.type === 'subscribed')));
  await sleep(300);
  const before = await counters(server);
  const starts = clients.map((c) => telemetry(c).length);
  await sleep(seconds * 1000);
  const after = await counters(server);
  const runs = clients.map((c, i) => continuity(telemetry(c).slice(starts[i])));
  const got = clients.map((c, i) => telemetry(c).length - starts[i]);
  for (const c of clients) c.close();
  return { before, after, runs, got };
}

test('the telemetry of 30 streams goes to the kernel many sends to a system call, and each stream still gets every message', async () => {
  assert.match(s.stderr(), /telemetry sends: through io_uring/, 'the log says how telemetry is sent');
  const { before, after, runs, got } = await fanOut(s, 30, 2);
  const batches = after.batches - before.batches;
  const sends = after.sends - before.sends;
  console.log(`30 streams, 2 s: ${sends} sends in ${batches} system calls (${(sends / batches).toFixed(1)} each); messages ${Math.min(...got)}..${Math.max(...got)} per stream`);
  assert.ok(batches > 0, 'batched sends were used');
  // A flush of 30 streams (each message two TLS records, the first batched) in a few submits.
  assert.ok(sends / batches >= 5, `${sends} sends in ${batches} system calls`);
  for (const [i, f] of runs.entries()) {
    assert.equal(f.seqGaps, 0, `stream ${i}: seq gaps`);
    assert.equal(f.cycleGaps, 0, `stream ${i}: cycle gaps`);
    assert.ok(got[i] >= 15, `stream ${i}: about 10 messages a second, got ${got[i]}`);
  }
});

// A server whose every telemetry send is its own system call (what its log says first): 10
// streams at the full rate still get every message.
async function expectDirectSends(options, logSays) {
  const t = await startServer({ config: { stream: { flush_interval_s: 0.1, ...options.stream } }, wrap: options.wrap });
  try {
    assert.match(t.stderr(), logSays);
    const { before, after, runs, got } = await fanOut(t, 10, 1.5);
    assert.equal(after.batches - before.batches, 0);
    assert.equal(after.sends - before.sends, 0);
    assert.ok(after.sent - before.sent >= 100, `messages were sent: ${after.sent - before.sent}`);
    for (const [i, f] of runs.entries()) {
      assert.equal(f.seqGaps + f.cycleGaps, 0, `stream ${i}: gaps`);
      assert.ok(got[i] >= 10, `stream ${i}: got ${got[i]}`);
    }
  } finally {
    assert.equal(await t.stop(), 0);
  }
}

test('with stream.batched_sends false every send is its own system call, and the streams get the same', async () => {
  await expectDirectSends({ stream: { batched_sends: false } },
    /telemetry sends: one system call each \(turned off \(stream\.batched_sends\)\)/);
});

// Where io_uring is refused (a container's seccomp profile: Docker's default answers EPERM; or
// kernel.io_uring_disabled), telemetry goes one send() each, and the streams get the same.
// tests/tools/deny_syscall.c refuses the calls as such a profile does.
const DENY = process.env.TELEROBOT_DENY_SYSCALL ?? path.join(SOURCE_DIR, 'build/tests/telerobot-test-deny-syscall');

test('where io_uring cannot be set up (seccomp refuses it), the log says so and every send is its own system call', async () => {
  assert.ok(fs.existsSync(DENY), `${DENY} is built with the tests`);
  await expectDirectSends({ wrap: () => [DENY, 'io_uring_setup', 'EPERM'] },
    /telemetry sends: one system call each \(io_uring is not available: Operation not permitted\)/);
});

test('where io_uring is set up but its sends are refused, the first flush falls back to send() with nothing lost, and no stream fails', async () => {
  assert.ok(fs.existsSync(DENY), `${DENY} is built with the tests`);
  const t = await startServer({ config: { stream: { flush_interval_s: 0.1 } }, wrap: () => [DENY, 'io_uring_enter', 'EPERM'] });
  try {
    assert.match(t.stderr(), /telemetry sends: through io_uring/, 'set up as usual');
    const streams = Array.from({ length: 10 }, () => openStream(t, { token: TOKENS.observer }));
    await Promise.all(streams.map((c) => c.opened));
    for (const c of streams) c.send({ type: 'subscribe', rate_hz: 1000 });
    await Promise.all(streams.map((c) => c.waitFor((m) => m.type === 'subscribed')));
    // The first batch is refused and its sends are made directly; later ones go direct at once.
    await Promise.all(streams.map((c) => c.waitFor((m) => m.type === 'telemetry')));
    const fellBack = /io_uring sends: submitted 0 of \d+ \(Operation not permitted\), 0 completed; sending one system call each from now on/;
    for (const t0 = Date.now(); !fellBack.test(t.stderr()) && Date.now() - t0 < 3000;) await sleep(20);
    assert.match(t.stderr(), fellBack);
    const before = await counters(t);
    const starts = streams.map((c) => telemetry(c).length);
    await sleep(1500);
    const after = await counters(t);
    assert.equal(after.batches - before.batches, 0, 'the batch is not tried again');
    assert.ok(after.sent - before.sent >= 100, `messages were sent: ${after.sent - before.sent}`);
    for (const [i, c] of streams.entries()) {
      const all = telemetry(c);
      assert.equal(all[0].seq, 1, `stream ${i}: its first message arrived (seq 1)`);
      assert.equal(continuity(all).seqGaps, 0, `stream ${i}: a message lost (seq gap) from its first on`);
      assert.equal(continuity(all.slice(starts[i])).cycleGaps, 0, `stream ${i}: cycle gaps at the full rate`);
      assert.ok(all.length - starts[i] >= 10, `stream ${i}: got ${all.length - starts[i]}`);
      assert.equal(c.ws.readyState, 1, `stream ${i} is still open`);
    }
    for (const c of streams) c.close();
  } finally {
    assert.equal(await t.stop(), 0);
  }
});
