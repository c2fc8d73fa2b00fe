// Shared harness of the browser tests: a fake webcam clip, `webeyetrack serve` on a free
// 127.0.0.1 port, and Debian's Chromium through playwright-core with every request that does not
// go to 127.0.0.1 blocked and recorded (so a hidden CDN dependency fails the test).

import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, existsSync, readFileSync } from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const REPO_ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
export const CHROMIUM = process.env.CHROMIUM_PATH || '/usr/bin/chromium';
const VENV_BIN = path.join(REPO_ROOT, '.venv', 'bin');

/** Flags that work headless as root (see docs/TOOLCHAIN.md). */
export const CHROMIUM_FLAGS = [
  '--headless',
  '--no-sandbox',
  '--disable-gpu',
  '--enable-unsafe-swiftshader',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];

/** @returns {Promise<number>} a TCP port that was free a moment ago */
export function freePort() {
  return new Promise((resolve, reject) => {
    const srv = net.createServer();
    srv.once('error', reject);
    srv.listen(0, '127.0.0.1', () => {
      const { port } = /** @type {net.AddressInfo} */ (srv.address());
      srv.close(() => resolve(port));
    });
  });
}

/** A temporary directory removed by the returned cleanup. */
export function tempDir(prefix) {
  return mkdtempSync(path.join(os.tmpdir(), prefix));
}

/** Write the fake-webcam clip (scikit-image astronaut, slight motion) to `out`. */
export function makeFakeWebcam(out, extraArgs = []) {
  execFileSync(path.join(VENV_BIN, 'python'), [path.join(REPO_ROOT, 'scripts', 'make_fake_webcam.py'), out, ...extraArgs], {
    stdio: ['ignore', 'ignore', 'inherit'],
  });
  return out;
}

/**
 * Start `.venv/bin/webeyetrack serve` on a free port and wait for /api/health.
 * `dataDir` is its data directory (e.g. for `webeyetrack admin --data-dir DIR create-researcher`).
 * `isolation`: the server's --cross-origin-isolation, 'auto' (its default: every page isolated but the
 * participant page of a study with stimuli from elsewhere), 'on' or 'off'.
 * @returns {Promise<{url: string, dataDir: string, stop: () => Promise<void>}>}
 */
export async function startServer({ timeoutMs = 40000, isolation = 'auto' } = {}) {
  const port = await freePort();
  const dataDir = tempDir('webeyetrack-serve-');
  const exe = path.join(VENV_BIN, 'webeyetrack');
  if (!existsSync(exe)) throw new Error(`${exe} is missing: run scripts/install.sh`);
  const proc = spawn(exe, ['serve', '--host', '127.0.0.1', '--port', String(port), '--data-dir', dataDir, '--log-level', 'warning', '--cross-origin-isolation', isolation], {
    cwd: REPO_ROOT,
    stdio: ['ignore', 'inherit', 'inherit'],
  });
  let exited = null;
  proc.once('exit', (code, signal) => {
    exited = { code, signal };
  });
  const url = `http://127.0.0.1:${port}`;
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    if (exited) throw new Error(`webeyetrack serve exited early (${JSON.stringify(exited)})`);
    try {
      const res = await fetch(`${url}/api/health`);
      if (res.ok) break;
    } catch {
      // not listening yet
    }
    if (Date.now() > deadline) {
      proc.kill('SIGKILL');
      throw new Error(`webeyetrack serve did not answer on ${url} within ${timeoutMs} ms`);
    }
    await new Promise((r) => setTimeout(r, 200));
  }
  return {
    url,
    dataDir,
    async stop() {
      if (!exited) {
        const done = new Promise((r) => proc.once('exit', r));
        proc.kill('SIGTERM');
        const timer = setTimeout(() => proc.kill('SIGKILL'), 5000);
        await done;
        clearTimeout(timer);
      }
      rmSync(dataDir, { recursive: true, force: true });
    },
  };
}

/**
 * Chromium with a fresh profile, a fake camera device and only 127.0.0.1 reachable.
 * `fakeVideo`: a .y4m clip the fake camera plays (default: Chromium's synthetic test pattern);
 * `fakeUi`: grant the camera prompt automatically (otherwise the prompt is dismissed = denied).
 * @param {{fakeVideo?: string | null, fakeUi?: boolean}} [opts]
 * @returns {Promise<{context: import('playwright-core').BrowserContext, blocked: string[], close: () => Promise<void>}>}
 */
export async function launchBrowser({ fakeVideo = null, fakeUi = true } = {}) {
  const profile = tempDir('webeyetrack-chromium-');
  const args = [...CHROMIUM_FLAGS, '--use-fake-device-for-media-stream'];
  if (fakeUi) args.push('--use-fake-ui-for-media-stream');
  if (fakeVideo) args.push(`--use-file-for-fake-video-capture=${fakeVideo}`);
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args,
    viewport: { width: 1100, height: 900 },
  });
  /** Every request not to 127.0.0.1, blocked. */
  const blocked = [];
  await context.route('**/*', (route) => {
    const url = new URL(route.request().url());
    if (url.hostname === '127.0.0.1') return route.continue();
    blocked.push(url.href);
    return route.abort('blockedbyclient');
  });
  // Service workers and other non-page requests: record them too.
  context.on('request', (req) => {
    const u = req.url();
    if (/^(https?|wss?):/.test(u) && new URL(u).hostname !== '127.0.0.1' && !blocked.includes(u)) blocked.push(u);
  });
  return {
    context,
    blocked,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** The tracker's TEST FIXTURE model (random weights, NOT a gaze model). */
export const TEST_MODEL_DIR = path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model');

/**
 * Serve the test-fixture model under /__test_model__/ on the page's own origin.
 * Matches on the path only (a page's own query string may name the model URL too).
 * @param {import('playwright-core').Page} page
 */
export async function routeTestModel(page) {
  await page.route((url) => url.pathname.startsWith('/__test_model__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__test_model__\//, ''));
    const file = path.join(TEST_MODEL_DIR, rel);
    if (!file.startsWith(TEST_MODEL_DIR) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: file.endsWith('.json') ? 'application/json' : 'application/octet-stream' });
  });
}
