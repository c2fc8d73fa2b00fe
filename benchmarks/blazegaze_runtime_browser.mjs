// BlazeGaze encoder latency per runtime in headless Chromium (--disable-gpu), one table.
//   node benchmarks/blazegaze_runtime_browser.mjs [--model DIR] [--iters N] [--only a,b] [--no-keras]
//
// Each candidate runs in a fresh dedicated Web Worker (as the tracker's encoder does), on a page
// served by a small server here on 127.0.0.1 (every other request is blocked). Candidates that
// need threads get a cross-origin isolated page: the page, the worker and every asset carry
// `Cross-Origin-Opener-Policy: same-origin`, `Cross-Origin-Embedder-Policy: require-corp` and
// `Cross-Origin-Resource-Policy: same-origin`; the others get a plain page (no such headers).
// Per candidate: median and p90 ms of one encoder call at batch 1 (input upload + run + output
// read, as GazeModel.embed does), after warm-up, and the max |embedding - reference| on the
// same patches, the reference being the Keras encoder (keras/encoder.h5, run here through
// .venv/bin/python) or, with --no-keras, TF.js wasm's own answers.
// Prints the machine load (1-minute load average before and after) with the table.
import http from 'node:http';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import * as esbuild from 'esbuild';
import { chromium } from 'playwright-core';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const require = createRequire(import.meta.url);
const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
const MODEL_DIR = path.resolve(opt('--model', path.join(ROOT, 'models_tfjs', 'blazegaze')));
const ITERS = Number(opt('--iters', 40));
const ONLY = opt('--only', null)?.split(',');
const NO_KERAS = args.includes('--no-keras');
const N_PATCHES = 3;
const ROUNDS = Number(opt('--rounds', 4));

const card = JSON.parse(fs.readFileSync(path.join(MODEL_DIR, 'model_card.json'), 'utf8'));
const [H, W, C] = card.inputs.patch;

const pkgDir = (name, file) => path.dirname(require.resolve(`${name}/${file}`));
const VENDOR = {
  tfjs: pkgDir('@tensorflow/tfjs', 'dist/tf.min.js'),
  'tfjs-backend-wasm': pkgDir('@tensorflow/tfjs-backend-wasm', 'dist/tfjs-backend-wasm.wasm'),
  'onnxruntime-web': path.join(ROOT, 'node_modules', 'onnxruntime-web', 'dist'), // its exports map hides dist/
};

/** The candidates: name, runtime, isolated page?, options passed to the worker. */
const CANDIDATES = [
  { name: 'tfjs-wasm UMD, LayersModel predict, SIMD, 1 thread', key: 'tfjs-wasm', runtime: 'tfjs', backend: 'wasm', isolated: false },
  { name: 'GazeModel.embed, TF.js wasm, LayersModel predict (before)', key: 'gm-layers', gm: true, encoderRuntime: 'tfjs', fuse: false, isolated: false },
  { name: 'GazeModel.embed, TF.js wasm, fused ops (new default)', key: 'gm-fused', gm: true, encoderRuntime: 'tfjs', fuse: true, isolated: false },
  { name: 'GazeModel.embedAsync, onnxruntime-web, 1 thread', key: 'gm-onnx-1t', gm: true, encoderRuntime: 'onnx', isolated: false },
  { name: 'GazeModel.embedAsync, onnxruntime-web, isolated, 2 threads (no spinning)', key: 'gm-onnx-2t', gm: true, encoderRuntime: 'onnx', cores: 4, isolated: true },
  { name: 'tfjs-wasm SIMD, setThreadsCount(2)', key: 'tfjs-wasm-2t', runtime: 'tfjs', backend: 'wasm', threads: 2, isolated: true },
  { name: 'onnxruntime-web SIMD, 1 thread, NHWC input + Transpose', key: 'ort-1t-nhwc', runtime: 'ort', threads: 1, layout: 'nhwc', isolated: false },
  { name: 'onnxruntime-web SIMD, isolated, 2 threads, spinning', key: 'ort-2t-spin', runtime: 'ort', threads: 2, layout: 'nchw', spin: true, isolated: true },
  { name: 'onnxruntime-web xnnpack EP', key: 'ort-xnnpack', runtime: 'ort', threads: 1, layout: 'nchw', ep: 'xnnpack', isolated: false },
  { name: 'tfjs-webgl (SwiftShader, reference)', key: 'tfjs-webgl', runtime: 'tfjs', backend: 'webgl', isolated: false, slow: true },
].filter((c) => !ONLY || ONLY.includes(c.key));

/** The test patches (the parity fixture's formula), uint8 RGB, NHWC; both runtimes divide by 255 as GazeModel.embed does. */
function patch(seed) {
  const a = new Uint8Array(H * W * C);
  let i = 0;
  for (let y = 0; y < H; y++) for (let x = 0; x < W; x++) for (let c = 0; c < C; c++) a[i++] = (y * 7 + x * 13 + c * 29 + seed * 31) % 256;
  return a;
}
const SEEDS = [1, 2, 3].slice(0, N_PATCHES);

function kerasReference() {
  const py = `
import json, sys, numpy as np
from webeyetrack.training.blazegaze import keras_modules
tf, keras = keras_modules()
enc = keras.models.load_model(sys.argv[1], compile=False)
H, W, C = ${H}, ${W}, ${C}
y, x, c = np.meshgrid(np.arange(H), np.arange(W), np.arange(C), indexing='ij')
xs = np.stack([(((y * 7 + x * 13 + c * 29 + s * 31) % 256) / 255).astype(np.float32) for s in ${JSON.stringify(SEEDS)}])
print(json.dumps(enc.predict(xs, verbose=0).tolist()))`;
  const out = execFileSync(path.join(ROOT, '.venv', 'bin', 'python'), ['-c', py, path.join(MODEL_DIR, 'keras', 'encoder.h5')],
    { cwd: ROOT, env: { ...process.env, TF_CPP_MIN_LOG_LEVEL: '3' }, stdio: ['ignore', 'pipe', 'ignore'], maxBuffer: 1 << 26 });
  return JSON.parse(out.toString().trim().split('\n').pop());
}

const PAGE = '<!doctype html><meta charset="utf-8"><title>bench</title><p>encoder benchmark</p>';

// Classic worker: TF.js from its UMD bundles (importScripts), onnxruntime-web by dynamic import.
// {type: 'init', cand, patches, shape} -> info + embeddings of the patches; {type: 'time', n} -> n call times.
const WORKER = `
let run = null;
let patches = null;
const info = { crossOriginIsolated: self.crossOriginIsolated, hardwareConcurrency: navigator.hardwareConcurrency };
async function init({ cand, shape }) {
  const [H, W, C] = shape;
  if (cand.runtime === 'tfjs') {
    importScripts('/vendor/tfjs/tf.min.js', '/vendor/tfjs-backend-wasm/tf-backend-wasm.min.js');
    if (cand.backend === 'wasm') {
      tf.wasm.setWasmPaths('/vendor/tfjs-backend-wasm/');
      if (cand.threads) tf.wasm.setThreadsCount(cand.threads);
    }
    if (!(await tf.setBackend(cand.backend))) throw new Error('backend ' + cand.backend + ' did not start');
    await tf.ready();
    if (cand.backend === 'wasm') {
      info.simd = await tf.env().getAsync('WASM_HAS_SIMD_SUPPORT');
      info.threadsSupported = await tf.env().getAsync('WASM_HAS_MULTITHREAD_SUPPORT');
      info.threads = tf.wasm.getThreadsCount();
    }
    if (cand.backend === 'webgl') {
      const gl = tf.backend().gpgpu.gl;
      const ext = gl.getExtension('WEBGL_debug_renderer_info');
      info.renderer = ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    }
    const model = await tf.loadLayersModel('/models/encoder/model.json');
    run = async (p) => {
      const x = tf.tidy(() => tf.div(tf.tensor4d(Float32Array.from(p), [1, H, W, C]), 255));
      const y = model.predict(x);
      const d = await y.data();
      tf.dispose([x, y]);
      return d;
    };
  } else {
    const ort = await import('/vendor/onnxruntime-web/ort.wasm.min.mjs');
    ort.env.wasm.wasmPaths = '/vendor/onnxruntime-web/';
    ort.env.wasm.numThreads = cand.threads;
    ort.env.wasm.proxy = false;
    const sess = await ort.InferenceSession.create(cand.onnx, {
      executionProviders: [cand.ep ?? 'wasm'], graphOptimizationLevel: 'all',
      extra: { session: { intra_op: { allow_spinning: cand.spin ? '1' : '0' } } },
    });
    info.threads = ort.env.wasm.numThreads;
    info.ortVersion = ort.env.versions?.web;
    const inName = sess.inputNames[0];
    const outName = sess.outputNames[0];
    const nchw = cand.layout === 'nchw';
    const f = new Float32Array(H * W * C);
    run = async (p) => {
      if (nchw) {
        const plane = H * W;
        for (let i = 0, j = 0; i < plane; i++, j += C) for (let c = 0; c < C; c++) f[c * plane + i] = p[j + c] / 255;
      } else {
        for (let i = 0; i < p.length; i++) f[i] = p[i] / 255;
      }
      const r = await sess.run({ [inName]: new ort.Tensor('float32', f, nchw ? [1, C, H, W] : [1, H, W, C]) });
      const d = r[outName].data.slice();
      r[outName].dispose?.();
      return d;
    };
  }
}
self.onmessage = async (ev) => {
  const m = ev.data;
  try {
    if (m.type === 'init') {
      patches = m.patches;
      await init(m);
      const embeddings = [];
      for (const p of patches) embeddings.push(Array.from(await run(p)));
      for (let i = 0; i < 5; i++) await run(patches[i % patches.length]);
      self.postMessage({ ...info, embeddings });
    } else {
      const times = [];
      for (let i = 0; i < m.n; i++) {
        const t0 = performance.now();
        await run(patches[i % patches.length]);
        times.push(performance.now() - t0);
      }
      self.postMessage({ times });
    }
  } catch (e) {
    self.postMessage({ ...info, error: String(e && e.message || e) });
  }
};`;

// Module worker (bundled here with esbuild): the tracker's own GazeModel (web/src/tracker/gaze_model.js)
// as the tracker worker loads it, timing embed() (TF.js, fused ops or the LayersModel) or embedAsync()
// (the runtime chosen at load). Same messages as WORKER.
const GM_WORKER = `
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { GazeModel } from '../web/src/tracker/gaze_model.js';
let run = null;
let patches = null;
const info = { crossOriginIsolated: self.crossOriginIsolated, hardwareConcurrency: navigator.hardwareConcurrency };
self.onmessage = async (ev) => {
  const m = ev.data;
  try {
    if (m.type === 'init') {
      patches = m.patches;
      const cand = m.cand;
      setWasmPaths('/vendor/tfjs-backend-wasm/');
      if (!(await tf.setBackend('wasm'))) throw new Error('wasm backend did not start');
      const model = await GazeModel.load(tf, { baseUrl: '/models/', encoderRuntime: cand.encoderRuntime, fuseEncoder: cand.fuse,
        hardwareConcurrency: cand.cores, ortBase: '/vendor/onnxruntime-web/' });
      Object.assign(info, { threads: model.encoderInfo.threads, encoder: model.encoderInfo.runtime + (model.encoderInfo.runtime === 'tfjs' ? ' ' + model.encoderGraph : '') });
      run = cand.encoderRuntime === 'onnx' ? (p) => model.embedAsync(p) : async (p) => model.embed(p);
      const embeddings = [];
      for (const p of patches) embeddings.push(Array.from(await run(p)));
      for (let i = 0; i < 5; i++) await run(patches[i % patches.length]);
      self.postMessage({ ...info, embeddings });
    } else {
      const times = [];
      for (let i = 0; i < m.n; i++) {
        const t0 = performance.now();
        await run(patches[i % patches.length]);
        times.push(performance.now() - t0);
      }
      self.postMessage({ times });
    }
  } catch (e) {
    self.postMessage({ ...info, error: String(e && e.message || e) });
  }
};`;
const gmWorkerJs = (await esbuild.build({
  stdin: { contents: GM_WORKER, resolveDir: path.join(ROOT, 'benchmarks'), loader: 'js' },
  bundle: true, format: 'esm', platform: 'browser', write: false, logLevel: 'error',
})).outputFiles[0].text;

const TYPES = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json', '.bin': 'application/octet-stream', '.onnx': 'application/octet-stream', '.html': 'text/html' };

function serve(isolated) {
  const headers = (type) => ({
    'Content-Type': type, 'Cache-Control': 'no-store',
    ...(isolated ? { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp', 'Cross-Origin-Resource-Policy': 'same-origin' } : {}),
  });
  const srv = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://127.0.0.1');
    const p = decodeURIComponent(url.pathname);
    if (p === '/' || p === '/index.html') return res.writeHead(200, headers('text/html')).end(PAGE);
    if (p === '/worker.js') return res.writeHead(200, headers('text/javascript')).end(WORKER);
    if (p === '/gm_worker.js') return res.writeHead(200, headers('text/javascript')).end(gmWorkerJs);
    let file = null;
    const m = /^\/vendor\/([^/]+)\/(.+)$/.exec(p);
    if (m && VENDOR[m[1]]) file = path.join(VENDOR[m[1]], m[2]);
    else if (p.startsWith('/models/')) file = path.join(MODEL_DIR, p.slice('/models/'.length));
    else if (p === '/onnx-nhwc/model.onnx' && nhwcDir) file = path.join(nhwcDir, 'model.onnx');
    if (!file || file.split(path.sep).includes('..') || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      return res.writeHead(404, headers('text/plain')).end('not found');
    }
    res.writeHead(200, headers(TYPES[path.extname(file)] ?? 'application/octet-stream'));
    fs.createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => srv.listen(0, '127.0.0.1', () => resolve(srv)));
}

function maxAbsDiff(a, b) {
  let m = 0;
  for (let i = 0; i < a.length; i++) for (let j = 0; j < a[i].length; j++) m = Math.max(m, Math.abs(a[i][j] - b[i][j]));
  return m;
}

const load0 = os.loadavg()[0];
const reference = NO_KERAS ? null : kerasReference();
// the NHWC-input variant of the ONNX encoder, written by the same exporter into a temporary directory
let nhwcDir = null;
if (CANDIDATES.some((c) => c.layout === 'nhwc')) {
  nhwcDir = fs.mkdtempSync(path.join(os.tmpdir(), 'wet-onnx-'));
  execFileSync(path.join(ROOT, '.venv', 'bin', 'python'), ['-c',
    'import sys\nfrom webeyetrack.training.blazegaze import keras_modules\nfrom webeyetrack.training.blazegaze.onnx_export import save_onnx\n'
    + '_, keras = keras_modules()\nsave_onnx(keras.models.load_model(sys.argv[1], compile=False), sys.argv[2], "nhwc")',
    path.join(MODEL_DIR, 'keras', 'encoder.h5'), path.join(nhwcDir, 'model.onnx')],
  { cwd: ROOT, env: { ...process.env, TF_CPP_MIN_LOG_LEVEL: '3' }, stdio: ['ignore', 'ignore', 'pipe'] });
}
const servers = { plain: await serve(false), isolated: await serve(true) };
const userDir = fs.mkdtempSync(path.join(os.tmpdir(), 'wet-bench-'));
const ctx = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.CHROMIUM_PATH || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const blocked = [];
await ctx.route('**/*', (route) => {
  const u = new URL(route.request().url());
  if (u.hostname === '127.0.0.1') return route.continue();
  blocked.push(u.href);
  return route.abort();
});
const patches = SEEDS.map(patch);
const rows = [];
try {
  // one page + worker per candidate, all initialised first; then ROUNDS rounds, each candidate in
  // turn, so that a change of load on the shared machine hits every candidate alike
  for (const cand of CANDIDATES) {
    if (cand.runtime === 'ort') cand.onnx = cand.layout === 'nhwc' ? '/onnx-nhwc/model.onnx' : '/models/encoder/model.onnx';
    const srv = cand.isolated ? servers.isolated : servers.plain;
    const page = await ctx.newPage();
    await page.goto(`http://127.0.0.1:${srv.address().port}/`);
    const r = await page.evaluate(({ cand, patches, shape }) => new Promise((resolve) => {
      const w = cand.gm ? new Worker('/gm_worker.js', { type: 'module' }) : new Worker('/worker.js');
      self.benchWorker = w;
      w.onmessage = (ev) => resolve({ pageIsolated: self.crossOriginIsolated, ...ev.data });
      w.onerror = (e) => resolve({ error: `worker error: ${e.message}` });
      w.postMessage({ type: 'init', cand, patches: patches.map((p) => Uint8Array.from(p)), shape });
    }), { cand, patches: patches.map((p) => Array.from(p)), shape: [H, W, C] });
    rows.push({ cand, r, page, times: [] });
  }
  const timeOn = (row, n) => row.page.evaluate((n) => new Promise((resolve) => {
    self.benchWorker.onmessage = (ev) => resolve(ev.data.times ?? []);
    self.benchWorker.postMessage({ type: 'time', n });
  }), n);
  for (let round = 0; round < ROUNDS; round++) {
    for (const row of rows) {
      if (row.r.error) continue;
      const n = row.cand.slow ? Math.max(1, Math.round(ITERS / ROUNDS / 10)) : Math.max(1, Math.round(ITERS / ROUNDS));
      row.times.push(...(await timeOn(row, n)));
    }
  }
  for (const row of rows) {
    const ts = row.times.sort((a, b) => a - b);
    if (ts.length) Object.assign(row.r, { n: ts.length, median: ts[Math.floor(ts.length / 2)], p90: ts[Math.floor(ts.length * 0.9)], min: ts[0] });
    await row.page.close();
  }
} finally {
  await ctx.close();
  servers.plain.close();
  servers.isolated.close();
  fs.rmSync(userDir, { recursive: true, force: true });
  if (nhwcDir) fs.rmSync(nhwcDir, { recursive: true, force: true });
}
const load1 = os.loadavg()[0];

const tfjsRef = rows.find((x) => x.cand.key === 'tfjs-wasm' && !x.r.error)?.r.embeddings;
const ref = reference ?? tfjsRef;
const fmt = (v, d = 2) => (v == null ? '-' : v.toFixed(d));
const lines = [];
lines.push(`BlazeGaze encoder (${MODEL_DIR}), input [1, ${H}, ${W}, ${C}] uint8 -> float / 255, about ${ITERS} timed calls per candidate (WebGL a tenth) in ${ROUNDS} interleaved rounds, after 5 warm-up calls`);
lines.push(`headless Chromium ${ctx.browser()?.version?.() ?? ''} --disable-gpu; ${os.cpus().length} cores (${os.cpus()[0]?.model}); load average (1 min) ${load0.toFixed(2)} before, ${load1.toFixed(2)} after`);
lines.push(`max |diff| against ${reference ? 'Keras keras/encoder.h5' : 'TF.js wasm'} on ${SEEDS.length} patches (embedding max |value| ${ref ? Math.max(...ref.flat().map(Math.abs)).toExponential(2) : '-'})`);
lines.push('');
lines.push('| candidate | isolated | threads | calls | median ms | p90 ms | min ms | max abs diff | note |');
lines.push('|---|---|---|---|---|---|---|---|---|');
for (const { cand, r } of rows) {
  const note = r.error ? `FAILED: ${r.error.slice(0, 160)}` : [r.renderer && `renderer ${r.renderer}`, r.simd != null && `simd ${r.simd}`, r.threadsSupported != null && `threads supported ${r.threadsSupported}`, r.ortVersion && `ort ${r.ortVersion}`].filter(Boolean).join(', ');
  const diff = !r.error && ref ? maxAbsDiff(r.embeddings, ref).toExponential(2) : '-';
  lines.push(`| ${cand.name} | ${r.crossOriginIsolated ?? '-'} | ${r.threads ?? '-'} | ${r.n ?? '-'} | ${fmt(r.median)} | ${fmt(r.p90)} | ${fmt(r.min)} | ${diff} | ${note} |`);
}
if (blocked.length) lines.push(`\nBLOCKED requests (not 127.0.0.1): ${blocked.join(', ')}`);
console.log(lines.join('\n'));
