// Errors are shown twice: next to what caused them (a field-error element) and in the banner, in
// words for people (words.js). The server's code goes to the event log.

import { human, technical } from './words.js';

let banner = null;
let banner_text = null;
let banner_at = 0;
let log = null;                 // (context, err) -> void, set by the console
const shown = new Map();        // field-error element -> Date.now() when its text was set

export function init_errors() {
  banner = document.querySelector('[data-testid=error-banner]');
  banner_text = banner.querySelector('.error-text');
  banner.querySelector('.error-dismiss').addEventListener('click', () => { banner.hidden = true; });
}

export function set_error_log(fn) { log = fn; }

/** Show err next to `where` (an element) and in the banner, with `context` naming the action. */
export function show_error(where, context, err) {
  const text = human(err);
  if (where) {
    where.textContent = text;
    where.title = technical(err);
    shown.set(where, Date.now());
  }
  if (banner) {
    banner_text.textContent = context + ': ' + text;
    banner.hidden = false;
    banner_at = Date.now();
  }
  log?.(context, err);
}

export function clear_error(where) {
  if (where) { where.textContent = ''; where.removeAttribute('title'); shown.delete(where); }
}

export function hide_banner() {
  if (banner) banner.hidden = true;
}

/** Clears every error shown since `ms` (Date.now() time), e.g. those an E-STOP caused. */
export function clear_errors_since(ms) {
  for (const [el, at] of [...shown]) if (at >= ms) clear_error(el);
  if (banner && banner_at >= ms) banner.hidden = true;
}
