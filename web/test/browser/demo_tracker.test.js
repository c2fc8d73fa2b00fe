// The demo app at / with a gaze model, in Debian Chromium on the fake webcam (astronaut clip).
// The model is the TEST FIXTURE (tests/tracker/fixtures/test_model: random weights, NOT a gaze
// model), routed in by the test on the page's own origin, so the figures are meaningless; what is
// checked is the participant flow: the 9-point calibration and 5-point validation complete, the
// report table renders, the gaze dot is shown for 'ok' samples only, the heatmap toggles, a reload
// restores the calibration from IndexedDB, "Forget" removes it, and no request leaves 127.0.0.1.

import assert from 'node:assert/strict';
import { rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, makeFakeWebcam, routeTestModel, startServer, tempDir } from './harness.js';

let server, browser, clipDir;

before(async () => {
  await build();
  clipDir = tempDir('webeyetrack-webcam-');
  const clip = makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '60']);
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

/** Count, after the demo's own listener ran, whether the dot's visibility matched each sample. */
function watchDot() {
  const w = /** @type {any} */ (window);
  w.__dot = { ok: 0, notOk: 0, shownOk: 0, shownNotOk: 0, badPlace: 0 };
  w.webeyetrackDemoTracker.onGaze((s) => {
    const dot = document.getElementById('gaze-dot');
    const shown = !dot.hidden && getComputedStyle(dot).display !== 'none';
    if (s.state === 'ok') {
      w.__dot.ok++;
      if (shown) w.__dot.shownOk++;
      const left = parseFloat(dot.style.left), top = parseFloat(dot.style.top);
      if (Math.abs(left - (s.x + 0.5) * innerWidth) > 1 || Math.abs(top - (s.y + 0.5) * innerHeight) > 1) w.__dot.badPlace++;
    } else {
      w.__dot.notOk++;
      if (shown) w.__dot.shownNotOk++;
    }
  });
}

const URL_QUERY = '?model=/__test_model__/&user=demo-test&dotMs=1500&settleMs=300&headSpeed=20&headRot=40';

test('demo with a model: calibrate, validate, report, gaze dot, heatmap, restored after reload', { timeout: 90000 }, async (t) => {
  const page = await browser.context.newPage();
  const pageErrors = [];
  page.on('pageerror', (err) => pageErrors.push(String(err)));
  page.on('console', (msg) => { if (msg.type() === 'error') pageErrors.push(msg.text()); });
  await routeTestModel(page);
  await page.goto(`${server.url}/${URL_QUERY}`);
  await page.waitForFunction(() => window.webeyetrackDemo?.state === 'error' || !document.getElementById('calibrate').disabled, null, { timeout: 40000, polling: 200 });
  let demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.notEqual(demo.state, 'error', JSON.stringify(demo));
  assert.equal(demo.model, 'ok');
  assert.equal(demo.testFixture, true);
  assert.match(await page.textContent('#model-status'), /TEST FIXTURE/);
  assert.equal(demo.calibration, 'none');
  assert.equal(await page.isDisabled('#validate'), true);
  assert.match(await page.textContent('#controls-reason'), /Calibrate first/);
  await page.evaluate(watchDot);
  // Before calibration: samples are 'uncalibrated' and no dot is drawn.
  await page.waitForFunction(() => window.__dot.notOk >= 3, null, { timeout: 20000 });

  const t0 = Date.now();
  await page.click('#calibrate');
  await page.waitForFunction(() => window.webeyetrackDemo.calibration !== 'running', null, { timeout: 40000, polling: 200 });
  demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.equal(demo.calibration, 'done', demo.calibrationMessage);
  t.diagnostic(`calibration (9 dots) took ${Date.now() - t0} ms: ${demo.calibrationMessage}`);
  assert.match(demo.calibrationMessage, /Calibrated on 9 points .* saved/);
  await page.waitForFunction(() => window.__dot.ok >= 3, null, { timeout: 20000 });

  await page.click('#validate');
  await page.waitForFunction(() => window.webeyetrackDemo.validation !== null || /failed/.test(window.webeyetrackDemo.calibrationMessage), null, { timeout: 30000, polling: 200 });
  demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.ok(demo.validation, demo.calibrationMessage);
  assert.equal(demo.validation.points.length, 5);
  assert.ok(demo.validation.overall.samples > 0);
  assert.equal(await page.isVisible('#report-table'), true);
  const table = await page.evaluate(() => {
    const rows = (sel) => [...document.querySelectorAll(sel)].map((tr) => [...tr.children].map((c) => c.textContent));
    return { head: rows('#report-table thead tr')[0], body: rows('#report-table tbody tr'), foot: rows('#report-table tfoot tr')[0] };
  });
  assert.equal(table.body.length, 5);
  assert.deepEqual(table.head.slice(4), ['Data loss %', 'Accuracy cm', 'Accuracy °', 'Accuracy px', 'Precision cm', 'Precision °', 'Precision px']);
  assert.equal(table.foot[0], 'Overall');
  assert.equal(Number(table.foot[2]), demo.validation.overall.samples);
  assert.ok(Math.abs(Number(table.foot[6]) - demo.validation.overall.accuracy.deg) < 0.006, `${table.foot[6]} vs ${demo.validation.overall.accuracy.deg}`);
  t.diagnostic(`validation (test model, meaningless figures): overall row ${table.foot.join(' | ')}`);

  // Heatmap: off -> on (cells drawn from the 'ok' samples) -> off.
  assert.equal(await page.isVisible('#heatmap'), false);
  await page.click('#heatmap-toggle');
  await page.waitForTimeout(400);
  const heat = await page.evaluate(() => {
    const c = document.getElementById('heatmap');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let painted = 0;
    for (let i = 3; i < d.length; i += 4 * 97) if (d[i] > 0) painted++;
    return { painted, visible: !c.hidden, total: window.webeyetrackDemo.heatmap.total, pressed: document.getElementById('heatmap-toggle').getAttribute('aria-pressed') };
  });
  assert.equal(heat.visible, true);
  assert.equal(heat.pressed, 'true');
  assert.ok(heat.total > 0 && heat.painted > 0, JSON.stringify(heat));
  if (process.env.WEBEYETRACK_SCREENSHOT) await page.screenshot({ path: process.env.WEBEYETRACK_SCREENSHOT, fullPage: true });
  await page.click('#heatmap-toggle');
  assert.equal(await page.isVisible('#heatmap'), false);

  const dot = await page.evaluate(() => window.__dot);
  t.diagnostic(`gaze dot checks: ${JSON.stringify(dot)}`);
  assert.ok(dot.ok > 0 && dot.notOk > 0, JSON.stringify(dot));
  assert.equal(dot.shownOk, dot.ok, 'the dot is shown for every ok sample');
  assert.equal(dot.shownNotOk, 0, 'no dot for blink / noFace / uncalibrated samples');
  assert.equal(dot.badPlace, 0, 'the dot sits at the sample point');

  // A reload restores the calibration from IndexedDB.
  await page.reload();
  await page.waitForFunction(() => window.webeyetrackDemo?.state === 'error' || ['restored', 'none'].includes(window.webeyetrackDemo?.calibration) && !document.getElementById('calibrate').disabled, null, { timeout: 40000, polling: 200 });
  demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.equal(demo.calibration, 'restored', demo.calibrationMessage);
  await page.waitForFunction(() => window.webeyetrackDemo.samples.ok >= 2, null, { timeout: 20000 });
  assert.equal(await page.isDisabled('#validate'), false);
  // Forget: back to uncalibrated (no dot), and the saved head is gone.
  await page.evaluate(watchDot);
  await page.click('#forget');
  await page.waitForFunction(() => window.webeyetrackDemo.calibration === 'none' && window.__dot.notOk >= 3, null, { timeout: 20000 });
  assert.equal(await page.isDisabled('#validate'), true);
  assert.equal(await page.isVisible('#gaze-dot'), false);
  assert.equal(await page.evaluate(() => window.webeyetrackDemoTracker.loadCalibration()), false);

  assert.deepEqual(pageErrors, []);
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
  await page.close();
});
