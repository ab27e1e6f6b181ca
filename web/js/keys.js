// Keyboard shortcuts. Esc = E-STOP everywhere, even while typing: the safest key must never be swallowed.
// Space = STOP unless typing in a field (a focused button then stops instead of clicking; Enter clicks).
// Arrows / PgUp / PgDn and W S A D R F jog one step a press (no auto-repeat: a held key never runs away).

const JOG_KEYS = {
  ArrowUp: [0, 1], ArrowDown: [0, -1], ArrowLeft: [1, 1], ArrowRight: [1, -1], PageUp: [2, 1], PageDown: [2, -1],
  w: [0, 1], s: [0, -1], a: [1, 1], d: [1, -1], r: [2, 1], f: [2, -1],
};

/** True where a key belongs to the focused field (typing, choosing, moving a caret). */
function editable(el) {
  if (!el || el === document.body) return false;
  if (el.isContentEditable) return true;
  const tag = el.tagName;
  if (tag === 'TEXTAREA' || tag === 'SELECT') return true;
  if (tag === 'INPUT') return !['button', 'submit', 'reset', 'checkbox', 'radio', 'file'].includes(el.type);
  return false;
}

export function bind_keys(app) {
  const keys_on = () => document.querySelector('[data-testid=jog-keys-enabled]').checked;
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape') {
      e.preventDefault();
      if (!e.repeat) app.estop();
      return;
    }
    if (e.ctrlKey || e.metaKey || e.altKey || editable(e.target)) return;
    if (e.key === ' ' || e.code === 'Space') {
      e.preventDefault();
      if (!e.repeat) app.stop();
      return;
    }
    const jog = JOG_KEYS[e.key.length === 1 ? e.key.toLowerCase() : e.key];
    if (jog && keys_on() && !e.shiftKey) {
      e.preventDefault();
      if (!e.repeat) app.jog_step(jog[0], jog[1]);
    }
  }, true);
  // A focused button would click on Space's keyup: Space already meant STOP.
  document.addEventListener('keyup', (e) => {
    if ((e.key === ' ' || e.code === 'Space') && !editable(e.target)) e.preventDefault();
  }, true);
}
