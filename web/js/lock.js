// The operator lock: who holds it, taking and releasing it, and keeping this page's lease. While
// this page holds the lock it renews the lease in the background, so it shows "held", not a
// countdown that looks like it will run out; another holder's lease is shown as what is left.

import { api } from './api.js';
import { show_error, clear_error } from './errors.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
export const LEASE_S = 30;
const RENEW_BELOW_S = 20;   // renew once the lease falls below this: it never gets near zero

export class Lock {
  constructor(app) {
    this.app = app;
    this.holder = null;
    this.expires_in_s = 0;
    this.renewing = false;
    $('lock-take').addEventListener('click', async () => {
      clear_error($('lock-error'));
      try { await this.take(); } catch (e) { show_error($('lock-error'), 'Take lock', e); }
      this.app.poll_state();
    });
    $('lock-release').addEventListener('click', async () => {
      clear_error($('lock-error'));
      try { await api.release_lock(); this.set(null, 0); } catch (e) { show_error($('lock-error'), 'Release lock', e); }
      this.app.poll_state();
    });
  }

  get mine() { return this.holder !== null && this.app.identity !== null && this.holder === this.app.identity; }

  set(holder, expires_in_s) {
    this.holder = holder ?? null;
    this.expires_in_s = expires_in_s ?? 0;
    this.show();
  }

  async take() {
    const res = await api.take_lock(LEASE_S);
    if (res?.holder) this.app.identity = res.holder;
    this.set(res?.holder ?? this.app.identity, res?.expires_in_s ?? LEASE_S);
  }

  async ensure() {
    if (this.mine && this.expires_in_s > 5) return;
    await this.take();
  }

  /** From each state poll: keeps this page's lease well above zero. */
  keep() {
    if (!this.mine || this.expires_in_s >= RENEW_BELOW_S || this.renewing) return;
    this.renewing = true;
    api.take_lock(LEASE_S).then((r) => { this.expires_in_s = r?.expires_in_s ?? LEASE_S; })
      .catch(() => {}).finally(() => { this.renewing = false; this.show(); });
  }

  show() {
    const el = $('lock-holder');
    const h = this.holder, mine = this.mine;
    let text, title;
    if (!this.app.link?.live) {
      text = 'unknown'; title = 'No live connection: the lock may have changed (a restarted server forgets it).';
    } else if (h === null) {
      text = 'nobody'; title = 'Nobody holds the operator lock: Take lock, or command, to take it.';
    } else if (mine) {
      text = `${h} (you) · held`;
      title = `You hold the lock; this page renews the ${LEASE_S} s lease while it is open (lease left: ${Math.round(this.expires_in_s)} s). Release gives it back.`;
    } else {
      text = `${h} · lease ${Math.max(0, Math.round(this.expires_in_s))} s`;
      title = `${h} holds the lock; the lease runs out unless ${h} commands or renews it.`;
    }
    if (el.textContent !== text) el.textContent = text;
    el.title = title;
    el.dataset.holder = h ?? '';
    el.dataset.mine = String(mine);
    this.app.update_controls();
  }
}
