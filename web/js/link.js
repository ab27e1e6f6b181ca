// Whether what the page shows is live. It is while the stream is open and telemetry arrives;
// otherwise the page says so: the Link pill, a banner with the reconnect attempts, and (through
// on_change) stale marks on the 3D view and the plots, the controller state "unknown" and the
// commands off. After a loss it probes GET /api/v1/session with backoff: an answer reopens the
// stream; a 401 means the session has ended (a restarted server has forgotten its sessions).

import { api } from './api.js';
import { clock } from './words.js';

const STALE_MS = 1500;        // no telemetry for this long: the picture is stale
const QUIET_DROP_MS = 6000;   // an open stream silent this long is given up and reopened
const BACKOFF_MS = [500, 1000, 2000, 4000, 5000];
const TICK_MS = 250;

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

export class Link {
  /** stream: Stream; on_change(link) when the state changes; on_logged_out() once the session has ended. */
  constructor({ stream, on_change, on_logged_out }) {
    this.stream = stream;
    this.on_change = on_change;
    this.on_logged_out = on_logged_out;
    this.state = 'connecting'; // connected | connecting | stale | reconnecting | offline | logged out
    this.ever_live = false;
    this.logged_out = false;
    this.rest_ok = true;
    this.attempt = 0;
    this.next_at = 0;
    this.timer = null;
    this.last_tel_ms = -Infinity;
    this.last_live_wall = null; // Date.now() of the last telemetry
    this.banner = $('link-banner');
    $('link-retry').addEventListener('click', () => this.retry_now());
    setInterval(() => this.tick(), TICK_MS);
  }

  get live() { return this.state === 'connected'; }

  /** The time the picture was last live, as text ("12:03:04"), or null. */
  get since() { return this.last_live_wall === null ? null : clock(this.last_live_wall); }

  telemetry() {
    this.last_tel_ms = performance.now();
    this.last_live_wall = Date.now();
    if (this.state !== 'connected') this.update();
  }

  stream_state() { this.update(); }

  stream_closed() {
    if (!this.logged_out) this.schedule();
    this.update();
  }

  rest_answered() { if (!this.rest_ok) { this.rest_ok = true; this.update(); } }

  rest_failed(e) {
    if (e?.status === 401) this.end_session();
    else if (e?.status === 0) { this.rest_ok = false; this.update(); }
  }

  end_session() {
    if (this.logged_out) return;
    this.logged_out = true;
    clearTimeout(this.timer);
    this.stream.close();
    this.update();
    this.on_logged_out?.();
  }

  /** After a new login. */
  resume() {
    this.logged_out = false;
    this.attempt = 0;
    this.rest_ok = true;
    clearTimeout(this.timer);
    this.stream.open();
    this.update();
  }

  schedule() {
    clearTimeout(this.timer);
    const wait = BACKOFF_MS[Math.min(this.attempt, BACKOFF_MS.length - 1)];
    this.next_at = performance.now() + wait;
    this.timer = setTimeout(() => this.probe(), wait);
  }

  retry_now() {
    if (this.stream.ws || this.logged_out || this.probing) return;
    clearTimeout(this.timer);
    this.probe();
  }

  async probe() {
    this.attempt++;
    this.probing = true;
    this.update();
    try {
      await api.session();
      this.rest_ok = true;
      this.stream.open(); // should it fail, stream_closed() schedules the next attempt
    } catch (e) {
      if (e.status === 401) { this.end_session(); return; }
      this.rest_ok = false;
      this.schedule();
    } finally {
      this.probing = false;
      this.update();
    }
  }

  tick() {
    if (this.stream.is_open && performance.now() - this.stream.last_message_ms > QUIET_DROP_MS) this.stream.drop();
    this.update();
  }

  compute() {
    if (this.logged_out) return 'logged out';
    if (this.stream.state === 'connected') {
      if (performance.now() - this.last_tel_ms < STALE_MS) return 'connected';
      return this.ever_live ? 'stale' : 'connecting';
    }
    if (!this.ever_live && this.attempt === 0) return 'connecting';
    return this.rest_ok ? 'reconnecting' : 'offline';
  }

  update() {
    const state = this.compute();
    if (state === 'connected') { this.ever_live = true; this.attempt = 0; }
    const changed = state !== this.state;
    this.state = state;
    const el = $('connection-state');
    if (el.textContent !== state) { el.textContent = state; el.dataset.state = state.replace(' ', '-'); }
    this.render_banner();
    if (changed) this.on_change?.(this);
  }

  render_banner() {
    const b = this.banner;
    const show = this.state !== 'connected' && this.state !== 'connecting';
    b.hidden = !show;
    if (!show) return;
    const since = this.since ? ` since ${this.since}` : '';
    const at = this.since ? ` at ${this.since}` : ' before';
    let title, text;
    if (this.state === 'logged out') {
      title = 'Logged out.';
      text = 'The server answers, but this page\'s session is no longer valid (the server restarted or the session expired). '
        + 'Log in again in the dialog: the waypoints and settings below are kept. Nothing below is live.';
    } else if (this.state === 'stale') {
      title = `No telemetry${since}.`;
      text = 'The stream is open but sends nothing: what you see is not live, and commands are off until data arrive again.';
    } else {
      const wait = Math.max(0, Math.ceil((this.next_at - performance.now()) / 1000));
      const attempt = this.probing ? `attempt ${this.attempt} under way` : `attempt ${this.attempt + 1} in ${wait} s`;
      title = this.state === 'offline' ? `Server unreachable${since}.` : `Connection lost${since}.`;
      text = `Reconnecting (${attempt}). Everything below is as it was${at}: the arm may have moved since. `
        + 'Commands are off; STOP and E-STOP may not reach the server: stop the arm on site if you must.';
    }
    b.dataset.state = this.state.replace(' ', '-');
    b.querySelector('.banner-title').textContent = title;
    const t = b.querySelector('.banner-text');
    if (t.textContent !== text) t.textContent = text;
    b.querySelector('.banner-retry').hidden = this.state === 'logged out' || this.state === 'stale';
  }
}
