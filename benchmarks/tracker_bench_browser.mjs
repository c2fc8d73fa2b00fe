// The tracker in headless Chromium (Debian's), end to end on a fake webcam: per-stage time per
// frame (landmarks: the landmark worker or the main thread; geometry, eye patch and BlazeGaze in the
// tracker worker),
// frames per second, personalisation time for 9 calibration points, and memory over the run
// (worker tensor counts; JS heap of the page and of each worker after a forced full GC, the
// workers' through the DevTools protocol: worker_heaps.mjs). Offline: every request outside
// 127.0.0.1 is blocked.
//
//   node benchmarks/tracker_bench_browser.mjs [--seconds 60] [--video clip.y4m] [--model DIR]
//        [--backend wasm|webgl|cpu] [--landmarks auto|cpu|face_mesh] [--snapshots]
//        [--out build/bench/tracker_bench.json]
//
// --model: a BlazeGaze export directory (default models_tfjs/blazegaze/ when it has a model card,
// otherwise the TEST FIXTURE tests/tracker/fixtures/test_model, random weights: timings are
// representative of the tiny architecture only, and the script says so). --seconds 600 is the
// 10-minute memory run, --seconds 3600 the hour. Writes a JSON report (memory: [{s, numTensors,
// numBytes, jsHeapBytes, trackerHeapBytes, landmarkHeapBytes, ...}]) and a PNG of memory over time
// next to it, and prints each heap's post-GC minimum per window (10 minutes, or a sixth of shorter
// runs): the last window's minimum minus the first's is the growth figure of issue #17.
// --snapshots: V8 heap snapshots of the page and of each worker once warmed up (at a quarter of the
// run, at most 60 s in) and at the end; prints what grew between them, by constructor.

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, startServer, tempDir } from '../web/test/browser/harness.js';
import { diffSummaries, heapWindowLines, heapWindows, watchWorkerHeaps } from './worker_heaps.mjs';

/** Resident memory of Chromium's renderer processes (bytes), from ps. */
function rendererRssBytes() {
  const out = execFileSync('ps', ['-eo', 'rss=,args='], { encoding: 'utf8' });
  let kb = 0;
  for (const line of out.split('\n')) {
    const m = line.trim().match(/^(\d+)\s+(.*)$/);
    if (m && /chrom/i.test(m[2]) && m[2].includes('--type=renderer')) kb += Number(m[1]);
  }
  return kb * 1024;
}

const { values: args } = parseArgs({
  options: {
    seconds: { type: 'string', default: '60' },
    video: { type: 'string' },
    model: { type: 'string' },
    backend: { type: 'string', default: 'wasm' },
    landmarks: { type: 'string', default: 'auto' },
    snapshots: { type: 'boolean', default: false },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'tracker_bench.json') },
  },
});
const seconds = Number(args.seconds);
if (!(seconds > 0)) throw new Error('--seconds must be positive');
const trained = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const modelDir = path.resolve(args.model ?? (existsSync(path.join(trained, 'model_card.json')) ? trained : path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model')));
if (!existsSync(path.join(modelDir, 'model_card.json'))) throw new Error(`${modelDir}: no model_card.json`);
const card = JSON.parse(readFileSync(path.join(modelDir, 'model_card.json'), 'utf8'));
if (card.test_fixture) console.warn(`NOTE: ${card.name}: a test fixture (tiny architecture, random weights); no trained model in models_tfjs/`);

await build();
const tmp = tempDir('webeyetrack-bench-');
const clip = args.video ? path.resolve(args.video) : makeFakeWebcam(path.join(tmp, 'astronaut.y4m'), ['--frames', '60', '--fps', '30']);
const server = await startServer();
const browser = await launchBrowser({ fakeVideo: clip });
let report;
try {
  const page = await browser.context.newPage();
  // post-GC heap figures: the page asks for a full garbage collection (DevTools protocol) before
  // each memory sample, so the heap series is what stays reachable, not the GC sawtooth
  const cdp = await browser.context.newCDPSession(page);
  await page.exposeFunction('__collectGarbage', () => cdp.send('HeapProfiler.collectGarbage'));
  const heaps = await watchWorkerHeaps(browser.context, page);
  await page.exposeFunction('__workerHeaps', () => heaps.sample());
  // wasm memory (TF.js's and onnxruntime-web's heaps in the workers) is in no JS heap figure: the
  // resident memory of Chromium's renderer processes covers it
  await page.exposeFunction('__rendererRss', () => rendererRssBytes());
  /** @type {Record<string, Map<string, {count: number, bytes: number}>>[]} */
  const snaps = [];
  await page.exposeFunction('__snapshots', async () => {
    if (!args.snapshots) return;
    const one = {};
    for (const which of ['page', ...heaps.workers()]) one[which] = await heaps.snapshot(which);
    snaps.push(one);
  });
  await page.route('**/__bench_model__/**', (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__bench_model__\//, ''));
    const file = path.join(modelDir, rel);
    if (!file.startsWith(modelDir) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file) });
  });
  await page.goto(`${server.url}/api/health`);
  report = await page.evaluate(async ({ seconds, backend, landmarks }) => {
    const { WebEyeTrack, targetGrid } = await import('/static/webeyetrack.js');
    const t0 = performance.now();
    const tracker = await WebEyeTrack.create({ modelUrl: '/__bench_model__/', backend, landmarks, calibration: { maxHeadSpeedCmS: 20, maxHeadRotDegS: 40 } });
    const createMs = performance.now() - t0;
    // per-frame timings for the stage statistics: the last 3000 frames in typed arrays allocated
    // here, so that the benchmark itself keeps no per-frame memory in the page whose heap it measures
    const TIMINGS_MAX = 3000;
    const KEYS = ['landmarks', 'geometry', 'eyePatch', 'model', 'worker', 'total'];
    const timings = Object.fromEntries(KEYS.map((k) => [k, new Float64Array(TIMINGS_MAX).fill(NaN)]));
    let seen = 0;
    tracker.onGaze(() => {
      seen++;
      if (seen <= 20) return; // warm-up
      const i = (seen - 21) % TIMINGS_MAX;
      const lt = tracker.lastTimings;
      for (const k of KEYS) timings[k][i] = Number.isFinite(lt[k]) ? lt[k] : NaN;
    });
    await tracker.start();
    const frames = (n) => new Promise((resolve) => { const target = tracker.frames + n; const off = tracker.onGaze(() => { if (tracker.frames >= target) { off(); resolve(); } }); });
    await frames(20);
    // 9 calibration points over the frames seen so far; personalisation runs once, on all of them.
    const tNow = tracker.lastSample.t;
    const span = 4000 / 9;
    const targets = targetGrid(9);
    const c0 = performance.now();
    for (let i = 0; i < 9; i++) {
      await tracker.addCalibrationPoint(targets[i], { fromMs: tNow - 4000 + i * span, toMs: tNow - 4000 + (i + 1) * span, adapt: false });
    }
    const adapt = await tracker.personalise(tNow);
    const calibrationMs = performance.now() - c0;
    const memory = [];
    const start = performance.now();
    const record = async (m) => {
      const w = await window.__workerHeaps();
      const rss = await window.__rendererRss();
      return { s: (performance.now() - start) / 1000, rendererRssBytes: rss, numTensors: m.numTensors, numBytes: m.numBytes, jsHeapBytes: m.jsHeapBytes, frames: tracker.frames, landmarkTensors: m.landmarks?.numTensors ?? null, landmarkBytes: m.landmarks?.numBytes ?? null, trackerHeapBytes: w['webeyetrack-tracker'] ?? null, landmarkHeapBytes: w['webeyetrack-landmarks'] ?? null };
    };
    const f0 = tracker.frames;
    const d0 = tracker.dropped;
    let snapped = false;
    while (performance.now() - start < seconds * 1000) {
      await window.__collectGarbage();
      const m = await tracker.memory();
      memory.push(await record(m));
      if (!snapped && memory.at(-1).s >= Math.min(60, seconds / 4)) { snapped = true; await window.__snapshots(); }
      await new Promise((r) => setTimeout(r, Math.min(10000, (seconds * 1000) / 20)));
    }
    await window.__collectGarbage();
    const m = await tracker.memory();
    memory.push(await record(m));
    const fps = ((tracker.frames - f0) * 1000) / (performance.now() - start);
    await window.__snapshots();
    const states = {};
    const info = tracker.info;
    await tracker.dispose();
    const stats = {};
    for (const k of KEYS) {
      const v = Array.from(timings[k]).filter(Number.isFinite).sort((a, b) => a - b);
      stats[k] = { median: v[Math.floor(v.length / 2)], p90: v[Math.floor(v.length * 0.9)], mean: v.reduce((s, x) => s + x, 0) / v.length };
    }
    return { info, createMs, fps, framesProcessed: tracker.frames - f0, framesSkipped: tracker.dropped - d0, stats, adapt, calibrationMs, memory, states };
  }, { seconds, backend: args.backend, landmarks: args.landmarks });
  if (snaps.length === 2) {
    report.snapshotGrowth = {};
    for (const which of Object.keys(snaps[1])) {
      if (!snaps[0][which]) continue;
      report.snapshotGrowth[which] = diffSummaries(snaps[0][which], snaps[1][which]);
    }
  }
} finally {
  await browser.close();
  await server.stop();
  rmSync(tmp, { recursive: true, force: true });
}
report.blocked = browser.blocked;
report.model = { dir: path.relative(REPO_ROOT, modelDir), name: card.name, testFixture: Boolean(card.test_fixture) };
report.seconds = seconds;
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify(report, null, 2));
const f = (x) => (x === undefined ? '-' : x.toFixed(2));
console.log(`model ${report.model.name}; TF.js backend ${report.info.backend}; create ${report.createMs.toFixed(0)} ms`);
console.log('stage (ms/frame)    median    p90     mean');
for (const [k, v] of Object.entries(report.stats)) console.log(`${k.padEnd(18)} ${f(v.median).padStart(7)} ${f(v.p90).padStart(7)} ${f(v.mean).padStart(7)}`);
console.log(`end to end: ${report.fps.toFixed(2)} frames/s (${report.framesProcessed} processed, ${report.framesSkipped} camera frames skipped while busy)`);
console.log(`9-point personalisation: ${report.adapt.samples} samples, ${report.adapt.steps} SGD steps, ${report.adapt.ms} ms in the worker (${report.calibrationMs.toFixed(0)} ms with collection and messaging)`);
const m0 = report.memory[0], m1 = report.memory[report.memory.length - 1];
console.log(`memory over ${m1.s.toFixed(0)} s: tensors ${m0.numTensors} -> ${m1.numTensors}, TF bytes ${m0.numBytes} -> ${m1.numBytes}, JS heap ${(m0.jsHeapBytes / 1e6).toFixed(1)} -> ${(m1.jsHeapBytes / 1e6).toFixed(1)} MB`);
if (m0.rendererRssBytes) {
  // per sixth of the run, the first sample (before the models' working memory is touched) left out
  const rss = report.memory.slice(1).map((p) => p.rendererRssBytes).filter(Number.isFinite);
  const k = Math.max(1, Math.ceil(rss.length / 6));
  const mins = [];
  for (let i = 0; i < rss.length; i += k) mins.push(Math.min(...rss.slice(i, i + k)) / 1e6);
  console.log(`renderer processes' resident memory (wasm heaps included), minimum per sixth: ${mins.map((x) => x.toFixed(0)).join(', ')} MB; last - first ${(mins.at(-1) - mins[0]).toFixed(0)} MB (at 0 s: ${(m0.rendererRssBytes / 1e6).toFixed(0)} MB)`);
}
if (m0.landmarkTensors !== null) {
  console.log(`landmark worker: tensors ${m0.landmarkTensors} -> ${m1.landmarkTensors}, TF bytes ${m0.landmarkBytes} -> ${m1.landmarkBytes}`);
}
report.heapWindows = heapWindows(report.memory, report.seconds);
for (const line of heapWindowLines(report.heapWindows)) console.log(line);
if (report.snapshotGrowth) {
  for (const [which, rows] of Object.entries(report.snapshotGrowth)) {
    console.log(`heap snapshot growth, ${which} (warm -> end): ${rows.slice(0, 8).map((r) => `${r.key} ${r.count >= 0 ? '+' : ''}${r.count} (${(r.bytes / 1e3).toFixed(1)} kB)`).join('; ')}`);
  }
}
writeFileSync(args.out, JSON.stringify(report, null, 2));
console.log(`requests outside 127.0.0.1: ${report.blocked.length}`);
const png = args.out.replace(/\.json$/, '') + '_memory.png';
const py = `
import json, sys
import matplotlib; matplotlib.use("Agg")
import matplotlib.pyplot as plt
r = json.load(open(sys.argv[1])); m = r["memory"]
rss = [(p["s"], p["rendererRssBytes"] / 1e6) for p in m if p.get("rendererRssBytes")]
fig, ax = plt.subplots(1, 3 if rss else 2, figsize=(15 if rss else 10, 3.5))
ax[0].plot([p["s"] for p in m], [p["numTensors"] for p in m], marker="o", label="tracker worker")
if m[0].get("landmarkTensors") is not None: ax[0].plot([p["s"] for p in m], [p["landmarkTensors"] for p in m], marker="s", label="landmark worker")
ax[0].legend(); ax[0].set_xlabel("s"); ax[0].set_ylabel("TF.js tensors")
for key, label, mk in (("jsHeapBytes", "page", "o"), ("trackerHeapBytes", "tracker worker", "^"), ("landmarkHeapBytes", "landmark worker", "s")):
    pts = [(p["s"], p[key] / 1e6) for p in m if p.get(key) is not None]
    if pts: ax[1].plot([a for a, _ in pts], [b for _, b in pts], marker=mk, markersize=3, label=label)
ax[1].legend(); ax[1].set_xlabel("s"); ax[1].set_ylabel("JS heap after GC (MB)"); ax[1].set_ylim(bottom=0)
if rss:
    ax[2].plot([a for a, _ in rss], [b for _, b in rss], marker="o", markersize=3)
    ax[2].set_xlabel("s"); ax[2].set_ylabel("renderer resident memory (MB, wasm included)"); ax[2].set_ylim(bottom=0)
fig.suptitle(f"tracker memory, {r['model']['name']}, {r['fps']:.1f} fps"); fig.tight_layout(); fig.savefig(sys.argv[2], dpi=110)
`;
execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'python'), ['-c', py, args.out, png]);
console.log(`report: ${path.relative(REPO_ROOT, args.out)}, plot: ${path.relative(REPO_ROOT, png)}`);
