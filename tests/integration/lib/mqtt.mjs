// A real mosquitto (Debian's) on a free 127.0.0.1 port with a temporary config, and
// mosquitto_sub as the subscriber, exactly as a person would check the topics by hand.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { once } from 'node:events';

export const MOSQUITTO = process.env.MOSQUITTO ?? '/usr/sbin/mosquitto';
export const MOSQUITTO_SUB = process.env.MOSQUITTO_SUB ?? 'mosquitto_sub';

// A TCP port nobody listens on right now (the OS picks it; closed again at once).
export async function freePort() {
  const srv = net.createServer();
  srv.listen(0, '127.0.0.1');
  await once(srv, 'listening');
  const { port } = srv.address();
  srv.close();
  await once(srv, 'close');
  return port;
}

// Starts mosquitto on `port` (default: a free one). `lines`: more config lines. Resolves
// once it listens. Nothing is persisted: a restart forgets the retained messages.
export async function startBroker({ port, lines = [], dir } = {}) {
  port ??= await freePort();
  dir ??= fs.mkdtempSync(path.join(os.tmpdir(), 'telerobot-mqtt-'));
  // Running as root, mosquitto would switch to the `mosquitto` user, who cannot read a 0700
  // temporary directory.
  const config = [`listener ${port} 127.0.0.1`, 'allow_anonymous true', 'persistence false',
    'log_dest stderr', 'log_type error', 'log_type warning', 'log_type notice', 'log_type information',
    ...(process.getuid?.() === 0 ? ['user root'] : []), ...lines];
  const file = path.join(dir, 'mosquitto.conf');
  fs.writeFileSync(file, config.join('\n') + '\n');
  const proc = spawn(MOSQUITTO, ['-c', file], { stdio: ['ignore', 'ignore', 'pipe'] });
  let log = '';
  proc.stderr.on('data', (d) => { log += d; });
  await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`mosquitto did not start: ${log}`)), 10000);
    const check = () => { if (/mosquitto version [\d.]+ running/.test(log)) { clearTimeout(timer); resolve(); } };
    proc.stderr.on('data', check);
    proc.once('exit', (code) => { clearTimeout(timer); reject(new Error(`mosquitto exited ${code}: ${log}`)); });
  });
  proc.removeAllListeners('exit');
  return {
    port, dir, proc, url: `mqtt://127.0.0.1:${port}`, log: () => log,
    // SIGKILL unless `graceful`; `keep` leaves the directory for a restart on the same port.
    async stop({ graceful = false, keep = false } = {}) {
      if (proc.exitCode === null && proc.signalCode === null) {
        proc.kill(graceful ? 'SIGTERM' : 'SIGKILL');
        await once(proc, 'exit');
      }
      if (!keep) fs.rmSync(dir, { recursive: true, force: true });
    },
  };
}

// mosquitto_sub on `topic`; records {retained, qos, topic, payload, json, at} per message.
// `args`: more mosquitto_sub arguments (-u, -P ...).
export function subscribe(broker, topic, { args = [] } = {}) {
  const proc = spawn(MOSQUITTO_SUB, ['-h', '127.0.0.1', '-p', String(broker.port), '-t', topic, '-q', '1', '-d',
    '-F', 'M\t%r\t%q\t%t\t%p', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
  const messages = [];
  const waiters = [];
  let buf = '';
  let subscribed;
  const subscribedP = new Promise((r) => { subscribed = r; });
  proc.stdout.on('data', (d) => {
    buf += d;
    let nl;
    while ((nl = buf.indexOf('\n')) >= 0) {
      const line = buf.slice(0, nl);
      buf = buf.slice(nl + 1);
      if (/received SUBACK/.test(line)) subscribed();
      if (!line.startsWith('M\t')) continue;
      const [, r, q, t, ...rest] = line.split('\t');
      const payload = rest.join('\t');
      let json;
      try { json = JSON.parse(payload); } catch { json = undefined; }
      const m = { retained: r === '1', qos: Number(q), topic: t, payload, json, at: Date.now() };
      messages.push(m);
      for (const w of [...waiters]) if (w.pred(m)) { waiters.splice(waiters.indexOf(w), 1); clearTimeout(w.timer); w.resolve(m); }
    }
  });
  return {
    proc, messages, subscribed: subscribedP,
    // The first message (already received or still to come) for which `pred` holds.
    waitFor(pred, timeoutMs = 10000, what = 'an MQTT message') {
      const found = messages.find(pred);
      if (found) return Promise.resolve(found);
      return new Promise((resolve, reject) => {
        const w = { pred, resolve };
        w.timer = setTimeout(() => { const i = waiters.indexOf(w); if (i >= 0) waiters.splice(i, 1); reject(new Error(`timed out after ${timeoutMs} ms waiting for ${what}`)); }, timeoutMs);
        waiters.push(w);
      });
    },
    on: (suffix) => messages.filter((m) => m.topic.endsWith(`/${suffix}`)),
    async close() {
      if (proc.exitCode === null && proc.signalCode === null) { proc.kill('SIGTERM'); await once(proc, 'exit'); }
    },
  };
}
