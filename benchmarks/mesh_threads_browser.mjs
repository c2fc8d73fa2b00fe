// The landmark mesh (facemesh-attention.onnx) on onnxruntime-web with one and with two wasm threads,
// in headless Chromium (--disable-gpu) on a cross-origin-isolated page (threads need
// SharedArrayBuffer), each in its own worker as the landmark worker runs it. Rounds alternate the
// two workers, first with the machine otherwise idle, then with a third worker busy LOAD_MS out of
// every 33 ms (what the tracker worker's geometry, eye patch and BlazeGaze take per frame in the
// live pipeline). Prints median / p90 ms per mesh call for each.
//
// It answers one question for issue #12: do threads give the landmark stage the 1.5x it would need
// to hold 20 ms in the machine's slow regime (docs/tracker/realtime.md)? The tracker's own choice
// (meshThreads, cpu_landmarker.js) was then measured live: realtime_session.mjs --isolated --mesh-threads 1,2.
//
//   node benchmarks/mesh_threads_browser.mjs [--rounds 3] [--calls 40] [--load-ms 6]
//        [--model webeyetrack/assets/landmarks/facemesh-attention.onnx] [--out build/bench/mesh_threads.json]
//
// A small server here sends COOP / COEP / CORP (as `webeyetrack serve --cross-origin-isolation` does),
// serving the ONNX file given; the harness's browser
// blocks and reports every request that does not go to 127.0.0.1.

import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';
import { REPO_ROOT, launchBrowser } from '../web/test/browser/harness.js';

const { values: args } = parseArgs({
  options: {
    rounds: { type: 'string', default: '3' },
    calls: { type: 'string', default: '40' },
    'load-ms': { type: 'string', default: '6' },
    model: { type: 'string', default: path.join(REPO_ROOT, 'webeyetrack', 'assets', 'landmarks', 'facemesh-attention.onnx') },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'mesh_threads.json') },
  },
});
const ROUNDS = Number(args.rounds);
const CALLS = Number(args.calls);
const LOAD_MS = Number(args['load-ms']);
if (!(ROUNDS >= 1 && CALLS >= 5 && LOAD_MS >= 0 && LOAD_MS < 33)) throw new Error('--rounds >= 1, --calls >= 5, 0 <= --load-ms < 33');
if (!existsSync(args.model)) throw new Error(`${args.model} is missing: run .venv/bin/webeyetrack build-assets`);

const ORT_DIR = path.join(REPO_ROOT, 'node_modules', 'onnxruntime-web', 'dist');
const COI = { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp', 'Cross-Origin-Resource-Policy': 'same-origin' };

// one mesh session per worker; the input is a fixed random crop (the mesh's cost does not depend on it)
const MESH_WORKER = `
let session, input;
self.onmessage = async (ev) => {
  const m = ev.data;
  try {
    if (m.type === 'init') {
      const ort = await import('/vendor/onnxruntime-web/ort.wasm.min.mjs');
      ort.env.wasm.wasmPaths = '/vendor/onnxruntime-web/';
      ort.env.wasm.numThreads = m.threads;
      const bytes = new Uint8Array(await (await fetch('/model.onnx')).arrayBuffer());
      session = await ort.InferenceSession.create(bytes, { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
      let s = 12345;
      const x = new Float32Array(192 * 192 * 3).map(() => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648));
      input = { [session.inputNames[0]]: new ort.Tensor('float32', x, [1, 192, 192, 3]) };
      for (let i = 0; i < 10; i++) await session.run(input); // warm-up
      self.postMessage({ ok: true, threads: ort.env.wasm.numThreads, isolated: self.crossOriginIsolated });
    } else {
      const ms = [];
      for (let i = 0; i < m.calls; i++) {
        const t = performance.now();
        await session.run(input);
        ms.push(performance.now() - t);
        await new Promise((r) => setTimeout(r, 15)); // a frame's idle gap, as in the live loop
      }
      self.postMessage({ ok: true, ms });
    }
  } catch (e) {
    self.postMessage({ ok: false, error: String(e?.message ?? e) });
  }
};`;
// busy LOAD_MS of every 33 ms while on
const LOAD_WORKER = `
let on = false;
const tick = () => {
  if (!on) return;
  const t = performance.now();
  let x = 0;
  while (performance.now() - t < ${LOAD_MS}) x += Math.sqrt(x + 1);
  setTimeout(tick, ${33 - LOAD_MS});
};
self.onmessage = (ev) => { on = ev.data.on; if (on) tick(); };`;

const server = http.createServer((req, res) => {
  const p = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
  const send = (type, body) => res.writeHead(200, { ...COI, 'Content-Type': type }).end(body);
  if (p === '/') return send('text/html', '<!doctype html><title>mesh threads</title>');
  if (p === '/mesh.js') return send('text/javascript', MESH_WORKER);
  if (p === '/load.js') return send('text/javascript', LOAD_WORKER);
  if (p === '/model.onnx') return send('application/octet-stream', readFileSync(args.model));
  const file = p.startsWith('/vendor/onnxruntime-web/') && path.join(ORT_DIR, path.basename(p));
  if (!file || !existsSync(file)) return res.writeHead(404, COI).end();
  return send(file.endsWith('.wasm') ? 'application/wasm' : 'text/javascript', readFileSync(file));
});
await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));
const browser = await launchBrowser(); // the harness's Chromium: only 127.0.0.1 reachable, the rest recorded
let report;
try {
  const page = await browser.context.newPage();
  await page.goto(`http://127.0.0.1:${server.address().port}/`);
  report = await page.evaluate(async ({ rounds, calls }) => {
    const ask = (w, msg) => new Promise((resolve, reject) => {
      w.onmessage = (e) => (e.data.ok ? resolve(e.data) : reject(new Error(e.data.error)));
      w.postMessage(msg);
    });
    const workers = {};
    const info = {};
    for (const threads of [1, 2]) {
      workers[threads] = new Worker('/mesh.js', { type: 'module' });
      info[threads] = await ask(workers[threads], { type: 'init', threads });
    }
    const load = new Worker('/load.js');
    const ms = { idle: { 1: [], 2: [] }, loaded: { 1: [], 2: [] } };
    for (let r = 0; r < rounds; r++) {
      for (const phase of ['idle', 'loaded']) {
        load.postMessage({ on: phase === 'loaded' });
        for (const threads of [1, 2]) ms[phase][threads].push(...(await ask(workers[threads], { type: 'run', calls })).ms);
      }
      load.postMessage({ on: false });
    }
    return { isolated: self.crossOriginIsolated, info, ms };
  }, { rounds: ROUNDS, calls: CALLS });
} finally {
  await browser.close();
  server.close();
}
if (browser.blocked.length) throw new Error(`requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
if (!report.isolated || report.info[2].threads !== 2) throw new Error(`the page is not cross-origin isolated or the second worker did not get 2 threads: ${JSON.stringify(report.info)}`);

const q = (a, p) => { const s = [...a].sort((x, y) => x - y); return s[Math.min(s.length - 1, Math.floor(p * s.length))]; };
const summary = {};
console.log(`mesh on onnxruntime-web, ${ROUNDS} rounds x ${CALLS} calls per worker and phase; load average ${os.loadavg().map((x) => x.toFixed(2)).join(' ')}`);
console.log(`${'phase'.padEnd(34)} ${'1 thread: median / p90'.padStart(24)} ${'2 threads: median / p90'.padStart(25)}  speed-up (medians)`);
for (const phase of ['idle', 'loaded']) {
  const s = { 1: { median: q(report.ms[phase][1], 0.5), p90: q(report.ms[phase][1], 0.9) }, 2: { median: q(report.ms[phase][2], 0.5), p90: q(report.ms[phase][2], 0.9) } };
  summary[phase] = { ...s, speedup: s[1].median / s[2].median };
  const label = phase === 'idle' ? 'idle' : `another worker busy ${LOAD_MS} of 33 ms`;
  console.log(`${label.padEnd(34)} ${`${s[1].median.toFixed(2)} / ${s[1].p90.toFixed(2)} ms`.padStart(24)} ${`${s[2].median.toFixed(2)} / ${s[2].p90.toFixed(2)} ms`.padStart(25)}  ${summary[phase].speedup.toFixed(2)}x`);
}
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify({ args, cores: os.cpus().length, load: os.loadavg(), summary, ms: report.ms }, null, 1));
console.log(`wrote ${args.out}`);
