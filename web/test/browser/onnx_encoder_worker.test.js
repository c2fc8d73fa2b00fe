// GazeModel's encoder runtimes in a Web Worker in Chromium (--disable-gpu), the way the tracker
// worker loads them: onnxruntime-web imported at run time from /vendor/onnxruntime-web/ (our
// server's layout, out of node_modules), the shipped model from /models/blazegaze/.
// - Without cross-origin isolation the worker starts, `auto` stays on TF.js (never fetching the
//   ORT wasm), and a forced `onnx` runs one thread with the TF.js embeddings.
// - With COOP same-origin + COEP require-corp (+ CORP on the assets) the worker is isolated and
//   `auto` on >= 4 cores runs ORT with 2 threads, same embeddings.
// A small server here sends those headers (webeyetrack serve does not); every request not to
// 127.0.0.1 is blocked and fails the test.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { createRequire } from 'node:module';
import * as esbuild from 'esbuild';
import { chromium } from 'playwright-core';
import { CHROMIUM, CHROMIUM_FLAGS, REPO_ROOT, tempDir } from './harness.js';

const require = createRequire(import.meta.url);
const DIRS = {
  '/vendor/onnxruntime-web/': path.join(REPO_ROOT, 'node_modules', 'onnxruntime-web', 'dist'),
  '/vendor/tfjs-backend-wasm/': path.dirname(require.resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm')),
  '/models/': path.join(REPO_ROOT, 'models_tfjs'),
};
const TYPES = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json' };

// the worker: GazeModel.load exactly as tracker_worker.js would call it, then both embeddings of a few patches
const WORKER_SRC = `
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { GazeModel } from '../../src/tracker/gaze_model.js';
self.onmessage = async (ev) => {
  const { encoderRuntime, hardwareConcurrency } = ev.data;
  try {
    setWasmPaths('/vendor/tfjs-backend-wasm/');
    await tf.setBackend('wasm');
    const model = await GazeModel.load(tf, { baseUrl: '/models/blazegaze/', encoderRuntime, hardwareConcurrency });
    let maxDiff = 0;
    let maxAbs = 0;
    for (let s = 1; s <= 3; s++) {
      const p = new Uint8Array(128 * 512 * 3);
      for (let i = 0; i < p.length; i++) p[i] = (i * 7 + s * 31 + (i >> 9) * 13) % 256;
      const a = model.embed(p);
      const b = await model.embedAsync(p);
      for (let i = 0; i < a.length; i++) { maxDiff = Math.max(maxDiff, Math.abs(a[i] - b[i])); maxAbs = Math.max(maxAbs, Math.abs(a[i])); }
    }
    const info = model.encoderInfo;
    model.dispose();
    self.postMessage({ ok: true, info, maxDiff, maxAbs, isolated: self.crossOriginIsolated });
  } catch (e) {
    self.postMessage({ ok: false, error: String(e && e.message || e), isolated: self.crossOriginIsolated });
  }
};`;

let workerJs;
let servers;
let context;
let userDir;
const fetched = [];
const blocked = [];

function serve(isolated) {
  const coi = isolated
    ? { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp', 'Cross-Origin-Resource-Policy': 'same-origin' }
    : {};
  const srv = http.createServer((req, res) => {
    const p = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
    fetched.push(`${isolated ? 'isolated' : 'plain'} ${p}`);
    if (p === '/') return res.writeHead(200, { ...coi, 'Content-Type': 'text/html' }).end('<!doctype html><title>t</title>');
    if (p === '/worker.js') return res.writeHead(200, { ...coi, 'Content-Type': 'text/javascript' }).end(workerJs);
    const prefix = Object.keys(DIRS).find((k) => p.startsWith(k));
    const file = prefix && path.join(DIRS[prefix], p.slice(prefix.length));
    if (!file || p.includes('..') || !fs.existsSync(file) || !fs.statSync(file).isFile()) return res.writeHead(404, coi).end();
    res.writeHead(200, { ...coi, 'Content-Type': TYPES[path.extname(file)] ?? 'application/octet-stream' });
    fs.createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => srv.listen(0, '127.0.0.1', () => resolve(srv)));
}

before(async () => {
  const out = await esbuild.build({
    stdin: { contents: WORKER_SRC, resolveDir: path.join(REPO_ROOT, 'web', 'test', 'browser'), loader: 'js' },
    bundle: true, format: 'esm', platform: 'browser', write: false, logLevel: 'error',
  });
  workerJs = out.outputFiles[0].text;
  servers = { plain: await serve(false), isolated: await serve(true) };
  userDir = tempDir('wet-onnx-');
  context = await chromium.launchPersistentContext(userDir, { executablePath: CHROMIUM, headless: true, args: CHROMIUM_FLAGS });
  await context.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.hostname === '127.0.0.1') return route.continue();
    blocked.push(u.href);
    return route.abort();
  });
});

after(async () => {
  await context?.close();
  servers?.plain.close();
  servers?.isolated.close();
  if (userDir) fs.rmSync(userDir, { recursive: true, force: true });
  assert.deepEqual(blocked, [], 'requests outside 127.0.0.1');
});

async function runWorker(mode, msg) {
  const page = await context.newPage();
  try {
    await page.goto(`http://127.0.0.1:${servers[mode].address().port}/`);
    return await page.evaluate((m) => new Promise((resolve) => {
      const w = new Worker('/worker.js', { type: 'module' });
      w.onmessage = (ev) => { w.terminate(); resolve(ev.data); };
      w.onerror = (e) => { w.terminate(); resolve({ ok: false, error: `worker error ${e.message}` }); };
      w.postMessage(m);
    }), msg);
  } finally {
    await page.close();
  }
}

test('not cross-origin isolated: the worker starts, auto stays on TF.js and never fetches onnxruntime', async () => {
  fetched.length = 0;
  const r = await runWorker('plain', { encoderRuntime: 'auto', hardwareConcurrency: 16 });
  assert.ok(r.ok, r.error);
  assert.equal(r.isolated, false);
  assert.equal(r.info.runtime, 'tfjs');
  assert.match(r.info.reason, /not cross-origin isolated/);
  assert.equal(r.maxDiff, 0, 'embedAsync is the TF.js embed');
  assert.ok(!fetched.some((f) => f.includes('onnxruntime') || f.endsWith('.onnx')), fetched.join('\n'));
});

test('not cross-origin isolated: a forced onnx encoder runs one thread with the TF.js embeddings', async () => {
  const r = await runWorker('plain', { encoderRuntime: 'onnx' });
  assert.ok(r.ok, r.error);
  assert.deepEqual([r.info.runtime, r.info.threads], ['onnx', 1]);
  assert.ok(r.maxAbs > 1e-3);
  assert.ok(r.maxDiff < 1e-5, `max |onnx - tfjs| = ${r.maxDiff}`);
});

test('cross-origin isolated (COOP + COEP): auto on 6 cores runs onnxruntime with 2 threads, same embeddings', async () => {
  const r = await runWorker('isolated', { encoderRuntime: 'auto', hardwareConcurrency: 6 });
  assert.ok(r.ok, r.error);
  assert.equal(r.isolated, true);
  assert.deepEqual([r.info.runtime, r.info.threads], ['onnx', 2], r.info.reason);
  assert.ok(r.maxDiff < 1e-5, `max |onnx - tfjs| = ${r.maxDiff}`);
});
