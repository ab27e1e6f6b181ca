// Keyboard shortcuts and the jog pad. Esc = E-STOP everywhere, even while typing: the safest key must
// never be swallowed. Space = STOP unless typing in a field (a focused button then stops instead of
// clicking; Enter clicks). Jog keys and buttons: a press moves one step, holding moves on until
// release (key auto-repeat is ignored: the page, not the repeat rate, paces a held jog).

const JOG_KEYS = {
  ArrowUp: [0, 1], ArrowDown: [0, -1], ArrowLeft: [1, 1], ArrowRight: [1, -1], PageUp: [2, 1], PageDown: [2, -1],
  w: [0, 1], s: [0, -1], a: [1, 1], d: [1, -1], r: [2, 1], f: [2, -1],
};

export const JOG_BUTTONS = { 'jog-x-plus': [0, 1], 'jog-x-minus': [0, -1], 'jog-y-plus': [1, 1], 'jog-y-minus': [1, -1], 'jog-z-plus': [2, 1], 'jog-z-minus': [2, -1] };

/** True where a key belongs to the focused field (typing, choosing, moving a caret). */
function editable(el) {
  if (!el || el === document.body) return false;
  if (el.isContentEditable) return true;
  const tag = el.tagName;
  if (tag === 'TEXTAREA' || tag === 'SELECT') return true;
  if (tag === 'INPUT') return !['button', 'submit', 'reset', 'checkbox', 'radio', 'file'].includes(el.type);
  return false;
}

function jog_key(e) { return JOG_KEYS[e.key.length === 1 ? e.key.toLowerCase() : e.key]; }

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
    const jog = jog_key(e);
    if (jog && keys_on() && !e.shiftKey) {
      e.preventDefault();
      if (!e.repeat) app.jog_hold_start('key:' + e.code, jog[0], jog[1]);
    }
  }, true);
  document.addEventListener('keyup', (e) => {
    // A focused button would click on Space's keyup: Space already meant STOP.
    if ((e.key === ' ' || e.code === 'Space') && !editable(e.target)) e.preventDefault();
    if (jog_key(e)) app.jog.hold_end('key:' + e.code); // whatever the modifiers: a release is a release
  }, true);
  // Dead-man: when the page loses the keyboard (another window, a hidden tab), nobody holds a key.
  window.addEventListener('blur', () => app.jog.release_all());
  document.addEventListener('visibilitychange', () => { if (document.hidden) app.jog.release_all(); });
}

/** Jog pad buttons: pointer down holds, up (or cancel, or losing the pointer) releases; a keyboard click (Enter) is one step. */
export function bind_jog_buttons(app, $) {
  for (const [id, [axis, sign]] of Object.entries(JOG_BUTTONS)) {
    const b = $(id), key = 'btn:' + id;
    b.addEventListener('pointerdown', (e) => {
      if (e.button !== 0 || b.disabled) return;
      b.setPointerCapture?.(e.pointerId);
      app.jog_hold_start(key, axis, sign);
    });
    for (const ev of ['pointerup', 'pointercancel', 'lostpointercapture']) b.addEventListener(ev, () => app.jog.hold_end(key));
    b.addEventListener('click', (e) => { if (e.detail === 0) app.jog_press(axis, sign); }); // keyboard activation
    b.addEventListener('contextmenu', (e) => e.preventDefault()); // a long touch is a hold, not a menu
  }
}
