// The modal dialog that asks for the token again when the session has ended (a restarted server
// has forgotten it, or it expired), over the page: the editor and everything else stay as they are.
// It cannot be dismissed: until a login succeeds, this page can neither command nor stop the arm.

import { show_error, clear_error } from './errors.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

export class AuthDialog {
  /** login(token) -> Promise of the session; rejects with the reason. */
  constructor(login) {
    this.login = login;
    this.dialog = $('reauth-dialog');
    this.want_open = false;
    this.dialog.addEventListener('cancel', (e) => e.preventDefault()); // Esc means E-STOP here too
    this.dialog.addEventListener('close', () => { if (this.want_open) this.dialog.showModal(); });
    document.getElementById('reauth-form').addEventListener('submit', (e) => { e.preventDefault(); this.submit(); });
  }

  open(reason) {
    $('reauth-reason').textContent = reason;
    this.want_open = true;
    if (!this.dialog.open) this.dialog.showModal();
    $('reauth-token').focus();
  }

  close() {
    this.want_open = false;
    if (this.dialog.open) this.dialog.close();
  }

  /** Something that needs a session was asked for (E-STOP, STOP) while logged out. */
  explain(what) {
    show_error($('reauth-error'), what, new Error(`${what} needs a session: log in first. Until then this page cannot reach the arm; stop it on site if you must.`));
  }

  async submit() {
    const input = $('reauth-token'), btn = $('reauth-button'), err = $('reauth-error');
    clear_error(err);
    btn.disabled = true;
    try {
      await this.login(input.value.trim());
      input.value = '';
      this.close();
    } catch (e) {
      show_error(err, 'Log in', e);
    } finally {
      btn.disabled = false;
    }
  }
}
