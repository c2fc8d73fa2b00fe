// The demo page on a fake webcam (scikit-image's astronaut): MediaPipe face_mesh must find 478
// landmarks, the geometry core must give a pose, and nothing may be fetched outside 127.0.0.1.

import assert from 'node:assert/strict';
import { rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, makeFakeWebcam, startServer, tempDir } from './harness.js';

let server, browser, clipDir;

before(async () => {
  await build(); // test what the source says, not a stale bundle
  clipDir = tempDir('webeyetrack-webcam-');
  const clip = makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '16']);
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

test('demo page tracks 478 landmarks on the fake webcam, offline', { timeout: 90000 }, async () => {
  const page = await browser.context.newPage();
  const pageErrors = [];
  page.on('pageerror', (err) => pageErrors.push(String(err)));
  await page.goto(`${server.url}/`);
  try {
    await page.waitForFunction(
      () =>
        window.webeyetrackDemo?.state === 'error' ||
        (window.webeyetrackDemo?.landmarkCount === 478 && window.webeyetrackDemo.geometryStatus === 'ok'),
      null,
      { timeout: 60000, polling: 250 },
    );
    assert.notEqual(await page.evaluate(() => window.webeyetrackDemo.state), 'error');
  } catch (err) {
    const state = await page.evaluate(() => ({ demo: window.webeyetrackDemo, status: document.getElementById('status')?.textContent }));
    throw new Error(`demo never tracked a face: ${JSON.stringify(state)}; page errors: ${pageErrors.join('; ')}`, { cause: err });
  }
  const demo = await page.evaluate(() => window.webeyetrackDemo);
  assert.equal(demo.state, 'tracking');
  assert.equal(demo.numFaces, 1);
  assert.equal(await page.textContent('#landmark-count'), '478');
  // The astronaut fills the frame height: a plausible webcam distance and an upright head.
  assert.ok(demo.lastPose.distanceCm > 15 && demo.lastPose.distanceCm < 150, `distance ${demo.lastPose.distanceCm} cm`);
  assert.ok(Math.abs(demo.lastPose.roll) < 30, `roll ${demo.lastPose.roll} deg`);
  // The eye patch was drawn (not left blank).
  const patchMean = await page.evaluate(() => {
    const c = document.getElementById('patch');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let s = 0;
    for (let i = 0; i < d.length; i += 4) s += d[i] + d[i + 1] + d[i + 2];
    return s / ((d.length / 4) * 3);
  });
  assert.ok(patchMean > 10, `eye patch looks empty (mean ${patchMean})`);
  if (process.env.WEBEYETRACK_SCREENSHOT) await page.screenshot({ path: process.env.WEBEYETRACK_SCREENSHOT, fullPage: true });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
  await page.close();
});

test('the bundled library and its geometry Web Worker agree with the main thread', async () => {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  const out = await page.evaluate(async () => {
    const wet = await import('/static/webeyetrack.js');
    const faceModel = await wet.FaceModel.load();
    // A synthetic frontal face: the canonical mesh, projected at 60 cm (iris ring added).
    const intr = wet.Intrinsics.fromFov(640, 480);
    const lm = new Float64Array(478 * 3);
    for (let i = 0; i < 468; i++) {
      const x = faceModel.vertices[3 * i], y = faceModel.vertices[3 * i + 1], z = faceModel.vertices[3 * i + 2] + 60;
      lm[3 * i] = (intr.fx * x) / z + intr.cx;
      lm[3 * i + 1] = (intr.fy * y) / z + intr.cy;
      lm[3 * i + 2] = ((z - 60) * intr.fx) / 60;
    }
    for (const [centre, a, b] of [[468, 33, 133], [473, 362, 263]]) {
      const cu = (lm[3 * a] + lm[3 * b]) / 2, cv = (lm[3 * a + 1] + lm[3 * b + 1]) / 2;
      const r = (0.6 * intr.fx) / 60;
      const ring = [[r, 0], [0, -r], [-r, 0], [0, r]];
      lm[3 * centre] = cu;
      lm[3 * centre + 1] = cv;
      ring.forEach(([du, dv], k) => {
        lm[3 * (centre + 1 + k)] = cu + du;
        lm[3 * (centre + 1 + k) + 1] = cv + dv;
      });
    }
    const main = new wet.FrameGeometry(intr, faceModel).process(lm);
    const worker = await wet.createGeometryWorker({ workerUrl: '/static/geometry_worker.js', intrinsics: { ...intr } });
    const viaWorker = await worker.process(lm);
    worker.terminate();
    return { main: { status: main.status, R: main.recon?.R, origin: main.recon?.faceOriginCm }, worker: { status: viaWorker.status, R: viaWorker.recon?.R, origin: viaWorker.recon?.faceOriginCm }, version: wet.VERSION };
  });
  assert.equal(out.main.status, 'ok');
  assert.deepEqual(out.worker, out.main);
  assert.ok(Math.abs(out.main.origin[2] - 60) < 6, `synthetic face at 60 cm measured at ${out.main.origin[2]} cm`);
  await page.close();
});

test('the optional tasks-vision backend loads its wasm from our server and reports a missing model', async () => {
  const page = await browser.context.newPage();
  const requested = [];
  page.on('request', (req) => requested.push(new URL(req.url()).pathname));
  await page.goto(`${server.url}/api/health`);
  const outcome = await page.evaluate(async () => {
    const wet = await import('/static/webeyetrack.js');
    try {
      await wet.createFaceLandmarker({ taskModelUrl: '/models/no-such-model.task' });
      return 'created';
    } catch (err) {
      return `rejected: ${err?.message ?? err}`;
    }
  });
  assert.match(outcome, /^rejected: .*could not load the model \/models\/no-such-model\.task/);
  assert.ok(requested.some((p) => /^\/vendor\/tasks-vision\/vision_wasm(_nosimd)?_internal\.js$/.test(p)), requested.join(' '));
  assert.ok(requested.includes('/models/no-such-model.task'), requested.join(' '));
  assert.deepEqual(browser.blocked, []);
  await page.close();
});

test('the harness blocks and records requests outside 127.0.0.1', async () => {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  const outcome = await page.evaluate(() =>
    fetch('https://cdn.jsdelivr.net/npm/@mediapipe/face_mesh/face_mesh.js').then(
      () => 'fetched',
      () => 'failed',
    ),
  );
  assert.equal(outcome, 'failed');
  assert.ok(browser.blocked.some((u) => u.startsWith('https://cdn.jsdelivr.net/')), `recorded: ${browser.blocked}`);
  browser.blocked.length = 0;
  await page.close();
});
