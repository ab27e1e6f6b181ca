// The fleet page's cards: one per robot, text only (everything shown came from the broker), and a
// small uPlot of the tool speed over the last SPEED_WINDOW_S seconds.

import uPlot from '/vendor/uplot/dist/uPlot.esm.js';
import { SPEED_WINDOW_S } from './fleet_model.js';

const SILENT_MS = 5000;

function el(tag, attrs = {}, text = null) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== null) e.textContent = text;
  return e;
}

function hhmmss(ms) {
  const d = new Date(ms);
  return [d.getHours(), d.getMinutes(), d.getSeconds()].map((n) => String(n).padStart(2, '0')).join(':');
}

function field(dl, label, testid) {
  const div = el('div');
  div.append(el('dt', {}, label));
  const dd = el('dd', { 'data-testid': testid }, '–');
  div.append(dd);
  dl.append(div);
  return dd;
}

class Card {
  constructor(robot) {
    this.id = robot.id;
    this.root = el('article', { class: 'robot', 'data-testid': 'robot-card', 'data-robot-id': robot.id });
    const head = el('header');
    this.title = el('h2', { 'data-testid': 'robot-id' }, robot.id);
    this.online = el('span', { class: 'pill', 'data-testid': 'robot-online', 'data-state': 'unknown' }, 'unknown');
    head.append(this.title, this.online);
    this.name = el('p', { class: 'hint', 'data-testid': 'robot-name' }, '');
    const dl = el('dl', { class: 'facts' });
    this.controller = field(dl, 'Controller', 'robot-controller');
    this.controller.classList.add('pill');
    this.lock = field(dl, 'Lock', 'robot-lock');
    this.motion = field(dl, 'Motion', 'robot-motion');
    this.speed = field(dl, 'Speed', 'robot-speed');
    this.progress = el('progress', { max: '1', value: '0', 'data-testid': 'robot-progress', 'aria-label': `Progress of ${robot.id}'s motion` });
    this.progress_text = el('span', { class: 'progress-text', 'data-testid': 'robot-progress-text' }, '');
    const prog = el('div', { class: 'progress-row' });
    prog.append(this.progress, this.progress_text);
    this.plot_box = el('div', { class: 'speed-plot', 'data-testid': 'robot-speed-plot', role: 'img', 'aria-label': `Tool speed of ${robot.id}, last ${SPEED_WINDOW_S} s` });
    this.event = el('p', { class: 'last-event', 'data-testid': 'robot-event' }, '');
    this.link = el('a', { class: 'console-link', 'data-testid': 'robot-console', rel: 'noopener noreferrer' }, 'Open console');
    this.root.append(head, this.name, dl, prog, this.plot_box, this.event, this.link);
    this.plot = null;
    this.plot_version = -1;
  }

  ensure_plot() {
    if (this.plot) return;
    const width = Math.max(200, Math.floor(this.plot_box.clientWidth || 280));
    this.plot = new uPlot({
      width, height: 90, legend: { show: false }, cursor: { show: false },
      scales: { x: { time: true }, y: { range: (u, min, max) => [0, Math.max(0.01, max * 1.15)] } },
      axes: [{ size: 20, font: '10px sans-serif', grid: { stroke: '#eceff2' }, ticks: { show: false }, space: 60,
        values: (u, vals) => vals.map((v) => hhmmss(v * 1000)) },
        { size: 44, font: '10px sans-serif', grid: { stroke: '#eceff2' }, values: (u, vals) => vals.map((v) => (v * 1000).toFixed(0)), label: 'mm/s', labelSize: 12, labelFont: '10px sans-serif' }],
      series: [{}, { stroke: '#1f5fbf', width: 1.5, points: { show: false } }],
    }, [[], []], this.plot_box);
  }

  render(r, now) {
    const silent = r.online && now - r.seen_at > SILENT_MS;
    const online = r.online === null ? 'unknown' : r.online ? (silent ? 'silent' : 'online') : 'offline';
    this.root.dataset.online = String(r.online === true);
    this.online.dataset.state = online;
    this.online.textContent = online;
    this.online.title = r.online === false ? `offline since ${hhmmss(r.seen_at)}` : `last message ${hhmmss(r.seen_at)}`;
    this.name.textContent = r.name ? `${r.name}` : '';
    const stale = r.online !== true;
    this.controller.textContent = r.controller ?? 'unknown';
    this.controller.dataset.state = stale ? 'stale' : (r.controller ?? 'unknown');
    this.controller.title = stale && r.controller ? `last reported: ${r.controller}` : '';
    this.lock.textContent = r.lock_holder ?? 'free';
    this.motion.textContent = r.motion_id ?? 'none';
    const p = r.motion_id && r.progress !== null ? r.progress : null;
    this.progress.value = p ?? 0;
    this.progress.hidden = p === null;
    this.progress_text.textContent = p === null ? '' : `${Math.round(p * 100)} %`;
    this.speed.textContent = !stale && r.speed !== null ? `${(r.speed * 1000).toFixed(1)} mm/s` : '–';
    this.event.textContent = r.last_event ? `${hhmmss(r.last_event.at)} ${r.last_event.event}${r.last_event.message ? ': ' + r.last_event.message : ''}` : '';
    if (r.console) {
      this.link.href = r.console;
      this.link.removeAttribute('aria-disabled');
    } else {
      this.link.removeAttribute('href');
      this.link.setAttribute('aria-disabled', 'true');
    }
    this.root.classList.toggle('is-offline', stale);
    if (r.speed_t.length && r.version !== this.plot_version) {
      this.ensure_plot();
      this.plot.setData([r.speed_t.slice(), r.speed_v.slice()]);
      this.plot_version = r.version;
    }
  }
}

export class FleetView {
  constructor(container, empty, count) {
    this.container = container;
    this.empty = empty;
    this.count = count;
    this.cards = new Map();
  }

  render(fleet) {
    const now = Date.now();
    const robots = fleet.list();
    let before = null;
    for (let i = robots.length - 1; i >= 0; i--) {
      const r = robots[i];
      let card = this.cards.get(r.id);
      if (!card) {
        card = new Card(r);
        this.cards.set(r.id, card);
        this.container.insertBefore(card.root, before);
      }
      before = card.root;
      card.render(r, now);
    }
    const online = robots.filter((r) => r.online).length;
    this.empty.hidden = robots.length > 0;
    this.count.textContent = `${robots.length} robot${robots.length === 1 ? '' : 's'}, ${online} online`;
  }
}
