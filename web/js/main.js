// Entry point: log in (token from the URL fragment or the form), then start the console. A session
// that ends later (a restarted server) is renewed in a dialog over the page, which keeps its state.

import { api, ApiError } from './api.js';
import { init_errors, show_error, clear_error } from './errors.js';
import { Console } from './console.js';
import { AuthDialog } from './auth.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

/** Reads and removes #token=... before anything else runs, so it is never kept in the history. */
function take_fragment_token() {
  if (!location.hash || location.hash.length < 2) return null;
  const params = new URLSearchParams(location.hash.slice(1));
  const token = params.get('token');
  if (token !== null) {
    params.delete('token');
    const rest = params.toString();
    history.replaceState(null, '', location.pathname + location.search + (rest ? '#' + rest : ''));
  }
  return token;
}

function show_login(show) {
  document.getElementById('login').hidden = !show;
  if (!app) document.getElementById('console').hidden = show;
  if (show) $('token-input').focus();
}

async function login(token) {
  const res = await api.login(token);
  const who = res && typeof res === 'object' ? res : {};
  return { role: who.role ?? 'operator', identity: who.identity ?? null };
}

let app = null;
const dialog = new AuthDialog(async (token) => { await start(await login(token)); });

async function start(session) {
  show_login(false);
  if (app) { app.resume(session); return; }
  app = new Console(session, {
    on_logged_out: (reason) => dialog.open(reason),
    need_login: (what) => dialog.explain(what),
  });
  window.telerobot = app; // for the browser tests and the perf script
  await app.start();
}

/** Before the console runs, STOP and E-STOP cannot reach the arm: say so instead of doing nothing. */
function bind_prelogin_safety() {
  const explain = (what) => {
    if (app) return;
    show_error($('login-error'), what, new Error(`${what} needs a logged-in operator: log in first. Until then this page cannot reach the arm; stop it on site if you must.`));
    $('token-input').focus();
  };
  $('estop-button').addEventListener('click', () => explain('E-STOP'));
  $('stop-button').addEventListener('click', () => explain('STOP'));
  document.addEventListener('keydown', (e) => { if (e.key === 'Escape' && !app) { e.preventDefault(); explain('E-STOP'); } }, true);
}

async function boot() {
  init_errors();
  bind_prelogin_safety();
  const form = document.getElementById('login-form');
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    const err = $('login-error');
    const input = $('token-input');
    clear_error(err);
    $('login-button').disabled = true;
    try {
      const session = await login(input.value.trim());
      input.value = '';
      await start(session);
    } catch (ex) {
      show_error(err, 'Log in', ex);
    } finally {
      $('login-button').disabled = false;
    }
  });

  const token = take_fragment_token();
  if (token) {
    try { await start(await login(token)); return; } catch (ex) {
      show_login(true);
      show_error($('login-error'), 'Log in from the URL', ex);
      return;
    }
  }
  // No token in the URL: a session cookie from an earlier login may still be valid.
  try {
    const who = await api.session();
    await start({ role: who.role ?? 'operator', identity: who.identity ?? null });
  } catch (ex) {
    show_login(true);
    if (!(ex instanceof ApiError && ex.status === 401)) show_error($('login-error'), 'Connect', ex);
  }
}

boot();
