// The WebGazer drop-in (web/src/integrations/webgazer.js, /static/webgazer.js) under jsPsych's own
// WebGazer extension (@jspsych/extension-webgazer 1.2.0) and plugins (plugin-webgazer-init-camera,
// -calibrate, -validate 2.1.0), unchanged from npm: the stock experiment at /examples/webgazer/
// runs to the end on the fake webcam; the init-camera plugin's button is enabled by our face box;
// the calibrate plugin's recordScreenPosition calls become WebEyeTrack calibration points and an
// on-device personalisation; the validate plugin and the extension record our samples
// (`webgazer_data` holds the tracker's own 'ok' samples in viewport px).

import assert from 'node:assert/strict';
import { rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { zoomY4m } from './fake_clip.js';
import { launchBrowser, makeFakeWebcam, startServer, tempDir } from './harness.js';

let server, browser, clipDir;

before(async () => {
  await build();
  clipDir = tempDir('webeyetrack-webcam-');
  // A close-up: the face centred at about 50 cm, so that the positioning guide says "good".
  const clip = zoomY4m(makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '60']), path.join(clipDir, 'closeup.y4m'), { cx: 0.47, cy: 0.27, zoom: 1.8 });
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

test('a stock jsPsych + WebGazer experiment runs on the drop-in; webgazer_data holds our samples', { timeout: 240000 }, async () => {
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  await page.goto(`${server.url}/examples/webgazer/`);
  // init-camera: the button is enabled once our face box turns green (the guide says 'good').
  await page.waitForSelector('#jspsych-wg-cont:not([disabled])', { timeout: 90000 });
  if (process.env.WEBEYETRACK_SCREENSHOTS) await page.screenshot({ path: path.join(process.env.WEBEYETRACK_SCREENSHOTS, 'webgazer_dropin_init_camera.png') });
  const beforeCal = await page.evaluate(async () => ({
    calibration: window.webgazer.calibration,
    prediction: await window.webgazer.getCurrentPrediction(),
    box: document.querySelector('#webgazerFaceFeedbackBox').style.borderColor,
    video: Boolean(document.querySelector('#webgazerVideoFeed')?.srcObject),
    state: window.webgazer.webeyetrack.lastSample.state,
  }));
  assert.equal(beforeCal.box, 'green');
  assert.ok(beforeCal.video, 'the preview shows the camera');
  assert.equal(beforeCal.prediction, null, 'no prediction before calibration');
  assert.equal(beforeCal.state, 'uncalibrated');
  assert.equal(beforeCal.calibration.points, 0);
  // From here on, keep the tracker's own 'ok' samples in viewport px, to compare with webgazer_data.
  await page.evaluate(() => {
    window.ours = new Set();
    window.webgazer.webeyetrack.onGaze((s) => {
      if (s.state === 'ok') window.ours.add(`${Math.round((s.x + 0.5) * innerWidth)},${Math.round((s.y + 0.5) * innerHeight)}`);
    });
  });
  await page.click('#jspsych-wg-cont');
  // calibrate (5 dwells) and validate (5 points) run by themselves; then the extension's trial.
  await page.waitForSelector('#target', { timeout: 120000 });
  const afterCal = await page.evaluate(() => window.webgazer.calibration);
  assert.equal(afterCal.points, 5, `calibration points from recordScreenPosition: ${JSON.stringify(afterCal)}`);
  assert.ok(afterCal.personalised >= 1 && afterCal.saved >= 1, JSON.stringify(afterCal));
  assert.equal(afterCal.lastError, null);
  await page.waitForTimeout(2500);
  await page.click('#jspsych-html-button-response-btngroup button');
  await page.waitForSelector('body[data-finished="true"]', { timeout: 30000 });
  const { data, ours, viewport } = await page.evaluate(() => ({ data: window.experimentData, ours: [...window.ours], viewport: [innerWidth, innerHeight] }));

  assert.equal(data.length, 4);
  const validation = data[2];
  assert.equal(validation.raw_gaze.length, 5);
  assert.ok(validation.raw_gaze.every((g) => g.length > 0), `validation samples per point: ${validation.raw_gaze.map((g) => g.length)}`);
  const trial = data[3];
  const gaze = trial.webgazer_data;
  assert.ok(gaze.length >= 30, `${gaze.length} samples in a ${trial.rt} ms trial`);
  const oursSet = new Set(ours);
  for (const g of gaze) {
    assert.ok(Number.isFinite(g.x) && Number.isFinite(g.y) && Number.isFinite(g.t), JSON.stringify(g));
    assert.ok(oursSet.has(`${g.x},${g.y}`), `webgazer_data point ${g.x},${g.y} is not one of the tracker's samples`);
  }
  // t: when the sample arrived, ms from the trial start (the first one may predate the start by a frame)
  assert.ok(gaze[0].t > -200 && gaze.every((g, i) => i === 0 || g.t >= gaze[i - 1].t), `times: ${gaze.slice(0, 5).map((g) => g.t)}`);
  assert.ok(new Set(gaze.map((g) => `${g.x},${g.y}`)).size > 3, 'the samples change over the trial');
  // Viewport px: the page is 1100 x 900; a calibrated answer lands on (or near) it.
  const inside = gaze.filter((g) => g.x > -0.25 * viewport[0] && g.x < 1.25 * viewport[0] && g.y > -0.25 * viewport[1] && g.y < 1.25 * viewport[1]);
  assert.ok(inside.length >= 0.9 * gaze.length, `${inside.length} of ${gaze.length} samples near the viewport`);
  const box = trial.webgazer_targets['#target'];
  assert.ok(box && box.width > 0 && box.height > 0, JSON.stringify(trial.webgazer_targets));

  // WebGazer's click calibration: after clearData(), clicks on the page (mouse listeners on) are
  // calibration clicks of the tracker (the frames just before each click), and personalise it again.
  const clicks = await page.evaluate(async () => {
    window.webgazer.clearData();
    await window.webgazer.settled();
    const cleared = { ...window.webgazer.calibration, prediction: await window.webgazer.getCurrentPrediction() };
    window.webgazer.addMouseEventListeners();
    return cleared;
  });
  assert.equal(clicks.points + clicks.clicks + clicks.personalised, 0);
  await page.waitForTimeout(500);
  assert.equal(await page.evaluate(() => window.webgazer.webeyetrack.lastSample.state), 'uncalibrated', 'clearData forgets the calibration');
  for (const [x, y] of [[150, 150], [950, 150], [550, 450], [150, 750], [950, 750]]) {
    await page.waitForTimeout(700);
    await page.mouse.click(x, y);
  }
  const afterClicks = await page.evaluate(async () => {
    await window.webgazer.settled();
    await new Promise((r) => setTimeout(r, 500));
    return { ...window.webgazer.calibration, prediction: await window.webgazer.getCurrentPrediction() };
  });
  assert.equal(afterClicks.clicks, 5, JSON.stringify(afterClicks));
  assert.equal(afterClicks.points, 0, 'single clicks are clicks, not dwells');
  assert.ok(afterClicks.personalised >= 1 && afterClicks.lastError === null, JSON.stringify(afterClicks));
  assert.ok(afterClicks.prediction && Number.isFinite(afterClicks.prediction.x), 'calibrated again by clicks');
  assert.deepEqual(browser.blocked, []);
  assert.deepEqual(errors, []);
  await page.close();
});
