// Errors are shown twice: next to what caused them (a field-error element) and in the banner.

let banner = null;
let banner_text = null;

export function init_errors() {
  banner = document.querySelector('[data-testid=error-banner]');
  banner_text = banner.querySelector('.error-text');
  banner.querySelector('.error-dismiss').addEventListener('click', () => { banner.hidden = true; });
}

/** Text for an ApiError or any Error: the server's message first, its code after. */
export function describe(err) {
  if (err && err.code && err.message) return err.message + ' (' + err.code + (err.status ? ', ' + err.status : '') + ')';
  return String(err && err.message ? err.message : err);
}

/** Show err next to `where` (an element) and in the banner, with `context` naming the action. */
export function show_error(where, context, err) {
  const text = describe(err);
  if (where) where.textContent = text;
  if (banner) {
    banner_text.textContent = context + ': ' + text;
    banner.hidden = false;
  }
}

export function clear_error(where) {
  if (where) where.textContent = '';
}

export function hide_banner() {
  if (banner) banner.hidden = true;
}
