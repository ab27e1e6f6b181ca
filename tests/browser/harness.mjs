// Test harness: starts a real telerobotd (on an OS-chosen port with a fresh data dir, or again where it was), and
// Debian's Chromium through playwright-core. Used by console.test.mjs and perf.mjs.

import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync, accessSync, statSync, constants } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { createRequire } from 'node:module';

export const repo_root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const require = createRequire(path.join(repo_root, 'web', 'package.json'));
const { chromium } = require('playwright-core');

export const OPERATOR_TOKEN = 'op-' + 'a1b2c3d4e5f6a7b8c9d0e1f2';
export const OBSERVER_TOKEN = 'ob-' + 'f0e1d2c3b4a5968778695a4b';
export const SECOND_OPERATOR_TOKEN = 'op2-' + '0123456789abcdef01234567';

/** The telerobotd binary: $TELEROBOTD, else build/bin, else build-server/bin. */
export function find_server() {
  const candidates = [process.env.TELEROBOTD, path.join(repo_root, 'build/bin/telerobotd'), path.join(repo_root, 'build-server/bin/telerobotd')];
  for (const c of candidates) {
    try {
      accessSync(c, constants.X_OK);
      if (statSync(c).size > 0) return c; // a binary being linked is empty
    } catch { /* next */ }
  }
  return null;
}

/**
 * Starts telerobotd. Resolves {url, port, stop(), kill(), data_dir, logs()} once it prints
 * "listening on https://ADDR:PORT". A second operator identity ("bob") comes from a token file.
 * `port` (default 0: the OS chooses) and `data_dir` (default: a fresh one) let a test start the
 * server again where it was, as after a crash: same address, same records, no sessions.
 */
export async function start_server({ timeout_ms = 30000, extra_config = {}, port = 0, data_dir: dir = null } = {}) {
  const bin = find_server();
  if (!bin) throw new Error('telerobotd not found: build it (build/bin/telerobotd) or set TELEROBOTD');
  const data_dir = dir ?? mkdtempSync(path.join(tmpdir(), 'telerobot-browser-'));
  const token_file = path.join(data_dir, 'tokens.json');
  writeFileSync(token_file, JSON.stringify({ tokens: [{ identity: 'bob', role: 'operator', token: SECOND_OPERATOR_TOKEN }] }));
  // Absolute paths, so the config means the same whatever directory it is resolved against.
  const config_file = path.join(data_dir, 'telerobot.json');
  writeFileSync(config_file, JSON.stringify({
    paths: { robot_config: path.join(repo_root, 'config/robot.json'), web_root: path.join(repo_root, 'web'), data_dir },
    auth: { token_file },
    ...extra_config,
  }, null, 2));
  const args = ['--config', config_file, '--port', String(port), '--data-dir', data_dir];
  const env = { ...process.env, TELEROBOT_OPERATOR_TOKEN: OPERATOR_TOKEN, TELEROBOT_OBSERVER_TOKEN: OBSERVER_TOKEN };
  const child = spawn(bin, args, { cwd: repo_root, env, stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '', err = '';
  child.stderr.on('data', (d) => { err += d; if (err.length > 200000) err = err.slice(-100000); });
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`telerobotd printed no "listening on" line within ${timeout_ms} ms\n${out}\n${err}`)), timeout_ms);
    child.stdout.on('data', (d) => {
      out += d;
      const m = /listening on (https?:\/\/\S+:\d+)/.exec(out);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`telerobotd exited with ${code}\n${out}\n${err}`)); });
  });
  child.removeAllListeners('exit');
  return {
    url, data_dir, child, port: Number(new URL(url).port),
    logs: () => out + err,
    /** SIGKILL, as a crash: no goodbye to the clients; the data directory stays for a restart. */
    async kill() {
      if (child.exitCode !== null || child.signalCode !== null) return;
      const gone = new Promise((r) => child.once('exit', r));
      child.kill('SIGKILL');
      await gone;
    },
    /** SIGTERM (SIGKILL after 5 s); `keep_data` leaves the data directory for a restart. */
    async stop({ keep_data = false } = {}) {
      if (child.exitCode === null && child.signalCode === null) {
        const gone = new Promise((r) => child.once('exit', r));
        child.kill('SIGTERM');
        const t = setTimeout(() => child.kill('SIGKILL'), 5000);
        await gone;
        clearTimeout(t);
      }
      if (!keep_data) rmSync(data_dir, { recursive: true, force: true });
    },
  };
}

export const CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic', '--disable-dev-shm-usage'];

export async function launch_browser() {
  return chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_ARGS,
  });
}

/** A new context (its own cookies) with a page that has logged in with `token` via the URL fragment. */
export async function open_console(browser, server, token, { viewport = { width: 1440, height: 1000 }, query = '' } = {}) {
  const context = await browser.newContext({ ignoreHTTPSErrors: true, viewport, acceptDownloads: true });
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(`${server.url}/${query}#token=${token}`);
  await page.locator('[data-testid=controller-state]:not([data-state=unknown])').waitFor({ timeout: 15000 });
  await page.locator('[data-testid=connection-state][data-state=connected]').waitFor({ timeout: 15000 });
  return { context, page, errors };
}

export const tid = (id) => `[data-testid="${id}"]`;
export { pathToFileURL };
