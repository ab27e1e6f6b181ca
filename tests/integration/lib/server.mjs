// Starts a real telerobotd on an ephemeral port with a temporary data dir and config.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import https from 'node:https';
import { connect as tlsConnect } from 'node:tls';
import { once } from 'node:events';
import WebSocket from 'ws';
import { fileURLToPath } from 'node:url';

export const SOURCE_DIR = process.env.TELEROBOT_SOURCE_DIR ?? path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../../..');
export const TELEROBOTD = process.env.TELEROBOTD ?? path.join(SOURCE_DIR, 'build/bin/telerobotd');
export const TELEROBOTCTL = process.env.TELEROBOTCTL ?? path.join(SOURCE_DIR, 'build/bin/telerobotctl');

export const TOKENS = {
  operator: 'op-token-0123456789abcdef',
  observer: 'ob-token-0123456789abcdef',
  alice: 'alice-token-0123456789abcdef',
  bob: 'bob-token-0123456789abcdef',
};

function deepMerge(a, b) {
  for (const [k, v] of Object.entries(b ?? {})) {
    if (v && typeof v === 'object' && !Array.isArray(v)) a[k] = deepMerge(a[k] ?? {}, v);
    else a[k] = v;
  }
  return a;
}

// `dir`: start on the config and data of an earlier server (stopped with {keep: true}).
// `wrap(dataDir)`: a command that execs telerobotd, given as its arguments (records.test.mjs
// runs it in a mount namespace of its own).
export async function startServer({ config = {}, env = {}, dir: reuse, wrap } = {}) {
  const dir = reuse ?? fs.mkdtempSync(path.join(os.tmpdir(), 'telerobot-it-'));
  fs.mkdirSync(path.join(dir, 'config'), { recursive: true });
  const tokenFile = path.join(dir, 'tokens.json');
  fs.writeFileSync(tokenFile, JSON.stringify({
    tokens: [
      { identity: 'alice', role: 'operator', token: TOKENS.alice },
      { identity: 'bob', role: 'operator', token: TOKENS.bob },
    ],
  }));
  const base = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'config/telerobot.json'), 'utf8'));
  deepMerge(base, {
    paths: { robot_config: path.join(SOURCE_DIR, 'config/robot.json'), web_root: path.join(SOURCE_DIR, 'web') },
    auth: { token_file: tokenFile },
    realtime: { priority: 0 },
  });
  deepMerge(base, config);
  const configFile = path.join(dir, 'config', 'telerobot.json');
  fs.writeFileSync(configFile, JSON.stringify(base, null, 2));
  const dataDir = path.join(dir, 'data');
  const argv = [TELEROBOTD, '--config', configFile, '--port', '0', '--data-dir', dataDir];
  const command = wrap ? [...wrap(dataDir), ...argv] : argv;
  const proc = spawn(command[0], command.slice(1), {
    env: { ...process.env, TELEROBOT_OPERATOR_TOKEN: TOKENS.operator, TELEROBOT_OBSERVER_TOKEN: TOKENS.observer, ...env },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let stdout = '';
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  // Sanitizer runs keep every server's log (a report goes to stderr): TELEROBOT_SERVER_LOG.
  if (process.env.TELEROBOT_SERVER_LOG) proc.stderr.on('data', (d) => fs.appendFileSync(process.env.TELEROBOT_SERVER_LOG, d));
  const ready = new Promise((resolve, reject) => {
    proc.stdout.on('data', (d) => {
      stdout += d;
      const m = stdout.match(/^listening on (https:\/\/[^\s]+)$/m);
      if (m && /^ca: .*$/m.test(stdout)) resolve(m[1]);
    });
    proc.on('exit', (code) => reject(new Error(`telerobotd exited ${code}: ${stderr}`)));
    // unref: a pending start timer must not keep the test process alive after the suite.
    setTimeout(() => reject(new Error(`telerobotd did not start: ${stdout} ${stderr}`)), 20000).unref();
  });
  const url = await ready;
  const caPath = stdout.match(/^ca: (.*)$/m)[1];
  const ca = fs.readFileSync(caPath);
  const port = Number(new URL(url).port);
  const server = {
    url, port, ca, caPath, dir, dataDir, proc,
    stdout: () => stdout, stderr: () => stderr,
    // SIGTERM; resolves the exit code (null when killed by a signal). `keep` leaves the
    // directory for a restart.
    async stop({ keep = false } = {}) {
      let code = proc.exitCode;
      if (code === null && proc.signalCode === null) {
        proc.kill('SIGTERM');
        [code] = await once(proc, 'exit');
      }
      if (!keep) fs.rmSync(dir, { recursive: true, force: true });
      return code;
    },
  };
  return server;
}

// One HTTPS request; resolves {status, headers, body, json}.
export function api(server, method, p, { token, body, headers = {}, raw, timeoutMs } = {}) {
  return new Promise((resolve, reject) => {
    const h = { ...headers };
    if (token) h.authorization = `Bearer ${token}`;
    let data;
    if (raw !== undefined) data = Buffer.from(raw);
    else if (body !== undefined) data = Buffer.from(JSON.stringify(body));
    if (data) { h['content-type'] ??= 'application/json'; h['content-length'] = data.length; }
    const req = https.request({ host: '127.0.0.1', port: server.port, method, path: p, headers: h, ca: server.ca, agent: false }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('error', reject);  // the connection closed in the middle of the answer
      res.on('aborted', () => reject(new Error(`${method} ${p}: the answer was cut off`)));
      res.on('end', () => {
        const text = Buffer.concat(chunks).toString('utf8');
        let json;
        try { json = JSON.parse(text); } catch { json = undefined; }
        resolve({ status: res.statusCode, headers: res.headers, body: text, json });
      });
    });
    req.on('error', reject);
    if (timeoutMs) req.setTimeout(timeoutMs, () => req.destroy(new Error(`${method} ${p}: no answer within ${timeoutMs} ms`)));
    if (data) req.write(data);
    req.end();
  });
}

// A stream client that records every message it receives.
export function openStream(server, { token, cookie, origin, rate } = {}) {
  const headers = {};
  if (token) headers.authorization = `Bearer ${token}`;
  if (cookie) headers.cookie = cookie;
  const ws = new WebSocket(`wss://127.0.0.1:${server.port}/api/v1/stream`, { ca: server.ca, headers, origin, maxPayload: 64 * 1024 * 1024 });
  const messages = [];
  const waiters = [];
  ws.on('message', (data) => {
    const m = JSON.parse(data.toString());
    messages.push(m);
    for (const w of [...waiters]) if (w.pred(m)) { waiters.splice(waiters.indexOf(w), 1); w.resolve(m); }
  });
  const opened = new Promise((resolve, reject) => {
    ws.once('open', resolve);
    ws.once('unexpected-response', (_req, res) => {
      let body = '';
      res.on('data', (d) => { body += d; });
      res.on('end', () => reject(Object.assign(new Error(`upgrade refused: ${res.statusCode}`), { status: res.statusCode, body })));
    });
    ws.once('error', reject);
  });
  return {
    ws, messages, opened,
    send: (m) => ws.send(JSON.stringify(m)),
    waitFor(pred, timeoutMs = 10000) {
      const found = messages.find(pred);
      if (found) return Promise.resolve(found);
      return new Promise((resolve, reject) => {
        const w = { pred, resolve };
        waiters.push(w);
        setTimeout(() => { const i = waiters.indexOf(w); if (i >= 0) { waiters.splice(i, 1); reject(new Error('timed out waiting for a stream message')); } }, timeoutMs);
      });
    },
    close: () => ws.close(),
  };
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export const PAPER_PATH = [[0.227, 0.034, 0.360], [0.318, 0.067, 0.255], [0.280, -0.100, 0.300], [0.227, 0.034, 0.360]];

// Sends `bytes` (a Buffer or string, any bytes) over a fresh TLS connection and resolves
// with what the server wrote back: its first complete response, or whatever came before it
// closed or `timeoutMs` passed.
export function rawTls(server, bytes, { timeoutMs = 3000 } = {}) {
  return new Promise((resolve) => {
    const chunks = [];
    const c = tlsConnect({ host: '127.0.0.1', port: server.port, ca: server.ca, servername: 'localhost' });
    const done = () => { clearTimeout(timer); c.destroy(); resolve(Buffer.concat(chunks)); };
    const timer = setTimeout(done, timeoutMs);
    c.once('secureConnect', () => c.write(Buffer.from(bytes)));
    c.on('data', (d) => {
      chunks.push(d);
      const got = Buffer.concat(chunks);
      const end = got.indexOf('\r\n\r\n');
      const length = got.subarray(0, Math.max(0, end)).toString('latin1').match(/^content-length: *(\d+)/im);
      if (end >= 0 && length && got.length >= end + 4 + Number(length[1])) done();
    });
    c.once('close', done);
    c.once('error', done);
  });
}

// Status and JSON body of the first HTTP response in `raw` (a Buffer from rawTls).
export function parseRawResponse(raw) {
  const text = raw.toString('latin1');
  const m = text.match(/^HTTP\/1\.1 (\d{3})/);
  const at = text.indexOf('\r\n\r\n');
  let json;
  if (at >= 0) { try { json = JSON.parse(raw.subarray(at + 4).toString('utf8')); } catch { json = undefined; } }
  return { status: m ? Number(m[1]) : null, json, raw };
}

// Peak and current resident memory of a process, bytes (Linux /proc).
export function memoryOf(pid) {
  const status = fs.readFileSync(`/proc/${pid}/status`, 'utf8');
  const kb = (k) => Number(status.match(new RegExp(`^${k}:\\s+(\\d+) kB`, 'm'))[1]) * 1024;
  return { peak: kb('VmHWM'), rss: kb('VmRSS') };
}

// A reachable high-level request of `n` waypoints near the paper's workspace (seeded): with
// 1000 waypoints it takes the planner a few hundred ms (about a second before stop 17).
export function heavyRequest(n = 1000, seed = 1, velocity = 0.2) {
  let x = seed;
  const rnd = () => { x = (x * 1103515245 + 12345) % 2147483648; return x / 2147483648; };
  const waypoints = [];
  for (let i = 0; i < n; i++) waypoints.push([0.3 + (rnd() - 0.5) * 0.06, (rnd() - 0.5) * 0.06, 0.3 + (rnd() - 0.5) * 0.06]);
  return { mode: 'high', waypoints, velocity, allowance: 0.002 };
}

// Waits until no motion is open and the controller is not moving; resolves the state.
export async function waitIdle(server, { timeoutMs = 20000 } = {}) {
  for (const t0 = Date.now(); Date.now() - t0 < timeoutMs;) {
    const st = (await api(server, 'GET', '/api/v1/state', { token: TOKENS.observer })).json;
    if (st.motion_id === null && st.controller !== 'running' && st.controller !== 'stopping') return st;
    await sleep(50);
  }
  throw new Error('the controller did not come to rest');
}
