// The demo's camera messages: a denied permission, no camera, a camera without a face and a badly
// lit face each give a clear, specific state (a fake camera without a clip shows Chromium's
// synthetic test pattern; the dark clip is the astronaut clip with its brightness cut to a fifth).

import assert from 'node:assert/strict';
import { readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, makeFakeWebcam, startServer, tempDir } from './harness.js';

let server, browser, clipDir;

before(async () => {
  await build(); // test what the source says, not a stale bundle
  server = await startServer();
  // Fake device but no fake UI: the permission prompt is dismissed unless the test grants it.
  browser = await launchBrowser({ fakeUi: false });
  clipDir = tempDir('webeyetrack-webcam-');
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

const demoState = (page) => page.evaluate(() => window.webeyetrackDemo);

/**
 * Scale a YUV4MPEG2 (I420) clip's brightness: Y' = 16 + gain (Y - 16), chroma toward grey likewise.
 * @param {string} src @param {string} dst @param {number} gain
 */
function darkenY4m(src, dst, gain) {
  const buf = Buffer.from(readFileSync(src));
  const headerEnd = buf.indexOf(0x0a);
  const header = buf.subarray(0, headerEnd).toString('latin1');
  const w = Number(/ W(\d+)/.exec(header)[1]), h = Number(/ H(\d+)/.exec(header)[1]);
  const ySize = w * h, cSize = (w / 2) * (h / 2);
  let pos = headerEnd + 1;
  while (pos < buf.length) {
    pos = buf.indexOf(0x0a, pos) + 1; // after "FRAME...\n"
    for (let i = 0; i < ySize; i++) buf[pos + i] = Math.round(16 + gain * (buf[pos + i] - 16));
    for (let i = ySize; i < ySize + 2 * cSize; i++) buf[pos + i] = Math.round(128 + gain * (buf[pos + i] - 128));
    pos += ySize + 2 * cSize;
  }
  writeFileSync(dst, buf);
  return dst;
}

test('denied camera permission says so', { timeout: 30000 }, async () => {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/`);
  await page.waitForFunction(() => window.webeyetrackDemo?.state === 'error', null, { timeout: 20000 });
  const demo = await demoState(page);
  assert.equal(demo.errorCode, 'denied');
  assert.match(await page.textContent('#status'), /permission was denied/i);
  assert.equal(await page.isDisabled('#calibrate'), true);
  await page.close();
});

test('no camera says so', { timeout: 30000 }, async () => {
  const page = await browser.context.newPage();
  // What Chromium answers on a machine without a camera.
  await page.addInitScript(() => {
    navigator.mediaDevices.getUserMedia = () => Promise.reject(new DOMException('Requested device not found', 'NotFoundError'));
  });
  await page.goto(`${server.url}/`);
  await page.waitForFunction(() => window.webeyetrackDemo?.state === 'error', null, { timeout: 20000 });
  const demo = await demoState(page);
  assert.equal(demo.errorCode, 'no-camera');
  assert.match(await page.textContent('#status'), /No camera was found/);
  await page.close();
});

test('a camera showing no face says so', { timeout: 60000 }, async () => {
  await browser.context.grantPermissions(['camera'], { origin: server.url });
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/?model=/models/no-such-model/`);
  await page.waitForFunction(
    () => window.webeyetrackDemo?.state === 'error' || (window.webeyetrackDemo?.frames >= 3 && window.webeyetrackDemo.state === 'no-face'),
    null,
    { timeout: 50000, polling: 250 },
  );
  const demo = await demoState(page);
  assert.equal(demo.state, 'no-face', JSON.stringify(demo));
  assert.equal(demo.landmarkCount, 0);
  assert.match(await page.textContent('#status'), /No face found/);
  assert.equal(demo.guide.code, 'no-face');
  assert.equal(await page.isVisible('#gaze-dot'), false);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});

test('a badly lit face says so', { timeout: 80000 }, async () => {
  const clip = darkenY4m(makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '8']), path.join(clipDir, 'dark.y4m'), 0.2);
  const dark = await launchBrowser({ fakeVideo: clip });
  try {
    const page = await dark.context.newPage();
    await page.goto(`${server.url}/?model=/models/no-such-model/`);
    await page.waitForFunction(
      () => window.webeyetrackDemo?.state === 'error' || window.webeyetrackDemo?.guide?.code === 'too-dark' || window.webeyetrackDemo?.frames >= 12,
      null,
      { timeout: 60000, polling: 250 },
    );
    const demo = await demoState(page);
    assert.equal(demo.guide?.code, 'too-dark', JSON.stringify(demo));
    assert.ok(demo.luma < 50, `face luminance ${demo.luma}`);
    assert.match(await page.textContent('#guide'), /badly lit \(too dark/);
    assert.deepEqual(dark.blocked, []);
    await page.close();
  } finally {
    await dark.close();
  }
});
