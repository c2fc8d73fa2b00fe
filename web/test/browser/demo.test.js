// The demo page on a fake webcam (scikit-image's astronaut), without a gaze model: MediaPipe
// face_mesh must find 478 landmarks, the geometry core must give a pose, the page must say that no
// model is served (gaze controls disabled), and nothing may be fetched outside 127.0.0.1.

import assert from 'node:assert/strict';
import { readFileSync, rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, startServer, tempDir } from './harness.js';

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
  await page.goto(`${server.url}/?model=/models/no-such-model/`);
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
  // No model at the given URL: the page says so, the geometry view works, the gaze controls are
  // disabled with the reason, and no gaze dot is drawn for the 'uncalibrated' samples.
  await page.waitForFunction(
    () => window.webeyetrackDemo.samples.uncalibrated >= 2 && /need a gaze model/.test(document.getElementById('controls-reason').textContent),
    null,
    { timeout: 15000, polling: 100 },
  );
  Object.assign(demo, await page.evaluate(() => window.webeyetrackDemo));
  assert.equal(demo.model, 'missing');
  assert.match(await page.textContent('#model-status'), /No gaze model is available \(GET \/models\/no-such-model\/model_card\.json answered HTTP 404\)/);
  for (const id of ['#calibrate', '#validate', '#heatmap-toggle']) assert.equal(await page.isDisabled(id), true, id);
  assert.match(await page.textContent('#controls-reason'), /need a gaze model/);
  assert.equal(await page.isVisible('#gaze-dot'), false);
  assert.equal(demo.samples.ok, 0);
  assert.ok(demo.samples.uncalibrated > 0, JSON.stringify(demo.samples));
  assert.equal(await page.textContent('#gaze-state'), 'no gaze model');
  // The positioning guide: a verdict from distance, lighting and centring; the photo is well lit.
  assert.ok(['good', 'off-centre', 'too-far', 'too-near'].includes(demo.guide.code), JSON.stringify(demo.guide));
  // Read the page's verdict and the drawn one in the same instant: a new frame may change it (the
  // astronaut clip sits near the 90 cm 'too far' line), so an earlier snapshot can be stale.
  const guideNow = await page.evaluate(() => ({
    state: window.webeyetrackDemo.guide.code,
    drawn: document.getElementById('guide').getAttribute('data-code'),
  }));
  assert.equal(guideNow.drawn, guideNow.state);
  assert.ok(demo.luma > 50 && demo.luma < 215, `face luminance ${demo.luma}`);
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

test('browser landmarks agree with Python MediaPipe on the same photo (same pixel convention)', { timeout: 60000 }, async (t) => {
  const golden = JSON.parse(readFileSync(path.join(REPO_ROOT, 'tests', 'golden', 'geometry_vectors.json'), 'utf8'));
  const c = golden.cases.find((k) => k.name === 'astronaut');
  const page = await browser.context.newPage();
  // The raw RGB photo, served on our own origin by the test itself.
  await page.route('**/__test__/image.rgb.gz', (route) =>
    route.fulfill({ body: readFileSync(path.join(REPO_ROOT, 'tests', 'golden', c.image.file)), contentType: 'application/gzip' }),
  );
  await page.goto(`${server.url}/api/health`);
  const got = await page.evaluate(async ({ width, height }) => {
    const res = await fetch('/__test__/image.rgb.gz');
    const rgb = new Uint8Array(await new Response(res.body.pipeThrough(new DecompressionStream('gzip'))).arrayBuffer());
    const canvas = document.createElement('canvas');
    canvas.width = width;
    canvas.height = height;
    const img = new ImageData(width, height);
    for (let i = 0; i < width * height; i++) {
      img.data.set([rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], 255], 4 * i);
    }
    canvas.getContext('2d').putImageData(img, 0, 0);
    const wet = await import('/static/webeyetrack.js');
    const lm = await wet.createFaceLandmarker({ maxFaces: 2 });
    const r = await lm.detect(canvas);
    lm.close();
    return { ...r, landmarksPx: r.landmarksPx && Array.from(r.landmarksPx) };
  }, c.image);
  assert.equal(got.facePresent, true);
  assert.equal(got.numFaces, 1);
  assert.equal(got.width, c.image.width);
  assert.equal(got.landmarksPx.length, 478 * 3);
  let duv = 0, dz = 0, zScale = 0;
  c.landmarks_px.forEach(([u, v, z], i) => {
    duv += Math.hypot(got.landmarksPx[3 * i] - u, got.landmarksPx[3 * i + 1] - v);
    dz += Math.abs(got.landmarksPx[3 * i + 2] - z);
    zScale += Math.abs(z);
  });
  duv /= 478;
  dz /= 478;
  zScale /= 478;
  // Two builds of the same MediaPipe face model (npm 0.4 WebGL vs the 0.10.21 wheel on CPU).
  // Measured: 0.53 px and 0.36 px (mean |z| 8.4 px).
  t.diagnostic(`JS vs Python landmarks on astronaut: mean |duv| ${duv.toFixed(2)} px, mean |dz| ${dz.toFixed(2)} px, mean |z| ${zScale.toFixed(1)} px`);
  assert.ok(duv < 2, `mean landmark distance ${duv.toFixed(2)} px`);
  assert.ok(dz < 2 && dz < 0.25 * zScale, `mean |dz| ${dz.toFixed(2)} px vs mean |z| ${zScale.toFixed(2)} px`);
  await page.close();
});

test('the bundled library and the tracker worker (one RPC, features in the result) agree with the main thread', async () => {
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
    const rpc = wet.createRpc(new Worker('/static/tracker_worker.js', { type: 'module' }), { name: 'tracker' });
    await rpc.call('init', { modelUrl: null, backend: 'cpu', wasmBase: '/vendor/tfjs-backend-wasm/', faceGeometryUrl: new URL('/assets/face_geometry.json', location.href).href, screen: { widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080 } });
    await rpc.call('configure', { intrinsics: { fx: intr.fx, fy: intr.fy, cx: intr.cx, cy: intr.cy, width: 640, height: 480 } });
    const r = await rpc.call('process', { t: 0, landmarksPx: lm, numFaces: 1, features: true });
    const unknown = await rpc.call('nope').then(() => 'answered', (e) => e.message);
    rpc.close();
    const f = r.features;
    const R = [0, 1, 2].map((i) => f.R.slice(3 * i, 3 * i + 3));
    return {
      main: { status: main.status, R: main.recon?.R, origin: main.recon?.faceOriginCm },
      worker: { status: f.status, R, origin: f.faceOriginCm },
      state: r.sample.state, landmarks: f.landmarksPx.length, unknown, version: wet.VERSION,
    };
  });
  assert.equal(out.main.status, 'ok');
  assert.deepEqual(out.worker, out.main);
  assert.equal(out.state, 'uncalibrated', 'no model: a measured face is uncalibrated');
  assert.equal(out.landmarks, 478 * 3);
  assert.match(out.unknown, /unknown request 'nope'/);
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
