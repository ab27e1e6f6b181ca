// Browser test of a lost server (issue 11): the page marks what it shows as stale, turns commands
// off, reconnects with backoff, and after the server restarts on the same port (which forgets the
// sessions) asks for the token in a dialog over the page, keeping the editor as it was.
// Its own telerobotd, killed and started again; Debian's Chromium (headless, playwright-core).

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { start_server, launch_browser, open_console, tid, repo_root, OPERATOR_TOKEN } from './harness.mjs';
import { take_lock, import_request, settle, SHORT_MOTION } from './helpers.mjs';

let server, browser;
const contexts = [];

before(async () => {
  server = await start_server();
  browser = await launch_browser();
});

after(async () => {
  for (const c of contexts) await c.close().catch(() => {});
  await browser?.close();
  await server?.stop();
});

const COMMANDS = ['plan-button', 'execute-button', 'jog-x-plus', 'jog-z-minus', 'lock-take', 'reset-button'];

test('a killed server: stale marks, commands off, a reconnecting banner; after a restart on the same port, a login dialog over the page that keeps the waypoints', { timeout: 180_000 }, async () => {
  const { page, context, errors } = await open_console(browser, server, OPERATOR_TOKEN);
  contexts.push(context);
  await take_lock(page);
  await settle(page);
  await import_request(page, { ...SHORT_MOTION, waypoints: [[0.301, 0.0, 0.34], ...SHORT_MOTION.waypoints.slice(1)] });
  await page.waitForTimeout(1500); // some live picture in the plots, to see it go stale
  await page.evaluate(() => { window.__same_page = true; window.scrollTo(0, 700); });
  assert.equal(await page.locator(tid('controller-state')).textContent(), 'idle');

  await server.kill();
  const banner = page.locator(tid('link-banner'));
  await banner.waitFor({ state: 'visible', timeout: 5000 });
  await page.locator(`${tid('connection-state')}:is([data-state=reconnecting], [data-state=offline])`).waitFor({ timeout: 5000 });
  const ctl = await page.locator(tid('controller-state')).textContent();
  assert.notEqual(ctl, 'idle', 'the controller state no longer claims idle');
  assert.equal(ctl, 'unknown');
  assert.match(await page.locator(tid('controller-state')).getAttribute('title'), /Last reported: idle/);
  assert.equal(await page.locator(tid('lock-holder')).textContent(), 'unknown', 'nor the lock');
  for (const id of COMMANDS) {
    const r = await page.locator(tid(id)).evaluate((b) => ({ disabled: b.disabled, title: b.title }));
    assert.ok(r.disabled, `${id} disabled while the server is away`);
    assert.match(r.title, /connection/i, `${id} says why: ${r.title}`);
  }
  assert.equal(await page.evaluate(() => document.body.dataset.stale), 'true');
  for (const b of await page.locator('[data-stale-badge]').all()) assert.match(await b.textContent(), /not live since \d\d:\d\d:\d\d/);
  const bb = await banner.boundingBox();
  assert.ok(bb.y >= 0 && bb.y < 250, 'the banner is on screen although the page is scrolled');
  assert.match(await banner.textContent(), /Reconnecting \(attempt \d+/);
  // Backoff: the attempts go on, further apart.
  await page.waitForFunction(() => window.telerobot.link.attempt >= 3, null, { timeout: 10000 });
  await page.waitForTimeout(300);
  await page.evaluate(() => window.scrollTo(0, 0));
  mkdirSync(path.join(repo_root, 'docs/screenshots'), { recursive: true });
  await page.screenshot({ path: path.join(repo_root, 'docs/screenshots/offline.png') });
  await page.evaluate(() => window.scrollTo(0, 700));

  // Same port, same data: the sessions are gone.
  server = await start_server({ port: server.port, data_dir: server.data_dir });
  const dialog = page.locator(tid('reauth-dialog'));
  await dialog.waitFor({ state: 'visible', timeout: 20000 });
  await page.locator(`${tid('connection-state')}[data-state=logged-out]`).waitFor({ timeout: 2000 });
  const db = await dialog.boundingBox();
  const vp = page.viewportSize();
  assert.ok(db.y >= 0 && db.y + db.height <= vp.height, 'the dialog is on screen, over the scrolled page');
  assert.ok(await page.evaluate(() => document.getElementById('reauth').matches(':modal')), 'modal');
  assert.ok(await page.locator('#login').isHidden(), 'no login box at the top of the page instead');
  // Esc still means E-STOP: here it says that a session is needed, and the dialog stays.
  await page.keyboard.press('Escape');
  await page.locator(tid('reauth-error')).filter({ hasText: /E-STOP needs a session/ }).waitFor({ timeout: 2000 });
  assert.ok(await dialog.isVisible());

  await page.locator(tid('reauth-token')).fill('wrong-token-000000000000');
  await page.locator(tid('reauth-button')).click();
  await page.locator(tid('reauth-error')).filter({ hasText: /not valid/ }).waitFor({ timeout: 5000 });
  await page.locator(tid('reauth-token')).fill(OPERATOR_TOKEN);
  await page.locator(tid('reauth-button')).click();
  await dialog.waitFor({ state: 'hidden', timeout: 5000 });
  await page.locator(`${tid('connection-state')}[data-state=connected]`).waitFor({ timeout: 15000 });
  await page.locator(`${tid('controller-state')}:not([data-state=unknown])`).waitFor({ timeout: 5000 });
  await banner.waitFor({ state: 'hidden', timeout: 5000 });
  assert.equal(await page.evaluate(() => window.__same_page), true, 'the same page, not a reload');
  assert.equal(await page.locator(`${tid('waypoints-table')} tbody tr`).count(), 4, 'the waypoints are still there');
  assert.equal(await page.locator(tid('wp-x-0')).inputValue(), '0.301');
  assert.equal(await page.evaluate(() => document.body.dataset.stale), 'false');
  // And commands work again.
  await page.locator(tid('plan-button')).click();
  await page.locator(`${tid('plan-info')}[data-state=ok]`).waitFor({ timeout: 20000 });
  await take_lock(page);
  assert.ok(await page.locator(tid('execute-button')).isEnabled());
  assert.deepEqual(errors, []);
});
