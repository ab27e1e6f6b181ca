// The fleet page (issue 10): connects to the MQTT broker over WebSockets (MQTT.js) and shows every
// robot that announces itself under telerobot/<id>/ (API.md "MQTT"). It only subscribes: nothing
// is commanded over MQTT; each card links to that robot's own console, which has the lock and roles.
//
// The broker: ?broker=wss://HOST:PORT/ in the page's URL, else the last one used on this computer,
// else wss://<this host>:9001/ (deploy/mosquitto/). Credentials, when the broker wants them, are
// typed in and never stored.

import mqtt from '/vendor/mqtt/dist/mqtt.esm.js';
import { Fleet } from './fleet_model.js';
import { FleetView } from './fleet_view.js';

const TOPICS = ['online', 'info', 'state', 'events', 'telemetry'].map((t) => `telerobot/+/${t}`);
const STORE_KEY = 'telerobot.fleet.broker';
const RENDER_EVERY_MS = 200;

const $ = (id) => document.getElementById(id);
const form = $('broker-form');
const url_input = $('broker-url');
const user_input = $('broker-user');
const pass_input = $('broker-password');
const state_pill = $('broker-state');
const error_line = $('broker-error');

function default_broker() {
  const q = new URLSearchParams(location.search).get('broker');
  if (q) return q;
  try { const s = localStorage.getItem(STORE_KEY); if (s) return s; } catch { /* private mode */ }
  return `wss://${location.hostname}:9001/`;
}

function valid_broker(u) {
  try { const x = new URL(u); return x.protocol === 'wss:' || x.protocol === 'ws:'; } catch { return false; }
}

let fleet = new Fleet();
let view = new FleetView($('fleet'), $('fleet-empty'), $('robot-count'));
let client = null;
let dirty = true;

function set_state(state, text = state) {
  state_pill.dataset.state = state;
  state_pill.textContent = text;
}

function connect(url) {
  if (client) { client.end(true); client = null; }
  error_line.textContent = '';
  if (!valid_broker(url)) { error_line.textContent = 'The broker URL must start with wss:// (or ws:// on a plain http page).'; set_state('offline'); return; }
  try { localStorage.setItem(STORE_KEY, url); } catch { /* private mode */ }
  // Robots of another broker are not this one's: start afresh.
  fleet = new Fleet();
  view = new FleetView($('fleet'), $('fleet-empty'), $('robot-count'));
  $('fleet').replaceChildren();
  dirty = true;
  set_state('connecting');
  const options = {
    clientId: `telerobot-fleet-${Math.random().toString(16).slice(2, 10)}`,
    clean: true, reconnectPeriod: 2000, connectTimeout: 8000, keepalive: 30, protocolVersion: 4,
  };
  if (user_input.value) { options.username = user_input.value; options.password = pass_input.value; }
  const c = mqtt.connect(url, options);
  client = c;
  const decoder = new TextDecoder();
  c.on('connect', () => {
    if (client !== c) return;
    set_state('connected');
    c.subscribe(TOPICS, { qos: 0 }, (err) => { if (err) error_line.textContent = `The broker refused the subscription: ${err.message}`; });
  });
  c.on('reconnect', () => { if (client === c) set_state('reconnecting'); });
  c.on('offline', () => { if (client === c) set_state('offline'); });
  c.on('error', (e) => { if (client === c) error_line.textContent = `Broker: ${String(e?.message ?? e).slice(0, 200)}`; });
  c.on('message', (topic, payload) => {
    if (client !== c) return;
    if (fleet.handle(topic, decoder.decode(payload))) dirty = true;
  });
  window.telerobot_fleet = { fleet: () => fleet, client: () => client };
}

form.addEventListener('submit', (e) => { e.preventDefault(); connect(url_input.value.trim()); });

// Redraws at most five times a second, and once a second anyway (for "silent" robots).
let last = 0;
setInterval(() => {
  const now = Date.now();
  if (dirty || now - last > 1000) { view.render(fleet); dirty = false; last = now; }
}, RENDER_EVERY_MS);

url_input.value = default_broker();
connect(url_input.value);
