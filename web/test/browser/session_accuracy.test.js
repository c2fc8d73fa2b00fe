// Accuracy of the shipped BlazeGaze model through the whole browser pipeline, on a synthetic
// session played frame by frame (web/test/browser/session_compare.js): calibrate on 9 dots,
// validate on 5 later dots, with the head swaying naturally. Also the same session through
// `webeyetrack track` in Python: same pipeline, so the same answers (within 25 %).
//
// Bounds (stated in README "Figures"): validation accuracy at most ACCURACY_BOUND_CM and at most
// half the error of always answering the screen centre on the same dots; no request leaves
// 127.0.0.1.

import assert from 'node:assert/strict';
import { existsSync, rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, startServer, tempDir } from './harness.js';
import {
  TRAINED_MODEL_DIR, centreBaselineCm, dotWindows, readSession, renderSession, scoreWindows, trackBrowser, trackPython,
} from './session_compare.js';

// measured 2.01 cm in Chromium, 1.85 cm in Python (grace_hopper-v093 is not in the training set)
export const ACCURACY_BOUND_CM = 4.0;
let server, browser, dir;

before(async () => {
  await build();
  dir = tempDir('webeyetrack-accuracy-');
  server = await startServer();
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('shipped model: browser validation accuracy within the bound and within 25 % of Python', {
  timeout: 900000, skip: !existsSync(path.join(TRAINED_MODEL_DIR, 'model_card.json')) && 'no trained model in models_tfjs/blazegaze',
}, async () => {
  const script = { seed: 11, subject: 'grace_hopper-v093', fps: 15, width: 640, height: 480, hfov_deg: 60,
    screen: { width_cm: 34, height_cm: 19, camera_offset_cm: 1 },
    phases: [{ type: 'calibration', grid: 3, dot_ms: 1500, margin: 0.1 }, { type: 'validation', points: 5, dot_ms: 1500, margin: 0.1 }] };
  const session = readSession(renderSession(script, path.join(dir, 'session')));
  const calib = dotWindows(session.truth, 'calibration');
  const valid = dotWindows(session.truth, 'validation');
  assert.equal(calib.length, 9);
  assert.equal(valid.length, 5);
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  const js = scoreWindows((await trackBrowser(page, session, calib, TRAINED_MODEL_DIR)).samples, valid, session.script).overall;
  const py = scoreWindows(trackPython(session, calib, TRAINED_MODEL_DIR).samples, valid, session.script).overall;
  const centre = centreBaselineCm(valid, session.script);
  const msg = `browser ${js.accuracy.cm.toFixed(2)} cm (${js.accuracy.deg.toFixed(2)} deg), python ${py.accuracy.cm.toFixed(2)} cm, screen centre ${centre.toFixed(2)} cm, data loss ${js.dataLossPct.toFixed(1)} %`;
  console.log(msg);
  assert.ok(js.dataLossPct < 20, msg);
  assert.ok(js.accuracy.cm <= ACCURACY_BOUND_CM, msg);
  assert.ok(js.accuracy.cm <= 0.5 * centre, msg);
  assert.ok(Math.abs(js.accuracy.cm / py.accuracy.cm - 1) <= 0.25, msg);
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
});
