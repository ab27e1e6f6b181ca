// What the browser tests share: reading the arm's position as the page shows it, waiting for rest,
// the lock, importing a motion request file, and a short motion in front of the home pose.

import { tid } from './harness.mjs';

/** Measured end-effector position as the page shows it. */
export async function measured(page) {
  return page.evaluate(() => [...window.telerobot.telemetry.latest.x]);
}

export const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

/** Waits until the arm has come to rest (measured point still for 300 ms). */
export async function settle(page, timeout_ms = 20000) {
  const t0 = Date.now();
  let prev = await measured(page);
  let still_since = Date.now();
  while (Date.now() - t0 < timeout_ms) {
    await page.waitForTimeout(100);
    const x = await measured(page);
    if (dist(x, prev) > 2e-5) still_since = Date.now();
    prev = x;
    const ctl = await page.locator(tid('controller-state')).textContent();
    if (Date.now() - still_since > 300 && ctl !== 'running' && ctl !== 'stopping') return x;
  }
  throw new Error('the arm did not come to rest');
}

/** Leaves E-STOP should an earlier test have left the arm in it, so that one failure does not fail the rest. */
export async function ready(page) {
  if ((await page.locator(tid('controller-state')).textContent()) !== 'estop') return;
  await take_lock(page);
  await page.locator(tid('reset-button')).click();
  await page.locator(`${tid('controller-state')}:not([data-state=estop])`).waitFor({ timeout: 5000 });
}

export async function take_lock(page) {
  if ((await page.locator(tid('lock-holder')).getAttribute('data-mine')) === 'true') return;
  await page.locator(tid('lock-take')).click();
  await page.locator(`${tid('lock-holder')}[data-mine=true]`).waitFor({ timeout: 5000 });
}

/** Imports a motion request file through the <input type=file> and waits until the editor has read it. */
export async function import_request(page, req, name = 'motion.json') {
  const input = page.locator(tid('import-file'));
  const n = Number((await input.getAttribute('data-imports')) ?? 0);
  await input.setInputFiles({ name, mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(req)) });
  await page.locator(`${tid('import-file')}[data-imports="${n + 1}"]`).waitFor({ state: 'attached', timeout: 5000 });
}

// A short triangle in front of the home pose, reachable, about 0.13 m long.
export const SHORT_MOTION = {
  mode: 'high',
  waypoints: [[0.30, 0.0, 0.34], [0.30, 0.04, 0.31], [0.27, 0.0, 0.31], [0.30, 0.0, 0.34]],
  velocity: 0.05,
  allowance: 0.002,
};

/** The page's requests, made from inside it (cookie and Origin as the console's own). */
export async function page_fetch(page, method, path, body) {
  return page.evaluate(async ({ method, path, body }) => {
    const r = await fetch(path, { method, credentials: 'same-origin', headers: { 'Content-Type': 'application/json' }, body: body === undefined ? undefined : JSON.stringify(body) });
    const text = await r.text();
    let json = null;
    try { json = JSON.parse(text); } catch { /* not JSON */ }
    return { status: r.status, body: json };
  }, { method, path, body });
}
