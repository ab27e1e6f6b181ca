// telerobotd --mqtt (issue 10, API.md "MQTT"): against a real mosquitto started here on a free
// loopback port, checked with mosquitto_sub as a person would: the topics and their payloads,
// gapless telemetry, the motion events of a motion, retained state, `online` turned false by
// the last will when telerobotd is killed, a start with the broker down, a broker restart.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, api, TOKENS, sleep, waitIdle, SOURCE_DIR } from './lib/server.mjs';
import { expectSchema } from './lib/schemas.mjs';
import { startBroker, subscribe, freePort } from './lib/mqtt.mjs';

const cleanup = [];
after(async () => { for (const f of cleanup.reverse()) await f().catch(() => {}); });

async function broker(opts) {
  const b = await startBroker(opts);
  cleanup.push(() => b.stop());
  return b;
}
async function server(url, robotId = 'arm1', mqtt = {}) {
  const s = await startServer({ config: { mqtt: { url, robot_id: robotId, ...mqtt } } });
  cleanup.push(() => s.stop());
  return s;
}
async function sub(b, topic) {
  const c = subscribe(b, topic);
  cleanup.push(() => c.close());
  await c.subscribed;
  return c;
}
async function metric(s, name) {
  const text = (await api(s, 'GET', '/metrics', { token: TOKENS.observer })).body;
  const m = text.match(new RegExp(`^${name.replace(/[{}"]/g, '\\$&')} (\\S+)$`, 'm'));
  return m ? Number(m[1]) : undefined;
}
const isOnline = (v) => (m) => m.topic.endsWith('/online') && m.payload === String(v);

test('telemetry, state, online and info under telerobot/<id>/, with the stream\'s payloads; telemetry gapless at 50 samples/s', async () => {
  const b = await broker();
  const s = await server(b.url);
  const c = await sub(b, 'telerobot/arm1/#');
  const online = await c.waitFor(isOnline(true), 10000, 'online true');
  assert.equal(online.retained, true, 'online is retained');
  const info = await c.waitFor((m) => m.topic === 'telerobot/arm1/info');
  assert.equal(info.retained, true);
  assert.equal(info.json.robot_id, 'arm1');
  assert.equal(info.json.console, `${s.url}/`, 'info links to the console of this server');
  const state = await c.waitFor((m) => m.topic === 'telerobot/arm1/state');
  assert.equal(state.retained, true, 'state is retained');
  expectSchema('state', state.json);
  assert.equal(state.json.controller, 'idle');
  assert.equal(state.json.lock.holder, null);

  await c.waitFor((m) => m.topic === 'telerobot/arm1/telemetry');
  const from = c.messages.length;
  await sleep(3000);
  const t = c.messages.slice(from).filter((m) => m.topic === 'telerobot/arm1/telemetry');
  assert.ok(t.length >= 120 && t.length <= 180, `about 50 messages a second: ${t.length} in 3 s`);
  for (const m of t) {
    assert.equal(m.qos, 0);
    assert.equal(m.retained, false);
    expectSchema('stream_telemetry', m.json);
  }
  let seqGaps = 0, cycleGaps = 0;
  for (let i = 1; i < t.length; i++) {
    if (t[i].json.seq !== t[i - 1].json.seq + 1) seqGaps++;
    if (t[i].json.samples[0].cycle !== t[i - 1].json.samples.at(-1).cycle + 20) cycleGaps++;
  }
  console.log(`mqtt telemetry: ${t.length} messages in 3 s, ${seqGaps} seq gaps, ${cycleGaps} cycle gaps`);
  assert.equal(seqGaps, 0, 'seq has no gaps');
  assert.equal(cycleGaps, 0, 'every 20th control cycle (50 of 1000 per second), none skipped');
  assert.equal(await metric(s, 'telerobot_mqtt_connected'), 1);
  assert.equal(await metric(s, 'telerobot_mqtt_messages_dropped_total{reason="queue_full"}'), 0);
  assert.equal(await metric(s, 'telerobot_mqtt_messages_dropped_total{reason="broker_slow"}'), 0);
});

test('a motion: motion_started, progress and motion_done on events (QoS 1); state follows lock and motion and is retained', async () => {
  const b = await broker();
  const s = await server(b.url, 'arm-m');
  const c = await sub(b, 'telerobot/arm-m/#');
  await c.waitFor((m) => m.topic.endsWith('/state'));
  assert.equal((await api(s, 'POST', '/api/v1/lock', { token: TOKENS.operator, body: { lease_s: 60 } })).status, 200);
  const locked = await c.waitFor((m) => m.topic.endsWith('/state') && m.json.lock.holder === 'operator', 3000, 'state with the lock holder');
  assert.equal(locked.json.controller, 'idle');
  const lockEvent = await c.waitFor((m) => m.topic.endsWith('/events') && m.json.event === 'lock_changed');
  assert.equal(lockEvent.json.holder, 'operator');

  const m = await api(s, 'POST', '/api/v1/motions', { token: TOKENS.operator,
    body: { mode: 'high', waypoints: [[0.227, 0.034, 0.36], [0.3, 0.05, 0.3]], velocity: 0.03 } });
  assert.equal(m.status, 201, m.body);
  const id = m.json.id;
  const done = await c.waitFor((x) => x.topic.endsWith('/events') && x.json.event === 'motion_done' && x.json.motion_id === id, 30000, 'motion_done');
  const events = c.on('events').filter((x) => x.json.motion_id === id);
  for (const e of events) { expectSchema('stream_event', e.json); assert.equal(e.qos, 1); assert.equal(e.retained, false); }
  const names = events.map((e) => e.json.event);
  assert.equal(names[0], 'motion_started', names.join(' '));
  assert.equal(names.at(-1), 'motion_done');
  const progress = events.filter((e) => e.json.event === 'progress').map((e) => e.json.progress);
  assert.ok(progress.length >= 3, `progress announced: ${progress.length}`);
  for (let i = 1; i < progress.length; i++) assert.ok(progress[i] >= progress[i - 1], 'progress never goes back');

  const states = c.on('state');
  const running = states.filter((x) => x.json.controller === 'running' && x.json.motion_id === id);
  assert.ok(running.length >= 2, 'state while running names the motion');
  const during = states.filter((x) => x.at >= running[0].at && x.at <= done.at);
  for (let i = 1; i < during.length; i++) assert.ok(during[i].at - during[i - 1].at <= 1100, 'state at least once a second while moving');
  await waitIdle(s);
  await c.waitFor((x) => x.topic.endsWith('/state') && x.at >= running.at(-1).at && x.json.motion_id === null && x.json.controller === 'idle', 3000, 'idle state after the motion');

  // A subscriber that comes later gets the retained state at once: what GET /api/v1/state says.
  const late = await sub(b, 'telerobot/arm-m/state');
  const retained = await late.waitFor(() => true, 3000, 'the retained state');
  assert.equal(retained.retained, true);
  const now = (await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json;
  assert.equal(retained.json.controller, now.controller);
  assert.equal(retained.json.motion_id, now.motion_id);
  assert.equal(retained.json.lock.holder, now.lock.holder);
  assert.deepEqual(retained.json.x.map((v) => v.toFixed(4)), now.x.map((v) => v.toFixed(4)));
});

test('killed (SIGKILL), telerobotd\'s last will sets the retained online to false; stopped (SIGTERM), it says so itself', async () => {
  const b = await broker();
  const killed = await server(b.url, 'arm-k');
  const stopped = await server(b.url, 'arm-t');
  const c = await sub(b, 'telerobot/+/online');
  await c.waitFor((m) => m.topic === 'telerobot/arm-k/online' && m.payload === 'true');
  await c.waitFor((m) => m.topic === 'telerobot/arm-t/online' && m.payload === 'true');
  const t0 = Date.now();
  killed.proc.kill('SIGKILL');
  await c.waitFor((m) => m.topic === 'telerobot/arm-k/online' && m.payload === 'false', 5000, 'the last will');
  console.log(`last will after SIGKILL: ${Date.now() - t0} ms`);
  assert.equal(await stopped.stop(), 0);
  await c.waitFor((m) => m.topic === 'telerobot/arm-t/online' && m.payload === 'false', 5000, 'online false on SIGTERM');
  const late = await sub(b, 'telerobot/+/online');
  await late.waitFor((m) => m.topic === 'telerobot/arm-k/online' && m.payload === 'false' && m.retained, 3000, 'retained false (killed)');
  await late.waitFor((m) => m.topic === 'telerobot/arm-t/online' && m.payload === 'false' && m.retained, 3000, 'retained false (stopped)');
  const last = await sub(b, 'telerobot/arm-t/state');
  const st = await last.waitFor(() => true, 3000, 'the last state');
  assert.equal(st.json.controller, 'idle', 'the last state of a stopped robot stays');
});

test('started with the broker down: serves as usual, logs once, and connects within 10 s of the broker coming up', async () => {
  const port = await freePort();
  const s = await server(`mqtt://127.0.0.1:${port}`, 'arm-d');
  assert.equal((await api(s, 'GET', '/api/v1/health')).status, 200);
  await sleep(3500);
  assert.equal((await api(s, 'GET', '/api/v1/state', { token: TOKENS.observer })).json.controller, 'idle');
  assert.equal(await metric(s, 'telerobot_mqtt_connected'), 0);
  assert.ok(await metric(s, 'telerobot_mqtt_messages_dropped_total{reason="offline"}') > 0, 'dropped while offline, and counted');
  const warnings = s.stderr().split('\n').filter((l) => /MQTT/.test(l) && /not reachable/.test(l));
  assert.equal(warnings.length, 1, `logged once: ${s.stderr()}`);
  const b = await broker({ port });
  const up = Date.now();
  const c = await sub(b, 'telerobot/arm-d/#');
  await c.waitFor(isOnline(true), 12000, 'online true');
  const after = Date.now() - up;
  console.log(`connected ${after} ms after the broker came up`);
  assert.ok(after <= 10000, `connected ${after} ms after the broker came up`);
  await c.waitFor((m) => m.topic.endsWith('/state'));
  await c.waitFor((m) => m.topic.endsWith('/telemetry'));
  const late = await sub(b, 'telerobot/arm-d/state');
  assert.equal((await late.waitFor(() => true, 3000, 'the retained state')).retained, true);
});

test('the broker restarts: telerobotd serves meanwhile, reconnects, and publishes online, info and state again', async () => {
  const b1 = await broker();
  const s = await server(b1.url, 'arm-r');
  const c1 = await sub(b1, 'telerobot/arm-r/online');
  await c1.waitFor(isOnline(true));
  await c1.close();
  await b1.stop({ keep: true });
  await sleep(1500);
  assert.equal((await api(s, 'GET', '/api/v1/health')).status, 200, 'serves while the broker is away');
  assert.equal(await metric(s, 'telerobot_mqtt_connected'), 0);
  // The same port, nothing persisted: everything retained must come again from telerobotd.
  const b2 = await broker({ port: b1.port, dir: b1.dir });
  const up = Date.now();
  const c = await sub(b2, 'telerobot/arm-r/#');
  await c.waitFor(isOnline(true), 12000, 'online true again');
  assert.ok(Date.now() - up <= 10000, `reconnected ${Date.now() - up} ms after the restart`);
  await c.waitFor((m) => m.topic.endsWith('/info'));
  await c.waitFor((m) => m.topic.endsWith('/state'));
  await c.waitFor((m) => m.topic.endsWith('/telemetry'));
  const late = await sub(b2, 'telerobot/arm-r/+');
  for (const t of ['online', 'info', 'state']) await late.waitFor((m) => m.topic.endsWith(`/${t}`) && m.retained, 3000, `retained ${t}`);
  assert.equal(await metric(s, 'telerobot_mqtt_connections_total'), 2);
  const lost = s.stderr().split('\n').filter((l) => /lost the broker/.test(l));
  assert.equal(lost.length, 1, 'the loss is logged once');
});

test('the shipped ACL (deploy/mosquitto/telerobot.acl): the robot publishes its own topics only; observers and anonymous clients read and cannot publish; a wrong password is refused and telerobotd serves on', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'telerobot-acl-'));
  cleanup.push(async () => fs.rmSync(dir, { recursive: true, force: true }));
  const passwd = path.join(dir, 'passwd');
  fs.writeFileSync(passwd, '');
  for (const [u, p] of [['arm1', 'arm1-pw'], ['observer', 'observer-pw']]) execFileSync('mosquitto_passwd', ['-b', passwd, u, p]);
  const b = await broker({ lines: [`password_file ${passwd}`, `acl_file ${path.join(SOURCE_DIR, 'deploy/mosquitto/telerobot.acl')}`] });
  const s = await startServer({ config: { mqtt: { url: b.url, robot_id: 'arm1' } }, env: { TELEROBOT_MQTT_USERNAME: 'arm1', TELEROBOT_MQTT_PASSWORD: 'arm1-pw' } });
  cleanup.push(() => s.stop());
  const anon = await sub(b, 'telerobot/#');
  await anon.waitFor((m) => m.topic === 'telerobot/arm1/state', 10000, 'the robot\'s state, read anonymously');
  await anon.waitFor((m) => m.topic === 'telerobot/arm1/telemetry');
  const pub = (args) => execFileSync('mosquitto_pub', ['-h', '127.0.0.1', '-p', String(b.port), '-q', '1', ...args]);
  pub(['-t', 'telerobot/arm1/state', '-r', '-m', '{"controller":"estop"}']);
  pub(['-u', 'observer', '-P', 'observer-pw', '-t', 'telerobot/arm1/online', '-r', '-m', 'false']);
  pub(['-u', 'observer', '-P', 'observer-pw', '-t', 'telerobot/observer/online', '-r', '-m', 'true']);
  pub(['-u', 'arm1', '-P', 'arm1-pw', '-t', 'telerobot/arm2/online', '-r', '-m', 'true']);
  await sleep(500);
  const forged = anon.messages.filter((m) => m.payload === '{"controller":"estop"}' || m.topic.startsWith('telerobot/observer/') ||
    m.topic.startsWith('telerobot/arm2/') || (m.topic === 'telerobot/arm1/online' && m.payload === 'false'));
  assert.deepEqual(forged, [], 'nothing but the robot itself publishes under its id');
  const late = await sub(b, 'telerobot/arm1/state');
  assert.notEqual((await late.waitFor(() => true, 3000)).json.controller, 'estop', 'the retained state is the robot\'s');

  const wrong = await startServer({ config: { mqtt: { url: b.url, robot_id: 'arm1' } }, env: { TELEROBOT_MQTT_USERNAME: 'arm1', TELEROBOT_MQTT_PASSWORD: 'nope' } });
  cleanup.push(() => wrong.stop());
  await sleep(1500);
  assert.equal((await api(wrong, 'GET', '/api/v1/health')).status, 200);
  assert.match(wrong.stderr(), /MQTT: broker .* not reachable \(refused: .*not authori[sz]ed/i);
  assert.equal(await metric(wrong, 'telerobot_mqtt_connected'), 0);
});

test('mqtts://: TLS to the broker, its certificate checked against mqtt.ca_file; a broker the CA did not sign is not trusted', async () => {
  // One server's local CA and certificate (for 127.0.0.1) serve as the broker's.
  const certs = await startServer();
  cleanup.push(() => certs.stop());
  const tls = path.join(certs.dataDir, 'tls');
  const b = await broker({ lines: [`certfile ${path.join(tls, 'server.crt')}`, `keyfile ${path.join(tls, 'server.key')}`] });
  const mqtts = `mqtts://127.0.0.1:${b.port}`;
  const s = await server(mqtts, 'arm-tls', { ca_file: path.join(tls, 'ca.crt') });
  const c = subscribe(b, 'telerobot/arm-tls/#', { args: ['--cafile', path.join(tls, 'ca.crt')] });
  cleanup.push(() => c.close());
  await c.subscribed;
  await c.waitFor(isOnline(true), 10000, 'online true over TLS');
  await c.waitFor((m) => m.topic.endsWith('/telemetry'));
  assert.equal(await metric(s, 'telerobot_mqtt_connected'), 1);
  const untrusted = await server(mqtts, 'arm-untrusted');  // the system's CAs did not sign it
  await sleep(1500);
  assert.equal(await metric(untrusted, 'telerobot_mqtt_connected'), 0);
  assert.equal((await api(untrusted, 'GET', '/api/v1/health')).status, 200);
  assert.ok(!c.messages.some((m) => m.topic.startsWith('telerobot/arm-untrusted/')));
});

test('a bad MQTT URL or robot id stops the server at start with a message naming it', async () => {
  await assert.rejects(startServer({ config: { mqtt: { url: 'http://127.0.0.1:1883' } } }), /mqtt\.url/);
  await assert.rejects(startServer({ config: { mqtt: { url: 'mqtt://127.0.0.1:1883', robot_id: 'a/b' } } }), /robot id/);
});
