// The CPU landmark path in Debian Chromium (--disable-gpu): the bundled landmark worker
// (landmark_worker.js, TF.js wasm) on the golden photos gives the same 478 landmarks as Python's
// MediaPipe FaceMesh (tests/golden: static mode and tracking), and the tracker runs on either
// landmark path ('cpu' in a worker, 'face_mesh' on WebGL on the main thread), with 'auto' picking
// the CPU path where WebGL is software-rendered. Served without isolation (--cross-origin-isolation
// off) the mesh runs one onnxruntime thread; served as the server's default (auto: every page but a
// participant page with stimuli from elsewhere is cross-origin isolated) it may run two, with the same
// landmarks, and 'auto' takes two from 4 logical cores. No request leaves 127.0.0.1.

import assert from 'node:assert/strict';
import { readFileSync, rmSync } from 'node:fs';
import path from 'node:path';
import { gunzipSync } from 'node:zlib';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { chooseMeshThreads } from '../../src/landmarks/cpu_landmarker.js';
import { launchBrowser, makeFakeWebcam, REPO_ROOT, routeTestModel, startServer, tempDir } from './harness.js';

const GOLDEN = path.join(REPO_ROOT, 'tests', 'golden');
let server, browser, clipDir;

before(async () => {
  await build();
  clipDir = tempDir('webeyetrack-lmk-');
  const clip = makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '30']);
  server = await startServer({ isolation: 'off' });
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

const median = (a) => [...a].sort((x, y) => x - y)[a.length >> 1];

test('landmark worker in Chromium: the same landmarks as Python FaceMesh on the golden images', { timeout: 240000 }, async () => {
  const golden = JSON.parse(readFileSync(path.join(GOLDEN, 'geometry_vectors.json'), 'utf8'));
  const tracked = JSON.parse(readFileSync(path.join(GOLDEN, 'landmark_vectors.json'), 'utf8'));
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${server.url}/api/health`);
  for (const c of golden.cases.filter((g) => ['astronaut', 'grace_hopper_rotm15'].includes(g.name))) {
    const rgb = [...gunzipSync(readFileSync(path.join(GOLDEN, c.image.file)))];
    const out = await page.evaluate(async ({ rgb, width, height, frames }) => {
      const rgba = new Uint8ClampedArray(width * height * 4);
      for (let i = 0; i < width * height; i++) {
        rgba[4 * i] = rgb[3 * i];
        rgba[4 * i + 1] = rgb[3 * i + 1];
        rgba[4 * i + 2] = rgb[3 * i + 2];
        rgba[4 * i + 3] = 255;
      }
      // the landmark worker on the one RPC envelope (rpc.js): {rpc: 1, id, type, fields}
      const call = (w, id, type, fields, transfer = []) => new Promise((resolve, reject) => {
        const on = (ev) => {
          if (ev.data?.rpc !== 1 || ev.data.id !== id) return;
          w.removeEventListener('message', on);
          if (ev.data.ok) resolve(ev.data.result);
          else reject(new Error(ev.data.error.message));
        };
        w.addEventListener('message', on);
        w.postMessage({ rpc: 1, id, type, fields }, transfer);
      });
      const run = async (staticImageMode, n) => {
        const w = new Worker('/static/landmark_worker.js', { type: 'module' });
        const info = await call(w, 1, 'init', { modelBase: '/assets/landmarks/', wasmBase: '/vendor/tfjs-backend-wasm/', staticImageMode });
        let r;
        for (let k = 0; k < n; k++) {
          const bitmap = await createImageBitmap(new ImageData(rgba.slice(), width, height));
          r = await call(w, 2 + k, 'detect', { bitmap, t: k * 33 }, [bitmap]);
        }
        w.terminate();
        return { info, result: { ...r.result, landmarksPx: Array.from(r.result.landmarksPx ?? []) }, pixels: r.pixels.width * r.pixels.height };
      };
      return { still: await run(true, 1), tracked: await run(false, frames) };
    }, { rgb, width: c.image.width, height: c.image.height, frames: tracked.tracked_frames });
    assert.equal(out.still.info.backend, 'wasm');
    assert.equal(out.still.pixels, c.image.width * c.image.height, 'the frame comes back for the tracker worker');
    const score = (px, ref) => {
      const d = ref.map((p, i) => Math.hypot(px[3 * i] - p[0], px[3 * i + 1] - p[1]));
      return { median: median(d), iris: [d[468], d[473]] };
    };
    const s = score(out.still.result.landmarksPx, c.landmarks_px);
    assert.ok(s.median <= 1 && s.iris.every((x) => x <= 0.5), `${c.name} static: median ${s.median.toFixed(3)} px, iris ${s.iris.map((x) => x.toFixed(3))}`);
    assert.ok(out.still.result.detected);
    const ref = tracked.cases.find((x) => x.name === c.name).tracked_px;
    const t = score(out.tracked.result.landmarksPx, ref);
    assert.ok(t.median <= 1 && t.iris.every((x) => x <= 0.5), `${c.name} tracked: median ${t.median.toFixed(3)} px, iris ${t.iris.map((x) => x.toFixed(3))}`);
    assert.equal(out.tracked.result.detected, false, 'after the first frame the mesh follows its own region');
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test('the tracker runs on both landmark paths; auto picks the CPU path on software WebGL', { timeout: 300000 }, async () => {
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await routeTestModel(page);
  await page.goto(`${server.url}/api/health`);
  const r = await page.evaluate(async () => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const out = {};
    for (const [key, landmarks, meshRuntime] of [['auto', 'auto', undefined], ['cpu', 'cpu', undefined], ['cpuTfjs', 'cpu', 'tfjs'], ['face_mesh', 'face_mesh', undefined]]) {
      const tracker = await WebEyeTrack.create({ modelUrl: '/__test_model__/', landmarks, meshRuntime });
      const seen = [];
      await tracker.start();
      await new Promise((resolve) => { const off = tracker.onGaze((s) => { seen.push(s); if (seen.length >= 8) { off(); resolve(); } }); });
      const mem = await tracker.memory();
      out[key] = {
        info: tracker.info.landmarks, withPose: seen.filter((s) => s.headPose).length, states: seen.map((s) => s.state),
        timings: tracker.lastTimings, landmarkTensors: mem.landmarks?.numTensors ?? null,
      };
      await tracker.dispose();
    }
    const gone = '/no-such-landmark-models/';
    const fell = await WebEyeTrack.create({ modelUrl: '/__test_model__/', landmarks: 'auto', landmarkModelBase: gone });
    out.missing = { auto: fell.info.landmarks };
    await fell.dispose();
    out.missing.cpu = await WebEyeTrack.create({ modelUrl: '/__test_model__/', landmarks: 'cpu', landmarkModelBase: gone })
      .then((t) => t.dispose().then(() => 'created'), (err) => String(err?.message ?? err));
    return out;
  });
  // the mesh on onnxruntime-web by default (its wasm and the ONNX mesh served by our server), TF.js on request
  const onnx = { where: 'worker', backend: 'cpu', meshRuntime: 'onnx', meshRuntimeReason: 'auto: onnxruntime-web started', meshThreads: 1, meshThreadsReason: 'auto: not cross-origin isolated, one thread', isolated: false };
  assert.deepEqual(r.auto.info, onnx, 'headless --disable-gpu has software WebGL: auto = cpu');
  assert.deepEqual(r.cpu.info, onnx);
  assert.deepEqual(r.cpuTfjs.info, { where: 'worker', backend: 'cpu', meshRuntime: 'tfjs', meshRuntimeReason: 'requested', meshThreads: 1, meshThreadsReason: 'the TF.js mesh', isolated: false });
  assert.deepEqual(r.face_mesh.info, { where: 'main', backend: 'face_mesh' });
  for (const k of ['cpu', 'cpuTfjs', 'face_mesh']) {
    assert.ok(r[k].withPose >= 6, `${k}: a face with head pose on most frames (${r[k].states})`);
    assert.ok(r[k].timings.latency.count > 0 && Number.isFinite(r[k].timings.latency.p50), `${k}: latency measured`);
  }
  assert.ok(Number.isInteger(r.cpu.landmarkTensors) && r.cpu.landmarkTensors > 0, 'the landmark worker reports its tensors');
  // models missing: 'auto' falls back to face_mesh and says why; an explicit 'cpu' fails create()
  assert.equal(r.missing.auto.backend, 'face_mesh');
  assert.match(r.missing.auto.fallback, /could not load the (detector|mesh) model/);
  assert.match(r.missing.cpu, /CPU landmarks could not start: .*could not load the (detector|mesh) model .*build-assets/);
  assert.equal(r.face_mesh.landmarkTensors, null);
  assert.deepEqual(errors.filter((e) => !/no-such-landmark-models/.test(e)), []);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});

test('served with the default isolation: the mesh runs on 2 onnxruntime threads with the same landmarks, auto picks by cores, and the tracker tracks', { timeout: 240000 }, async () => {
  const iso = await startServer(); // --cross-origin-isolation auto
  const page = await browser.context.newPage();
  const errors = [];
  const wasmFetched = [];
  page.on('request', (q) => { if (/\.wasm(\?|$)/.test(q.url())) wasmFetched.push(new URL(q.url()).pathname.split('/').pop()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  try {
    await routeTestModel(page);
    await page.goto(`${iso.url}/api/health`);
    const golden = JSON.parse(readFileSync(path.join(GOLDEN, 'geometry_vectors.json'), 'utf8'));
    const c = golden.cases.find((g) => g.name === 'astronaut');
    const rgb = [...gunzipSync(readFileSync(path.join(GOLDEN, c.image.file)))];
    const r = await page.evaluate(async ({ rgb, width, height }) => {
      const rgba = new Uint8ClampedArray(width * height * 4);
      for (let i = 0; i < width * height; i++) {
        for (let k = 0; k < 3; k++) rgba[4 * i + k] = rgb[3 * i + k];
        rgba[4 * i + 3] = 255;
      }
      const { createLandmarkStage, WebEyeTrack } = await import('/static/webeyetrack.js');
      const stage = await createLandmarkStage({ landmarks: 'cpu', meshThreads: 2 });
      // the stage's first frame runs the detector and then the mesh, as static mode does
      const bitmap = await createImageBitmap(new ImageData(rgba, width, height));
      const { result } = await stage.detect(bitmap, 0);
      const info = stage.info;
      stage.close();
      const tracker = await WebEyeTrack.create({ modelUrl: '/__test_model__/', landmarks: 'cpu' }); // meshThreads 'auto'
      const seen = [];
      await tracker.start();
      await new Promise((resolve) => { const off = tracker.onGaze((s) => { seen.push(s); if (seen.length >= 8) { off(); resolve(); } }); });
      const trackerInfo = tracker.info.landmarks;
      await tracker.dispose();
      return { isolated: self.crossOriginIsolated, cores: navigator.hardwareConcurrency, info, landmarksPx: Array.from(result.landmarksPx ?? []), trackerInfo, withPose: seen.filter((s) => s.headPose).length };
    }, { rgb, width: c.image.width, height: c.image.height });
    assert.equal(r.isolated, true, 'COOP + COEP from webeyetrack serve (isolation auto, the default)');
    assert.equal(r.info.meshThreads, 2);
    assert.equal(r.info.isolated, true);
    assert.equal(r.info.meshRuntime, 'onnx');
    const d = c.landmarks_px.map((p, i) => Math.hypot(r.landmarksPx[3 * i] - p[0], r.landmarksPx[3 * i + 1] - p[1]));
    assert.ok(median(d) <= 1 && d[468] <= 0.5 && d[473] <= 0.5, `2 threads: median ${median(d).toFixed(3)} px, iris ${d[468].toFixed(3)} / ${d[473].toFixed(3)}`);
    // auto on an isolated page: two threads from 4 logical cores (a core free for the second), else one
    const want = chooseMeshThreads({ crossOriginIsolated: true, hardwareConcurrency: r.cores });
    assert.deepEqual({ threads: r.trackerInfo.meshThreads, reason: r.trackerInfo.meshThreadsReason }, want);
    assert.ok(r.withPose >= 6, `a face with head pose on most frames (${r.withPose} of 8)`);
    // the threads are the mesh's: TF.js keeps its single-threaded SIMD binary on an isolated page
    // (its threaded one ran one thread and slowed BlazeGaze 2-3x live; web/src/tfjs_backend.js)
    assert.ok(wasmFetched.includes('tfjs-backend-wasm-simd.wasm'), wasmFetched.join(', '));
    assert.ok(!wasmFetched.includes('tfjs-backend-wasm-threaded-simd.wasm'), wasmFetched.join(', '));
    assert.deepEqual(errors, []);
    assert.deepEqual(browser.blocked, []);
  } finally {
    await page.close();
    await iso.stop();
  }
});
