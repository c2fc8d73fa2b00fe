// A synthetic session (webeyetrack synth session) played to Chromium as its fake webcam: the demo
// page must find 478 MediaPipe landmarks on the rendered face, with a plausible head distance,
// and nothing may be fetched outside 127.0.0.1. (Issue #3: sessions play as a fake webcam.)

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { REPO_ROOT, launchBrowser, startServer, tempDir } from './harness.js';

let server, browser, dir;

before(async () => {
  await build();
  dir = tempDir('webeyetrack-session-');
  // 2 s: a few calibration dots at 60 cm, head still; Y4M only (no WebM) to keep it quick.
  writeFileSync(
    path.join(dir, 'script.yaml'),
    [
      'seed: 3',
      'subject: grace_hopper-v002',
      'fps: 15',
      'head: {distance_cm: 60}',
      'phases:',
      '  - {type: calibration, grid: 2, dot_ms: 500}',
    ].join('\n'),
  );
  execFileSync(
    path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'),
    ['synth', 'session', '--script', path.join(dir, 'script.yaml'), '--out', path.join(dir, 'session'), '--no-webm'],
    { stdio: ['ignore', 'ignore', 'inherit'], env: { ...process.env, TF_CPP_MIN_LOG_LEVEL: '3' } },
  );
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: path.join(dir, 'session', 'session.y4m') });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('MediaPipe in Chromium tracks the synthetic session played as the webcam', { timeout: 120000 }, async () => {
  const y4m = path.join(dir, 'session', 'session.y4m');
  assert.ok(statSync(y4m).size > 0);
  assert.match(readFileSync(y4m).subarray(0, 10).toString('latin1'), /^YUV4MPEG2 /);
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/`);
  await page.waitForFunction(
    () =>
      window.webeyetrackDemo?.state === 'error' ||
      (window.webeyetrackDemo?.landmarkCount === 478 && window.webeyetrackDemo.geometryStatus === 'ok'),
    null,
    { timeout: 90000, polling: 250 },
  );
  const demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.equal(demo.state, 'tracking');
  assert.equal(demo.numFaces, 1);
  // rendered at 60 cm from the camera: the iris-scaled estimate must be in the right range
  assert.ok(demo.lastPose.distanceCm > 45 && demo.lastPose.distanceCm < 80, `distance ${demo.lastPose.distanceCm} cm`);
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
  await page.close();
});
