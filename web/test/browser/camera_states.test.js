// The demo's camera messages: a denied permission and a camera without a face each give a clear,
// specific state (a fake camera without a clip shows Chromium's synthetic test pattern).

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';

import { launchBrowser, startServer } from './harness.js';

let server, browser;

before(async () => {
  server = await startServer();
  // Fake device but no fake UI: the permission prompt is dismissed unless the test grants it.
  browser = await launchBrowser({ fakeUi: false });
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

const demoState = (page) => page.evaluate(() => window.webeyetrackDemo);

test('denied camera permission says so', { timeout: 30000 }, async () => {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/`);
  await page.waitForFunction(() => window.webeyetrackDemo?.state === 'error', null, { timeout: 20000 });
  const demo = await demoState(page);
  assert.equal(demo.errorCode, 'denied');
  assert.match(await page.textContent('#status'), /permission was denied/i);
  await page.close();
});

test('a camera showing no face says so', { timeout: 60000 }, async () => {
  await browser.context.grantPermissions(['camera'], { origin: server.url });
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/`);
  await page.waitForFunction(
    () => window.webeyetrackDemo?.state === 'error' || (window.webeyetrackDemo?.frames >= 3 && window.webeyetrackDemo.state === 'no-face'),
    null,
    { timeout: 50000, polling: 250 },
  );
  const demo = await demoState(page);
  assert.equal(demo.state, 'no-face', JSON.stringify(demo));
  assert.equal(demo.landmarkCount, 0);
  assert.match(await page.textContent('#status'), /No face found/);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});
