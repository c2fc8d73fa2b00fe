// The jsPsych example (/examples/jspsych/, web/src/integrations/jspsych.js) end to end on the fake
// webcam (a still face, zoomed so that the positioning guide says "good"), opened with a study's
// participant link: camera + guide -> calibration (on-device personalisation, saved) -> validation
// with its recalibration loop -> a reading page and a free-viewing image recorded by the
// `webeyetrack` extension -> the session uploaded to the study server.
//
// Coordinates: the fake face is a still photograph (the clip repeats one frame), so after calibration
// every answer is the same physical point, which the personalisation puts at the centroid of the
// calibration dots: the viewport's centre in page px. The trial samples must sit there (within the validation's own
// accuracy, plus a margin); in screen px (the tracker's xPx, 1920 x 1080 here) they would not.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { zoomY4m } from './fake_clip.js';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, startServer, tempDir } from './harness.js';

let server, browser, clipDir, researcher;

before(async () => {
  await build();
  clipDir = tempDir('webeyetrack-webcam-');
  const clip = zoomY4m(makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '60']), path.join(clipDir, 'closeup.y4m'), { cx: 0.47, cy: 0.27, zoom: 1.8, still: true });
  server = await startServer();
  const out = execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['admin', '--data-dir', server.dataDir, 'create-researcher', 'jspsych-test'], { encoding: 'utf8' });
  researcher = out.trim().split('\n').pop().trim();
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

async function api(method, url, body) {
  const r = await fetch(`${server.url}${url}`, {
    method, headers: { Authorization: `Bearer ${researcher}`, 'Content-Type': 'application/json' }, body: body ? JSON.stringify(body) : undefined,
  });
  const text = await r.text();
  assert.ok(r.ok, `${method} ${url}: ${r.status} ${text}`);
  return JSON.parse(text);
}

// WEBEYETRACK_SCREENSHOTS=DIR keeps the camera-guide and reading-page screenshots there (docs/jspsych/).
const SHOTS = process.env.WEBEYETRACK_SCREENSHOTS || null;

test('/examples/jspsych/ end to end: trial data in viewport px, fixations, targets, recalibration loop, upload', { timeout: 300000 }, async (t) => {
  const study = await api('POST', '/api/studies', { name: 'jsPsych example' });
  const [link] = await api('POST', `/api/studies/${study.id}/links`, { count: 1 });
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  const threshold = 3;
  await page.goto(`${server.url}/examples/jspsych/?points=5&dotMs=1100&recalibrations=1&imageMs=3000&thresholdDeg=${threshold}#${link.token}`);
  await page.waitForSelector('#webeyetrack-init-continue:not([disabled])', { timeout: 90000 });
  if (SHOTS) await page.screenshot({ path: path.join(SHOTS, 'jspsych_camera_guide.png') });
  await page.click('#webeyetrack-init-continue');
  await page.waitForSelector('#reading-text', { timeout: 150000 });
  await page.waitForTimeout(3000);
  if (SHOTS) await page.screenshot({ path: path.join(SHOTS, 'jspsych_reading.png') });
  const rect = await page.evaluate(() => document.querySelector('#reading-text').getBoundingClientRect().toJSON());
  await page.click('#jspsych-html-button-response-btngroup button');
  await page.waitForSelector('body[data-finished="true"]', { timeout: 60000 });
  const { data, upload, viewport } = await page.evaluate(() => ({ data: window.experimentData, upload: window.uploadSummary, viewport: [innerWidth, innerHeight] }));
  assert.deepEqual(viewport, [1100, 900]);

  const [init, cal, val, reading, image] = data;
  assert.equal(data.length, 5);
  assert.equal(init.advice, 'good');
  assert.equal(init.landmarks, 'worker:cpu');
  assert.equal(cal.points.length, 5);
  assert.ok(cal.samples > 0 && cal.saved, JSON.stringify(cal));
  // Validation: the figures, and the loop: passed iff under the threshold, else recalibrated up to the limit.
  for (const k of ['accuracy_deg', 'accuracy_cm', 'precision_deg', 'precision_cm', 'data_loss_pct']) assert.ok(Number.isFinite(val[k]), `${k}: ${val[k]}`);
  assert.equal(val.passed, val.accuracy_deg <= threshold);
  assert.equal(val.attempts, val.passed ? val.recalibrations + 1 : 2);
  assert.equal(val.history.length, val.attempts);
  assert.equal(val.per_point.length, 5);
  // ...and in the same coordinates: the answer is constant (the face does not look at the dots), so the
  // validation's accuracy is the mean distance of its dots from the answer (about 400 px here).
  const answer = [0, 1].map((k) => reading.webeyetrack_samples.filter((x) => x.state === 'ok').reduce((a, x, _, arr) => a + (k ? x.y : x.x) / arr.length, 0));
  const expectedPx = val.per_point.reduce((a, p) => a + Math.hypot(p.x - answer[0], p.y - answer[1]), 0) / val.per_point.length;
  assert.ok(Math.abs(val.accuracy_px - expectedPx) <= 0.15 * expectedPx, `validation accuracy ${val.accuracy_px} px, dots ${Math.round(expectedPx)} px from the answer`);

  const centre = [viewport[0] / 2, viewport[1] / 2];
  // Allowed offset from the centroid of the calibration dots (the viewport's centre): 60 px (measured:
  // 0 to 21 px over runs; the correction's ridge does not move the answer all the way). The same point
  // in screen px, or with an axis flipped, would be hundreds of px away.
  const tolPx = 60;
  for (const [trial, selector] of [[reading, '#reading-text'], [image, '#jspsych-image-keyboard-response-stimulus']]) {
    const s = trial.webeyetrack_samples;
    assert.ok(s.length >= 20, `${trial.task}: ${s.length} samples`);
    assert.ok(s.every((x, i) => x.t >= 0 && (i === 0 || x.t >= s[i - 1].t)), `${trial.task}: times from the trial's start, increasing`);
    assert.ok(s.every((x) => ['ok', 'blink', 'noFace', 'uncalibrated'].includes(x.state)));
    const ok = s.filter((x) => x.state === 'ok');
    assert.ok(ok.length >= 0.8 * s.length, `${trial.task}: ${ok.length} of ${s.length} samples ok`);
    assert.ok(s.every((x) => (x.state === 'ok') === (x.x !== null && x.y !== null)), 'positions only on ok samples');
    const mean = [0, 1].map((k) => ok.reduce((a, x) => a + (k ? x.y : x.x), 0) / ok.length);
    const off = Math.hypot(mean[0] - centre[0], mean[1] - centre[1]);
    t.diagnostic(`${trial.task}: ${s.length} samples (${ok.length} ok), ${trial.webeyetrack_fixations.length} fixations, mean gaze ${mean.map(Math.round)} px, ${Math.round(off)} px from the centre (allowed ${Math.round(tolPx)}); validation ${val.accuracy_deg} deg / ${val.accuracy_px} px after ${val.attempts} attempt(s)`);
    assert.ok(off <= tolPx, `${trial.task}: mean gaze (${mean.map(Math.round)}) is ${Math.round(off)} px from the viewport centre (allowed ${Math.round(tolPx)})`);
    const box = trial.webeyetrack_targets[selector];
    assert.ok(box && box.width > 0 && box.height > 0, `${trial.task}: target box ${JSON.stringify(trial.webeyetrack_targets)}`);
    assert.ok(Array.isArray(trial.webeyetrack_fixations));
    for (const f of trial.webeyetrack_fixations) assert.ok(f.duration >= 60 && Number.isFinite(f.x) && Number.isFinite(f.y), JSON.stringify(f));
  }
  assert.deepEqual(reading.webeyetrack_targets['#reading-text'], { ...rect, top: rect.top, right: rect.right, bottom: rect.bottom, left: rect.left });
  for (const trial of [reading, image]) {
    const fx = trial.webeyetrack_fixations;
    assert.ok(fx.length >= 1, `${trial.task}: a still gaze makes fixations`);
    assert.ok(fx.filter((f) => f.ongoing).length <= 1 && (fx.at(-1).ongoing || !fx.some((f) => f.ongoing)), 'only the last one may be ongoing');
  }
  assert.ok(image.rt === null && image.webeyetrack_samples.at(-1).t <= 3000 + 200);

  // The upload: a completed session with every sample, markers for the trials, calibration and validation.
  assert.ok(upload?.session, JSON.stringify(upload));
  assert.deepEqual(upload.errors, []);
  const sessions = await api('GET', `/api/studies/${study.id}/sessions`);
  assert.equal(sessions.length, 1);
  const [sess] = sessions;
  assert.equal(sess.status, 'completed');
  assert.match(sess.gaze_source, /^webeyetrack-jspsych /);
  assert.equal(sess.n_samples, upload.sent.samples);
  assert.ok(sess.n_samples >= reading.webeyetrack_samples.length + image.webeyetrack_samples.length);
  assert.ok(sess.n_markers >= 2 * 5, `${sess.n_markers} markers`);
  const report = await api('GET', `/api/sessions/${sess.id}/report`);
  assert.ok(report.validation, 'the validation reached the server');
  // The server computes the accuracy from the raw validation samples uploaded: the same figure (measured: equal
  // to 0.01 deg) means the upload's normalised coordinates and screen are the page's.
  const serverDeg = report.validation.accuracy_deg;
  t.diagnostic(`validation accuracy: plugin ${val.accuracy_deg} deg, server ${serverDeg} deg`);
  assert.ok(Math.abs(serverDeg - val.accuracy_deg) <= 0.05 * val.accuracy_deg, `server ${serverDeg} deg vs plugin ${val.accuracy_deg} deg`);
  assert.deepEqual(browser.blocked, []);
  assert.deepEqual(errors, []);
  await page.close();
});

test('a second visit reuses the saved calibration (use_saved) and passes a lenient validation at once', { timeout: 240000 }, async () => {
  // Same browser profile as the first test, so its IndexedDB holds the calibration saved there.
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  await page.goto(`${server.url}/examples/jspsych/?useSaved=1&dotMs=1000&recalibrations=2&imageMs=1500&thresholdDeg=45`);
  await page.waitForSelector('#webeyetrack-init-continue:not([disabled])', { timeout: 90000 });
  await page.click('#webeyetrack-init-continue');
  await page.waitForSelector('#reading-text', { timeout: 90000 });
  await page.waitForTimeout(1500);
  await page.click('#jspsych-html-button-response-btngroup button');
  await page.waitForSelector('body[data-finished="true"]', { timeout: 60000 });
  const { data, upload } = await page.evaluate(() => ({ data: window.experimentData, upload: window.uploadSummary }));
  const [, cal, val, reading] = data;
  assert.equal(cal.source, 'saved', 'the calibration saved by the first visit was loaded');
  assert.deepEqual(cal.points, []);
  assert.ok(val.accuracy_deg <= 45 && val.passed, `accuracy ${val.accuracy_deg} deg`);
  assert.equal(val.attempts, 1, 'passed at once: no recalibration');
  assert.equal(val.recalibrations, 0);
  assert.ok(reading.webeyetrack_samples.filter((x) => x.state === 'ok').length >= 10, 'calibrated gaze from the restored head');
  assert.equal(upload, null, 'no participant link: nothing uploaded');
  assert.deepEqual(browser.blocked, []);
  assert.deepEqual(errors, []);
  await page.close();
});
