// The installable package, as a developer uses it: `npm pack` this repository, `npm install` the
// tarball (offline, from npm's cache) into an empty project, bundle that project's app with esbuild,
// and track a session in Chromium on the fake webcam with the app on one origin and the package's
// asset kit (node_modules/webeyetrack/web/dist, copied as is) on another, found through `assetBase`
// alone. Neither origin is `webeyetrack serve`: the package needs neither our server nor Python.
// The workers are cross-origin, so this also checks that they start (assets.js openModuleWorker).

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';
import * as esbuild from 'esbuild';

import { build } from '../../build.mjs';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, tempDir } from './harness.js';
import { startStaticServer } from './static_server.js';

let work, browser, appServer, assetServer, kitDir;

const APP = `
import { WebEyeTrack, VERSION } from 'webeyetrack';
import { WebEyeTrackExtension, WebEyeTrackValidatePlugin } from 'webeyetrack/jspsych';

const assetBase = document.querySelector('meta[name="webeyetrack-assets"]').content;
const log = (m) => { document.getElementById('log').textContent += m + '\\n'; };

async function run() {
  const tracker = await WebEyeTrack.create({
    assetBase, landmarks: 'cpu', userId: 'pack',
    screen: { widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080 },
    calibration: { maxHeadSpeedCmS: 20, maxHeadRotDegS: 40 },
  });
  const samples = [];
  tracker.onGaze((s) => samples.push(s));
  const waitFrames = (n) => new Promise((resolve) => {
    const target = tracker.frames + n;
    const off = tracker.onGaze(() => { if (tracker.frames >= target) { off(); resolve(); } });
  });
  await tracker.start();
  log('started');
  await waitFrames(20);
  const before = samples.map((s) => s.state);
  const tStart = samples[6].t, tEnd = samples[samples.length - 1].t;
  const targets = [[-0.4, -0.4], [0.4, -0.4], [0, 0], [-0.4, 0.4], [0.4, 0.4]];
  const span = (tEnd - tStart) / targets.length;
  for (let i = 0; i < targets.length; i++) {
    await tracker.addCalibrationPoint(targets[i], { fromMs: tStart + i * span, toMs: tStart + (i + 1) * span });
  }
  await waitFrames(5);
  const last = samples[samples.length - 1];
  const result = {
    version: VERSION, jspsych: [WebEyeTrackExtension.info.name, WebEyeTrackValidatePlugin.info.name], options: tracker.options, info: tracker.info, before, frames: tracker.frames,
    withPose: samples.filter((s) => s.headPose).length,
    last: { state: last.state, xPx: last.xPx, yPx: last.yPx, x: last.x, y: last.y },
  };
  await tracker.dispose();
  return result;
}
run().then((r) => { window.__result = r; log('done'); }, (e) => { window.__result = { error: String(e?.message ?? e) }; log(String(e)); });
`;

before(async () => {
  await build();
  work = tempDir('webeyetrack-pack-');
  const tarballs = path.join(work, 'tarballs');
  mkdirSync(tarballs);
  // The package is built by build() above; --ignore-scripts skips prepack's second build.
  execFileSync('npm', ['pack', '--ignore-scripts', '--silent', '--pack-destination', tarballs], { cwd: REPO_ROOT, stdio: ['ignore', 'ignore', 'inherit'] });
  const [tgz] = readdirSync(tarballs).filter((f) => f.endsWith('.tgz'));
  assert.ok(tgz, 'npm pack wrote no tarball');
  const project = path.join(work, 'project');
  mkdirSync(path.join(project, 'public'), { recursive: true });
  writeFileSync(path.join(project, 'package.json'), JSON.stringify({ name: 'consumer', version: '1.0.0', private: true, type: 'module' }));
  execFileSync('npm', ['install', '--offline', '--no-audit', '--no-fund', '--ignore-scripts', '--loglevel', 'error', path.join(tarballs, tgz)], {
    cwd: project, stdio: ['ignore', 'ignore', 'inherit'], env: { ...process.env, npm_config_offline: 'true' },
  });
  writeFileSync(path.join(project, 'app.js'), APP);
  await esbuild.build({ absWorkingDir: project, entryPoints: ['app.js'], bundle: true, format: 'esm', outfile: 'public/app.js', logLevel: 'warning' });
  kitDir = path.join(project, 'node_modules', 'webeyetrack', 'web', 'dist');
  assetServer = await startStaticServer({ '/webeyetrack/': kitDir }, { cors: true });
  writeFileSync(path.join(project, 'public', 'index.html'), `<!doctype html><meta charset="utf-8">
<meta name="webeyetrack-assets" content="${assetServer.url}webeyetrack/">
<title>consumer</title><pre id="log"></pre><script type="module" src="app.js"></script>`);
  appServer = await startStaticServer({ '/': path.join(project, 'public') });
  const clip = makeFakeWebcam(path.join(work, 'astronaut.y4m'), ['--frames', '60']);
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await appServer?.stop();
  await assetServer?.stop();
  if (work) rmSync(work, { recursive: true, force: true });
});

test('npm pack -> install -> esbuild -> a tracked session from another origin, assets from one assetBase', { timeout: 240000 }, async () => {
  // What the tarball holds: the library, both workers, the prebuilt canonical face, the models, the wasm.
  for (const f of ['webeyetrack.js', 'webeyetrack.d.ts', 'tracker_worker.js', 'landmark_worker.js', 'face_geometry.json',
    'landmarks/facemesh-attention.json', 'landmarks/facemesh-attention.onnx', 'onnxruntime-web/ort.wasm.min.mjs',
    'onnxruntime-web/ort-wasm-simd-threaded.wasm', 'models/blazegaze/model_card.json', 'tfjs-backend-wasm/tfjs-backend-wasm-simd.wasm',
    'webgazer.js', 'jspsych-webeyetrack.js']) {
    assert.ok(existsSync(path.join(kitDir, f)), `the installed package lacks web/dist/${f}`);
  }
  assert.ok(!existsSync(path.join(kitDir, 'demo.js')), 'the demo page script is not part of the package');
  assert.ok(!existsSync(path.join(kitDir, 'face_mesh')), '@mediapipe/face_mesh (17 MB) is left to the optional peer dependency');

  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  await page.goto(appServer.url);
  await page.waitForFunction(() => window.__result, null, { timeout: 180000 });
  const r = await page.evaluate(() => window.__result);
  assert.equal(r.error, undefined, `session failed: ${r.error}`);
  assert.equal(r.version, '0.1.0');
  assert.deepEqual(r.jspsych, ['webeyetrack', 'webeyetrack-validate'], 'webeyetrack/jspsych resolves and bundles');
  const base = `${assetServer.url}webeyetrack/`;
  assert.equal(r.options.workerUrl, `${base}tracker_worker.js`);
  assert.equal(r.options.modelUrl, `${base}models/blazegaze/`);
  assert.equal(r.info.landmarks.where, 'worker');
  assert.equal(r.info.landmarks.meshRuntime, 'onnx', `mesh runtime: ${r.info.landmarks.meshRuntimeReason}`);
  assert.equal(r.info.model.name, 'BlazeGaze');
  assert.ok(r.withPose >= 20, `head pose on ${r.withPose} samples`);
  assert.ok(r.before.every((s) => s === 'uncalibrated'), `before calibration: ${[...new Set(r.before)]}`);
  assert.equal(r.last.state, 'ok');
  assert.ok(Number.isFinite(r.last.xPx) && Number.isFinite(r.last.yPx));

  // Every asset came from the asset origin, none from the app's; and nothing left 127.0.0.1.
  for (const p of ['/webeyetrack/tracker_worker.js', '/webeyetrack/landmark_worker.js', '/webeyetrack/face_geometry.json',
    '/webeyetrack/landmarks/facemesh-detection-short.bin', '/webeyetrack/landmarks/facemesh-attention.onnx',
    '/webeyetrack/onnxruntime-web/ort-wasm-simd-threaded.wasm', '/webeyetrack/models/blazegaze/head/model.json']) {
    assert.ok(assetServer.served.includes(p), `${p} was not loaded from the asset origin`);
  }
  assert.ok(assetServer.served.some((p) => p.startsWith('/webeyetrack/tfjs-backend-wasm/')), 'TF.js wasm not loaded from the asset origin');
  assert.deepEqual(appServer.served.filter((p) => p !== '/' && p !== '/app.js'), []);
  assert.deepEqual(browser.blocked, []);
  assert.deepEqual(errors, []);
  await page.close();
});
