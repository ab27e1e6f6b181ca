// Which controls this page may use now, and why not the others. Every disabled command control
// says why in its title and aria-description, and the panels say it in words ([data-why]).

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);

const JOG = ['jog-x-plus', 'jog-x-minus', 'jog-y-plus', 'jog-y-minus', 'jog-z-plus', 'jog-z-minus'];

/** Why nothing may be commanded from this page now (connection, role, E-STOP), or null. */
function blocked(app) {
  const link = app.link;
  if (link.logged_out) return 'Logged out: log in again (the dialog over the page) to command.';
  if (!link.live) return `No live connection to the server${link.since ? ` since ${link.since}` : ''}: the page cannot know the arm's state.`;
  if (app.role === 'observer') return 'You are logged in as an observer: observers see everything and command nothing.';
  if (app.controller === 'estop') return 'E-STOP is active: press Reset to leave it.';
  if (app.controller === 'fault') return 'The controller reported a fault: press Reset to leave it.';
  return null;
}

/** Why this page may not command motions now, or null when it may. */
export function why_not_command(app) {
  const b = blocked(app);
  if (b) return b;
  const h = app.lock.holder;
  if (h !== null && app.identity !== null && h !== app.identity) return `The operator lock is held by ${h}.`;
  return null;
}

function running_request(app) {
  const r = app.running;
  return r && r.status === 'running' && r.source === 'request' ? r.id : null;
}

function apply(id, reason) {
  const b = $(id);
  if (!b) return;
  if (b.dataset.title0 === undefined) b.dataset.title0 = b.title;
  b.disabled = reason !== null;
  b.title = reason ?? b.dataset.title0;
  if (reason) b.setAttribute('aria-description', reason); else b.removeAttribute('aria-description');
}

/** Enables what this page may do now and says why the rest is off. */
export function update_controls(app) {
  const why = why_not_command(app);
  const observer = app.role === 'observer';
  const link = app.link;
  const running = running_request(app);
  for (const p of document.querySelectorAll('[data-why]')) {
    const text = why ?? (running ? `Motion ${running} is running: wait for it, or press STOP.` : '');
    p.textContent = text; p.hidden = !text;
  }
  const busy = running ? `Motion ${running} is running: wait for it, or press STOP.` : null;
  apply('execute-button', why ?? busy);
  for (const id of JOG) apply(id, why ?? busy);
  apply('plan-button', blocked(app) ?? (app.planning ? 'Planning…' : null));
  apply('waypoint-add-current', link.live ? null : 'No live position: the connection is lost.');

  // STOP and E-STOP are not commands: anyone who may operate may press them, also while offline
  // (they try, and say when they cannot reach the server).
  const no_op = observer ? 'You are logged in as an observer: observers command nothing, STOP included.' : null;
  const estopped = app.controller === 'estop' || app.controller === 'fault';
  apply('stop-button', no_op ?? (estopped && link.live ? 'E-STOP is active: the arm is already stopped; Reset leaves it.' : null));
  apply('estop-button', no_op);
  apply('reset-button', blocked_reset(app, observer, estopped));
  const offline = link.live ? null : 'No live connection to the server.';
  const mine = app.is_my_lock();
  const held_elsewhere = app.lock.holder !== null && !mine;
  apply('lock-take', no_op ?? offline ?? (mine ? 'You hold the lock.' : held_elsewhere ? `The lock is held by ${app.lock.holder}.` : null));
  apply('lock-release', no_op ?? offline ?? (mine ? null : 'You do not hold the lock.'));
  app.safety?.render();
}

function blocked_reset(app, observer, estopped) {
  if (observer) return 'You are logged in as an observer: an operator must press Reset.';
  if (app.link.logged_out) return 'Logged out: log in again first.';
  if (!app.link.live) return 'No live connection to the server.';
  if (!estopped) return `Reset leaves E-STOP or fault; the controller is ${app.controller}.`;
  return null;
}
