// The tracker end to end in Debian Chromium on the fake webcam (astronaut clip), with the test
// fixture model (tests/tracker/fixtures/test_model: random weights, NOT a gaze model, served by the
// test on our own origin): WebEyeTrack.create -> start -> 'uncalibrated' samples with head pose ->
// programmatic calibration -> 'ok' samples; save/restore of the personalised head in IndexedDB;
// the worker's tensor count does not grow over the run; dispose; no request outside 127.0.0.1.

import assert from 'node:assert/strict';
import { rmSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, makeFakeWebcam, routeTestModel, startServer, tempDir } from './harness.js';

const FRAMES = Number(process.env.WEBEYETRACK_TRACKER_FRAMES || 120);
let server, browser, clipDir;

before(async () => {
  await build();
  clipDir = tempDir('webeyetrack-webcam-');
  // 60 frames at 15 fps: a slow 4 s loop of drift and zoom.
  const clip = makeFakeWebcam(path.join(clipDir, 'astronaut.y4m'), ['--frames', '60']);
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (clipDir) rmSync(clipDir, { recursive: true, force: true });
});

test(`tracker on the fake webcam: states, calibration, IndexedDB, ${FRAMES} frames with a stable tensor count`, { timeout: 300000 }, async (t) => {
  const page = await browser.context.newPage();
  const pageErrors = [];
  page.on('pageerror', (err) => pageErrors.push(String(err)));
  page.on('console', (msg) => { if (msg.type() === 'error') pageErrors.push(msg.text()); });
  await routeTestModel(page);
  await page.goto(`${server.url}/api/health`);
  const r = await page.evaluate(async (frames) => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({
      modelUrl: '/__test_model__/', userId: 'e2e', screen: { widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080 },
      calibration: { maxHeadSpeedCmS: 20, maxHeadRotDegS: 40 },
    });
    const states = {};
    const samples = [];
    tracker.onGaze((s) => {
      states[s.state] = (states[s.state] ?? 0) + 1;
      samples.push(s);
    });
    const waitFrames = (n) => new Promise((resolve) => {
      const target = tracker.frames + n;
      const off = tracker.onGaze(() => { if (tracker.frames >= target) { off(); resolve(); } });
    });
    await tracker.start();
    await waitFrames(20);
    const before = { ...states };
    const first = samples.find((s) => s.headPose);
    // Programmatic calibration on the frames seen so far (the test model's targets are arbitrary),
    // skipping the first frames, while the person's face-scale estimate (hence depth) settles.
    const tEnd = samples[samples.length - 1].t;
    const tStart = samples[6].t;
    const targets = [[-0.4, -0.4], [0.4, -0.4], [0, 0], [-0.4, 0.4], [0.4, 0.4]];
    const span = (tEnd - tStart) / targets.length;
    const added = [];
    for (let i = 0; i < targets.length; i++) {
      added.push(await tracker.addCalibrationPoint(targets[i], { fromMs: tStart + i * span, toMs: tStart + (i + 1) * span }));
    }
    await waitFrames(5);
    const afterCal = samples[samples.length - 1];
    const key = await tracker.saveCalibration();
    await tracker.resetCalibration();
    await waitFrames(3);
    const afterReset = samples[samples.length - 1].state;
    const restored = await tracker.loadCalibration();
    await waitFrames(3);
    const afterRestore = samples[samples.length - 1].state;
    const mem0 = await tracker.memory();
    const f0 = tracker.frames;
    const w0 = performance.now();
    await waitFrames(frames);
    const fps = ((tracker.frames - f0) * 1000) / (performance.now() - w0);
    const mem1 = await tracker.memory();
    const timings = tracker.lastTimings;
    const stats = tracker.stats();
    const report = tracker.validationReport([{ target: [0, 0], fromMs: samples[samples.length - 30].t, toMs: samples[samples.length - 1].t }]);
    await tracker.dispose();
    let afterDispose = null;
    try { await tracker.memory(); } catch (err) { afterDispose = String(err.message); }
    return {
      before, states, first, added: added.map((a) => ({ samples: a.samples, points: a.points, adapt: a.adapt })), afterCal,
      key, afterReset, restored, afterRestore, mem0, mem1, fps, timings, stats, report, afterDispose,
      info: tracker.info, frames: tracker.frames, dropped: tracker.dropped,
    };
  }, FRAMES);
  t.diagnostic(`model: ${r.info.model.name}; backend ${r.info.backend}; landmarks ${r.info.landmarks.backend} (${r.info.landmarks.where}); frames ${r.frames}, dropped ${r.dropped}; ${r.fps.toFixed(1)} fps`);
  t.diagnostic(`last frame ms: ${JSON.stringify(Object.fromEntries(Object.entries(r.timings).filter(([, v]) => typeof v === 'number').map(([k, v]) => [k, +v.toFixed(1)])))}`);
  t.diagnostic(`capture-to-sample latency p50 ${r.stats.latency.p50?.toFixed(0)} ms, p95 ${r.stats.latency.p95?.toFixed(0)} ms over ${r.stats.latency.count} frames; drops ${JSON.stringify(r.stats.drops)}, failed ${r.stats.failed}`);
  t.diagnostic(`tensors ${r.mem0.numTensors} -> ${r.mem1.numTensors}; JS heap ${r.mem0.jsHeapBytes} -> ${r.mem1.jsHeapBytes}`);
  t.diagnostic(`states ${JSON.stringify(r.states)}; calibration samples per point ${r.added.map((a) => a.samples).join(',')}`);
  assert.equal(r.info.model.testFixture, true);
  assert.equal(r.info.backend, 'wasm');
  // Before calibration: faces with a pose, but no gaze.
  assert.ok(r.before.uncalibrated >= 10, `before calibration: ${JSON.stringify(r.before)}`);
  assert.equal(r.before.ok, undefined, 'no gaze before calibration');
  assert.equal(r.first.x, null);
  assert.ok(r.first.faceDistanceCm > 15 && r.first.faceDistanceCm < 150, `face distance ${r.first.faceDistanceCm}`);
  // Calibration: every window had usable frames; the last call adapted on all of them.
  assert.ok(r.added.filter((a) => a.samples > 0).length >= 4, JSON.stringify(r.added));
  const last = r.added[r.added.length - 1].adapt;
  assert.ok(last.samples >= 5 && last.finalLoss < last.startLoss, JSON.stringify(last));
  assert.equal(r.afterCal.state, 'ok');
  assert.ok(Number.isFinite(r.afterCal.xPx) && Number.isFinite(r.afterCal.yPx));
  // IndexedDB round trip.
  assert.match(r.key, /^e2e\|/);
  assert.equal(r.afterReset, 'uncalibrated');
  assert.equal(r.restored, true);
  assert.equal(r.afterRestore, 'ok');
  // The loop's figures: latency over a bounded window, per-stage times, every drop counted.
  assert.ok(r.stats.latency.count > 0 && r.stats.latency.count <= 120, JSON.stringify(r.stats.latency));
  assert.ok(r.stats.latency.p50 > 0 && r.stats.latency.p95 >= r.stats.latency.p50);
  assert.ok(r.timings.total >= r.timings.landmarks + r.timings.worker - 1e-6, JSON.stringify(r.timings));
  assert.ok(r.timings.latency.p50 > 0 && r.timings.dropped === r.dropped);
  assert.equal(r.stats.dropped, r.stats.drops.landmarksBusy + r.stats.drops.superseded);
  assert.equal(r.stats.failed, 0);
  // 'auto' landmarks: the CPU worker stage here (software WebGL), face_mesh on a hardware GPU
  assert.ok(['main', 'worker'].includes(r.info.landmarks.where) && r.info.landmarks.backend, JSON.stringify(r.info.landmarks));
  // Memory: the tensor count is the same after FRAMES more frames.
  assert.equal(r.mem1.numTensors, r.mem0.numTensors);
  assert.ok(r.report.overall.valid > 0);
  assert.match(r.afterDispose, /disposed/);
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
  await page.close();
});

test('the main-thread face_mesh landmark stage feeds the same loop (bitmaps to the worker)', { timeout: 120000 }, async (t) => {
  const page = await browser.context.newPage();
  const pageErrors = [];
  page.on('pageerror', (err) => pageErrors.push(String(err)));
  page.on('console', (msg) => { if (msg.type() === 'error') pageErrors.push(msg.text()); });
  await page.goto(`${server.url}/api/health`);
  const r = await page.evaluate(async () => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: null, landmarks: 'face_mesh', features: true });
    const results = [];
    tracker.onResult((res) => results.push({ state: res.sample.state, status: res.features.status, n: res.features.landmarksPx?.length ?? 0, patch: res.features.eyePatch?.length ?? 0 }));
    await tracker.start();
    await new Promise((resolve) => { const off = tracker.onGaze(() => { if (tracker.frames >= 8) { off(); resolve(); } }); });
    const stats = tracker.stats();
    const info = tracker.info;
    await tracker.dispose();
    return { info, stats, results };
  });
  t.diagnostic(`face_mesh stage: landmarks p50 ${r.stats.stages.landmarks.p50?.toFixed(0)} ms, latency p50 ${r.stats.latency.p50?.toFixed(0)} ms, drops ${JSON.stringify(r.stats.drops)}`);
  assert.deepEqual(r.info.landmarks, { where: 'main', backend: 'face_mesh' });
  assert.equal(r.stats.failed, 0);
  assert.ok(r.results.length >= 8);
  assert.ok(r.results.every((x) => x.state === 'uncalibrated' && x.status === 'ok' && x.n === 478 * 3 && x.patch === 128 * 512 * 3), JSON.stringify(r.results.slice(0, 3)));
  assert.deepEqual(pageErrors, []);
  await page.close();
});

test('create() without a reachable model fails with a clear message', { timeout: 120000 }, async () => {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  const msg = await page.evaluate(async () => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    try {
      await WebEyeTrack.create({ modelUrl: '/models/no-such-model/' });
      return 'resolved';
    } catch (err) {
      return String(err.message);
    }
  });
  assert.match(msg, /no BlazeGaze model at .*no-such-model.*HTTP 404/);
  // a worker script that does not load fails create() through the RPC's worker-failure path
  const noWorker = await page.evaluate(async () => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    return WebEyeTrack.create({ modelUrl: null, workerUrl: '/static/no_such_worker.js' }).then(() => 'resolved', (err) => String(err.message));
  });
  assert.match(noWorker, /WebEyeTrack.create failed: tracker worker failed/);
  await page.close();
});

test('built-in calibrate() and validate() UIs run their dots and report', { timeout: 180000 }, async (t) => {
  const page = await browser.context.newPage();
  const pageErrors = [];
  page.on('pageerror', (err) => pageErrors.push(String(err)));
  await routeTestModel(page);
  await page.goto(`${server.url}/api/health`);
  const r = await page.evaluate(async () => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: '/__test_model__/', calibration: { maxHeadSpeedCmS: 20, maxHeadRotDegS: 40 } });
    const refused = await WebEyeTrack.prototype.calibrate.call(tracker, { points: 5 }).catch((e) => String(e.message));
    await tracker.start();
    await new Promise((resolve) => { const off = tracker.onGaze(() => { if (tracker.frames >= 8) { off(); resolve(); } }); });
    let overlaySeen = false;
    const baseline = document.body.children.length;
    const obs = new MutationObserver(() => { if (document.body.children.length > baseline) overlaySeen = true; });
    obs.observe(document.body, { childList: true });
    const cal = await tracker.calibrate({ points: 5, dotMs: 2500, settleMs: 300 });
    const report = await tracker.validate({ points: 5, dotMs: 2000, settleMs: 300 });
    obs.disconnect();
    const leftover = document.body.children.length - baseline;
    await tracker.dispose();
    return { refused, cal, report, overlaySeen, leftover };
  });
  t.diagnostic(`calibration samples per dot ${r.cal.points.map((p) => p.samples).join(',')}; adapt ${r.cal.adapt.samples} samples in ${r.cal.adapt.ms} ms`);
  t.diagnostic(`validation (test model, meaningless values): data loss ${r.report.overall.dataLossPct.toFixed(1)} %, ${r.report.overall.samples} samples`);
  assert.match(r.refused, /start\(\) the tracker first/);
  assert.equal(r.cal.points.length, 5);
  assert.ok(r.cal.adapt.samples > 0 && r.cal.adapt.finalLoss < r.cal.adapt.startLoss);
  assert.equal(r.report.points.length, 5);
  assert.ok(r.report.overall.samples > 0);
  assert.ok(r.report.overall.accuracy.deg > 0 && Number.isFinite(r.report.overall.precision.px ?? 0));
  assert.ok(r.overlaySeen, 'the dot overlay was shown');
  assert.equal(r.leftover, 0, 'the overlay is removed afterwards');
  assert.deepEqual(pageErrors, []);
  await page.close();
});
