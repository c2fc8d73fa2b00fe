// Real time as participants meet it: a synthetic session played as the webcam in headless
// Chromium (--disable-gpu, fake capture device at the session's own frame rate), WebEyeTrack and
// WebGazer 3.5.3 each tracking it live, in the same run, on the same clip.
//
//   node benchmarks/realtime_session.mjs [--sessions 2] [--subjects astronaut-v161,grace_hopper-v173]
//        [--model models_tfjs/blazegaze] [--landmarks auto|cpu|face_mesh] [--fps 30] [--no-webgazer]
//        [--no-python] [--hold-input default|on|off|adaptive] [--mesh-runtime auto|onnx|tfjs]
//        [--isolation auto|on|off|auto,off] [--mesh-threads auto|N|1,2] [--out build/bench/realtime_session.json]
//
// --isolation is the server's `--cross-origin-isolation` (default auto, the server's own default:
// the benchmark's page is isolated, COOP/COEP, which onnxruntime-web's threads need; `off` measures
// a page that is not; --isolated means on; a list, e.g. auto,off, is an arm with one server per
// value); --mesh-threads sets the tracker's meshThreads option
// (the mesh's onnxruntime threads; auto takes 2 on an isolated page).
//
// ARMS. --model, --mesh-threads and --isolation take comma-separated lists (--model A,B; --mesh-threads 1,2; --isolation auto,off):
// every session runs our tracker once per combination, back to back in the same browser, the
// order reversed every other session, and the pooled figures are printed per arm. An A/B on the
// same clips and the same machine minutes (the machine's speed drifts by 1.5x between minutes,
// docs/tracker/realtime.md). WebGazer runs once per session; `track` once per model.
//
// --mesh-runtime sets the tracker's meshRuntime option: where the CPU landmark path's mesh runs
// (onnxruntime-web or TF.js; auto, the default, is onnxruntime-web when it starts).
//
// --hold-input sets the tracker's holdInput option (frame_loop.js: keep the newest frame offered
// while the landmark stage is busy and start on it the moment the stage frees; 'adaptive': only
// while the stage keeps up with the camera) instead of its default.
//
// Printed per session and pooled: per-stage medians (capture, landmarks, tracker worker: geometry,
// eye patch, BlazeGaze), end-to-end gaze samples per wall-clock second, capture-to-sample latency
// (p50, p95), frames dropped (by reason), 9-point personalisation time, accuracy on the validation
// dots (head still, right after calibration; and after the head moved), the same session through
// `webeyetrack track` (every frame, offline; --no-python skips it), and WebGazer's samples per
// second and accuracy on the same clip. AIMS of issue #12 are printed with PASS/FAIL.
//
// SESSION: benchmarks/lib/live_sessions.mjs describes it (--fps, 30 by default, --free-ms, --subjects):
// 9 calibration dots, 5 dots with the head at rest, free looking while the head moves, the same 5.
//
// FRAME IDENTITY. In real time frames are dropped, so every frame carries its index: a 16-bit
// code (8 x 8 px blocks, bottom-right corner, far from the face) stamped into the Y4M that the
// fake camera plays. Each page reads the code of every frame its tracker used: ours from the
// <video> in a requestVideoFrameCallback keyed by the frame's media time (the GazeSample's t is
// that media time), WebGazer's from its own canvas right after its loop painted and analysed the
// frame. A sample is scored against the truth of its frame.
//
// CALIBRATION, live. Ours: once the last calibration frame has gone by, every calibration window
// (frames with the eyes on the dot, truth `saccade == 0`) becomes addCalibrationPoint(target,
// {fromMs, toMs}) in the tracker's own clock (the media times of the window's first and last
// frames seen), then one personalise(); the tracker keeps running meanwhile. WebGazer:
// recordScreenPosition(x_px, y_px, 'click') on 5 frames spread over each window (WebGazer's own
// calibration page takes 5 clicks a dot; it keeps its last 50), at the loop iteration that saw
// the frame. Both are scored with validationMetrics on the same dots.

import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { checkMeshThreads } from '../web/src/landmarks/cpu_landmarker.js';
import { FRAME_CODE as CODE, codeReaderSource } from '../web/test/browser/frame_code.js';
import { REPO_ROOT, launchBrowser, startServer } from '../web/test/browser/harness.js';
import { scoreWindows, trackPython } from '../web/test/browser/session_compare.js';
import { DEFAULT_SUBJECTS, SCREEN, VIEW, prepareSession as prepareLiveSession } from './lib/live_sessions.mjs';
import { speedProbeMs, startSpeedProbeSampler } from './lib/speed_probe.mjs';

process.env.TQDM_DISABLE = '1'; // the renderer's and track's progress bars would flood the report

const { values: args } = parseArgs({
  options: {
    sessions: { type: 'string', default: '2' },
    subjects: { type: 'string' },
    model: { type: 'string', default: path.join(REPO_ROOT, 'models_tfjs', 'blazegaze') },
    landmarks: { type: 'string', default: 'auto' },
    fps: { type: 'string', default: '30' },
    'hold-input': { type: 'string', default: 'default' },
    'mesh-runtime': { type: 'string', default: 'auto' },
    'mesh-threads': { type: 'string', default: 'auto' },
    isolation: { type: 'string', default: 'auto' },
    isolated: { type: 'boolean', default: false },
    'free-ms': { type: 'string', default: '12000' },
    'no-webgazer': { type: 'boolean', default: false },
    'no-python': { type: 'boolean', default: false },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'realtime_session.json') },
  },
});
const nSessions = Number(args.sessions);
const FPS = Number(args.fps);
const FREE_MS = Number(args['free-ms']);
if (!(nSessions >= 1 && FPS > 0 && FREE_MS > 0)) throw new Error('--sessions, --fps and --free-ms must be positive');
if (!['default', 'on', 'off', 'adaptive'].includes(args['hold-input'])) throw new Error('--hold-input must be default, on, off or adaptive');
if (!['auto', 'onnx', 'tfjs'].includes(args['mesh-runtime'])) throw new Error('--mesh-runtime must be auto, onnx or tfjs');
const MESH_THREADS = args['mesh-threads'].split(',').map((x) => x.trim()).filter(Boolean).map((x) => (x === 'auto' ? 'auto' : Number(x)));
if (!MESH_THREADS.length) throw new Error('--mesh-threads: auto or integers 1-8, comma-separated');
MESH_THREADS.forEach(checkMeshThreads);
const SUBJECTS = args.subjects ? args.subjects.split(',').map((x) => x.trim()).filter(Boolean) : DEFAULT_SUBJECTS;
const CLICKS_PER_DOT = 5;
const WG_DIR = path.join(REPO_ROOT, 'node_modules', 'webgazer');
const MODELS = args.model.split(',').map((x) => x.trim()).filter(Boolean).map((m) => path.resolve(m));
for (const m of MODELS) if (!existsSync(path.join(m, 'model_card.json'))) throw new Error(`--model ${m}: no model_card.json there`);
const ISOLATIONS = args.isolated ? ['on'] : args.isolation.split(',').map((x) => x.trim()).filter(Boolean);
for (const iso of ISOLATIONS) if (!['auto', 'on', 'off'].includes(iso)) throw new Error(`--isolation: auto, on or off (comma-separated), not ${iso}`);
if (!ISOLATIONS.length || new Set(ISOLATIONS).size !== ISOLATIONS.length) throw new Error('--isolation: one or more distinct values');
const ARMS = MODELS.flatMap((model, mi) => MESH_THREADS.flatMap((meshThreads) => ISOLATIONS.map((isolation) => ({ model, mi, meshThreads, isolation }))));
const armName = (a) => [MODELS.length > 1 ? path.relative(REPO_ROOT, a.model) : null, MESH_THREADS.length > 1 || a.meshThreads !== 'auto' ? `meshThreads ${a.meshThreads}` : null,
  ISOLATIONS.length > 1 ? `isolation ${a.isolation}` : null].filter(Boolean).join(', ');
const armKey = (a) => `${a.mi}:${a.meshThreads}:${a.isolation}`;
const prepareSession = (i) => prepareLiveSession(i, { fps: FPS, freeMs: FREE_MS, subjects: SUBJECTS });

/** The aggregate CPU counters of /proc/stat (Linux; null elsewhere), in clock ticks. */
function cpuTicks() {
  try {
    const f = readFileSync('/proc/stat', 'utf8').split('\n')[0].trim().split(/\s+/).slice(1).map(Number);
    // user nice system idle iowait irq softirq steal
    return { busy: f[0] + f[1] + f[2] + f[5] + f[6], idle: f[3] + f[4], steal: f[7] ?? 0 };
  } catch { return null; }
}

/**
 * Load average, the page cache's dirty megabytes (Linux; null elsewhere), CPU counters and the speed
 * probe (lib/speed_probe.mjs), before a session. The stages of a session in the VM's slow regime
 * (docs/tracker/realtime.md) are 1.5-1.7x slower; if the probe is too, the machine was, not the code.
 */
function machineState() {
  let dirtyMb = null;
  try {
    const m = /^Dirty:\s+(\d+) kB/m.exec(readFileSync('/proc/meminfo', 'utf8'));
    if (m) dirtyMb = Math.round(Number(m[1]) / 1024);
  } catch { /* not Linux */ }
  return { load: os.loadavg(), dirtyMb, probeMs: speedProbeMs(), ticks: cpuTicks() };
}

/** Share of the CPU time between two cpuTicks() readings that was busy and that the hypervisor stole (null off Linux). */
function cpuShare(a, b) {
  if (!a || !b) return null;
  const busy = b.busy - a.busy, idle = b.idle - a.idle, steal = b.steal - a.steal;
  const all = busy + idle + steal;
  return all > 0 ? { busy: busy / all, steal: steal / all } : null;
}

/** Frame windows of a session in frame indices. */
const frameWindows = (wins, fps) => wins.map((w) => ({ ...w, fromFrame: Math.round((w.fromMs * fps) / 1000), toFrame: Math.round((w.toMs * fps) / 1000) }));

async function runOurs(browser, serverUrl, s, { model: modelDir, meshThreads }) {
  const page = await browser.context.newPage();
  await page.setViewportSize(VIEW);
  page.on('pageerror', (e) => console.error(`[ours] page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') console.error(`[ours] ${m.text().slice(0, 300)}`); });
  await page.route((u) => u.pathname.startsWith('/__rt_model__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__rt_model__\//, ''));
    const file = path.join(modelDir, rel);
    if (!file.startsWith(modelDir) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file) });
  });
  await page.goto(`${serverUrl}/api/health`);
  await page.addScriptTag({ content: codeReaderSource() });
  const n = s.truth.length;
  const res = await page.evaluate(async ({ n, calib, focal, screen, code, landmarks, holdInput, meshRuntime, meshThreads }) => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: '/__rt_model__/', focalPx: focal, screen, landmarks, calibration: { bufferMs: 1e9 }, historyMs: 1e9, historyMax: 100000, holdInput, meshRuntime, meshThreads });
    const samples = [];
    tracker.onGaze((smp) => samples.push({ t: smp.t, x: smp.x, y: smp.y, state: smp.state }));
    await tracker.start();
    const v = tracker.source.video;
    const probe = new OffscreenCanvas(v.videoWidth, v.videoHeight);
    const pctx = probe.getContext('2d', { willReadFrequently: true });
    const frameOfT = new Map();
    const tOfFrame = new Map();
    let passStart = null, passEnd = null, lastK = -1;
    const lastCalibFrame = Math.max(...calib.map((w) => w.toFrame));
    let calibrated = null;
    const done = new Promise((resolve) => {
      const onFrame = (now, md) => {
        pctx.drawImage(v, 0, 0);
        const k = window.__readCode(pctx, v.videoWidth, v.videoHeight, code.bits, code.block);
        const t = md.mediaTime * 1000;
        const prevK = lastK;
        lastK = k;
        // one whole pass: from the first frame near 0 to the last frame (or the wrap back to 0)
        if (passStart === null && k < 5) passStart = { now: performance.now(), t, k };
        if (passStart !== null && passEnd === null) {
          frameOfT.set(Math.round(t * 1000), k);
          if (!tOfFrame.has(k)) tOfFrame.set(k, t);
          if (k >= lastCalibFrame && !calibrated) {
            calibrated = (async () => {
              const c0 = performance.now();
              for (const w of calib) {
                const ts = [];
                for (let f = w.fromFrame; f <= w.toFrame; f++) if (tOfFrame.has(f)) ts.push(tOfFrame.get(f));
                if (ts.length) await tracker.addCalibrationPoint(w.target, { fromMs: Math.min(...ts), toMs: Math.max(...ts), adapt: false });
              }
              const r = await tracker.personalise();
              return { ...r, wallMs: performance.now() - c0 };
            })();
          }
          if (k >= n - 1 || k < prevK - 5) passEnd = { now: performance.now(), t, k };
        }
        if (passEnd) resolve();
        else v.requestVideoFrameCallback(onFrame);
      };
      v.requestVideoFrameCallback(onFrame);
    });
    await done;
    const adapt = await calibrated;
    await tracker.loop.drain?.();
    const stats = tracker.loop.stats();
    const info = tracker.info;
    await tracker.dispose();
    const inPass = samples.filter((x) => x.t >= passStart.t && x.t <= passEnd.t);
    const scored = inPass.map((x) => ({ ...x, frame: frameOfT.get(Math.round(x.t * 1000)) ?? null }));
    return { info, stats, adapt, wallMs: passEnd.now - passStart.now, samples: scored, framesSeen: tOfFrame.size, isolated: Boolean(self.crossOriginIsolated) };
  }, { n, fps: s.fps, calib: frameWindows(s.calib, s.fps), focal: s.script.focal_px ?? (320 / Math.tan(Math.PI / 6)), screen: SCREEN, code: CODE, landmarks: args.landmarks,
    holdInput: { default: null, on: true, off: false, adaptive: 'adaptive' }[args['hold-input']], meshRuntime: args['mesh-runtime'], meshThreads });
  await page.close();
  return res;
}

async function runWebGazer(browser, serverUrl, s) {
  const page = await browser.context.newPage();
  await page.setViewportSize(VIEW);
  const dialogs = [];
  page.on('dialog', (d) => { dialogs.push(d.message()); d.dismiss().catch(() => {}); });
  page.on('pageerror', (e) => console.error(`[webgazer] page error: ${e.message}`));
  const dist = path.join(WG_DIR, 'dist');
  const types = { '.js': 'text/javascript', '.wasm': 'application/wasm', '.data': 'application/octet-stream', '.binarypb': 'application/octet-stream' };
  await page.route((u) => u.hostname === '127.0.0.1' && u.pathname.startsWith('/__wg__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__wg__\//, ''));
    if (rel === 'index.html') return route.fulfill({ contentType: 'text/html', body: '<!doctype html><html><head><meta charset="utf-8"><title>WebGazer real time</title></head><body></body></html>' });
    const file = path.join(dist, rel);
    if (!file.startsWith(dist + path.sep) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: types[path.extname(file)] });
  });
  await page.goto(`${serverUrl}/__wg__/index.html`);
  await page.addScriptTag({ content: codeReaderSource() });
  await page.addScriptTag({ url: '/__wg__/webgazer.js' });
  const clicks = frameWindows(s.calib, s.fps).map((w) => ({
    target: w.target,
    frames: Array.from({ length: CLICKS_PER_DOT }, (_, i) => Math.round(w.fromFrame + ((i + 0.5) * (w.toFrame - w.fromFrame)) / CLICKS_PER_DOT)),
  }));
  const res = await page.evaluate(async ({ n, clicks, view, code }) => {
    const wg = window.webgazer;
    wg.params.faceMeshSolutionPath = '/__wg__/mediapipe/face_mesh';
    wg.saveDataAcrossSessions(false);
    const out = [];
    const pending = clicks.map((c) => ({ target: c.target, frames: [...c.frames] }));
    let recorded = 0, lastK = -1, passStart = null, passEnd = null;
    let resolveDone;
    const done = new Promise((r) => { resolveDone = r; });
    const canvasCtx = () => wg.getVideoElementCanvas().getContext('2d', { willReadFrequently: true });
    wg.setGazeListener((data) => {
      if (passEnd) return;
      const c = wg.getVideoElementCanvas();
      if (!c || !c.width) return;
      const k = window.__readCode(canvasCtx(), c.width, c.height, code.bits, code.block);
      const prevK = lastK;
      lastK = k;
      if (passStart === null && k < 10) passStart = { now: performance.now(), k };
      if (passStart === null) return;
      if (k < prevK - 5) { passEnd = { now: performance.now(), k }; resolveDone(); return; }
      out.push(data && Number.isFinite(data.x) ? { frame: k, x: data.x / view.width - 0.5, y: data.y / view.height - 0.5, state: 'ok' } : { frame: k, x: null, y: null, state: 'noFace' });
      for (const p of pending) {
        while (p.frames.length && k >= p.frames[0]) {
          p.frames.shift();
          if (k - 3 <= (p.frames.length ? p.frames[0] : k)) {
            wg.recordScreenPosition((p.target[0] + 0.5) * view.width, (p.target[1] + 0.5) * view.height, 'click');
            recorded++;
          }
        }
      }
      if (k >= n - 3) { passEnd = { now: performance.now(), k }; resolveDone(); }
    });
    await wg.begin();
    await done;
    const held = wg.getRegression()[0].getData().length;
    wg.end();
    return { out, recorded, held, wallMs: passEnd.now - passStart.now };
  }, { n: s.truth.length, clicks, view: VIEW, code: CODE });
  await page.close();
  return { ...res, dialogs };
}

/** Samples with a frame index -> samples on the truth clock (t = the frame's truth time). */
const onTruthClock = (samples, s) => samples.filter((x) => x.frame !== null && x.frame !== undefined && x.frame < s.truth.length)
  .map((x) => ({ ...x, t: Number(s.truth[x.frame].t_ms) }));

const median = (a) => { const v = a.filter(Number.isFinite).sort((x, y) => x - y); return v.length ? v[v.length >> 1] : null; };

await build();
const sessions = Array.from({ length: nSessions }, (_, i) => prepareSession(i));
// one server per isolation arm (the headers are the server's); WebGazer runs on the first
const servers = Object.fromEntries(await Promise.all(ISOLATIONS.map(async (iso) => [iso, await startServer({ isolation: iso })])));
const server = servers[ISOLATIONS[0]];
const results = [];
try {
  for (const [si, s] of sessions.entries()) {
    const browser = await launchBrowser({ fakeVideo: s.coded });
    try {
      const arms = si % 2 ? [...ARMS].reverse() : ARMS;
      const runs = [];
      for (const arm of arms) {
        const before = machineState();
        console.log(`${s.name}: WebEyeTrack live${armName(arm) ? ` (${armName(arm)})` : ''} ... (load ${before.load.map((x) => x.toFixed(2)).join(' ')}, ${before.dirtyMb} MB waiting to be written to disk, speed probe ${before.probeMs.toFixed(1)} ms)`);
        const sampler = startSpeedProbeSampler();
        let ours, probeDuring;
        try { ours = await runOurs(browser, servers[arm.isolation].url, s, arm); } finally { probeDuring = sampler.stop(); }
        runs.push({ arm, ours, before, probeDuring, cpuDuring: cpuShare(before.ticks, cpuTicks()) });
      }
      let wg = null;
      if (!args['no-webgazer']) {
        console.log(`${s.name}: WebGazer live ...`);
        wg = await runWebGazer(browser, server.url, s);
      }
      const python = new Map();
      if (!args['no-python']) {
        for (const m of MODELS) {
          console.log(`${s.name}: webeyetrack track (offline, every frame${MODELS.length > 1 ? `, ${path.relative(REPO_ROOT, m)}` : ''}) ...`);
          const py = trackPython(s, s.calib, m, { screen: SCREEN });
          python.set(m, { initial: scoreWindows(py.samples, s.initial, s.script), final: scoreWindows(py.samples, s.final, s.script), ms: py.ms });
        }
      }
      for (const { arm, ours, before, probeDuring, cpuDuring } of runs) {
        const oursT = onTruthClock(ours.samples, s);
        const r = {
          name: s.name, frames: s.truth.length, fps: s.fps, landmarks: ours.info.landmarks, backend: ours.info.backend,
          model: path.relative(REPO_ROOT, arm.model), arm: armKey(arm), meshThreadsRequested: arm.meshThreads, isolation: arm.isolation, isolated: ours.isolated,
          ours: {
            samplesPerSecond: (ours.samples.length * 1000) / ours.wallMs, samples: ours.samples.length, framesSeen: ours.framesSeen,
            latency: ours.stats.latency, drops: ours.stats.drops, dropped: ours.stats.dropped, failed: ours.stats.failed,
            stages: Object.fromEntries(Object.entries(ours.stats.stages).map(([k, v]) => [k, v.p50])),
            personalise: ours.adapt,
            initial: scoreWindows(oursT, s.initial, s.script), final: scoreWindows(oursT, s.final, s.script),
          },
          blocked: browser.blocked.length, machineBefore: before, cpuDuring, probeDuring, holdInput: args['hold-input'],
        };
        if (wg) {
          const wgT = onTruthClock(wg.out, s);
          r.webgazer = { samplesPerSecond: (wg.out.length * 1000) / wg.wallMs, samples: wg.out.length, clicks: wg.recorded, held: wg.held,
            initial: scoreWindows(wgT, s.initial, s.script), final: scoreWindows(wgT, s.final, s.script), dialogs: wg.dialogs };
        }
        if (python.has(arm.model)) r.python = python.get(arm.model);
        results.push(r);
      }
    } finally {
      await browser.close();
    }
  }
} finally {
  for (const sv of Object.values(servers)) await sv.stop();
}

const f = (x, d = 2) => (x === null || x === undefined || !Number.isFinite(x) ? '-' : x.toFixed(d));
const acc = (rep) => rep?.overall?.accuracy?.cm ?? null;
console.log(`\nmachine: ${os.cpus().length} cores, load ${os.loadavg().map((x) => x.toFixed(2)).join(' ')}; model${MODELS.length > 1 ? 's' : ''} ${MODELS.map((m) => path.relative(REPO_ROOT, m)).join(', ')}`);
for (const r of results) {
  const thr = r.landmarks.meshThreads ? ` (${r.landmarks.meshThreads} thread${r.landmarks.meshThreads > 1 ? 's' : ''}${r.landmarks.meshThreadsReason ? `: ${r.landmarks.meshThreadsReason}` : ''})` : '';
  console.log(`\n${r.name} (${r.frames} frames at ${r.fps} fps; landmarks ${r.landmarks.backend} in ${r.landmarks.where}${r.landmarks.meshRuntime ? `, mesh on ${r.landmarks.meshRuntime}${thr}` : ''}, TF.js ${r.backend}; page ${r.isolated ? '' : 'not '}cross-origin isolated)`);
  const o = r.ours;
  console.log(`  WebEyeTrack: ${f(o.samplesPerSecond, 1)} samples/s; latency p50 ${f(o.latency.p50, 0)} ms, p95 ${f(o.latency.p95, 0)} ms; dropped ${o.dropped} (${JSON.stringify(o.drops)}), failed ${o.failed}`);
  console.log(`  stage medians (ms): ${Object.entries(o.stages).map(([k, v]) => `${k} ${f(v, 1)}`).join(', ')}`);
  console.log(`  machine: speed probe ${f(r.machineBefore.probeMs, 1)} ms before, during our run median ${f(r.probeDuring.median, 1)} / p90 ${f(r.probeDuring.p90, 1)} / max ${f(r.probeDuring.max, 1)} ms (${r.probeDuring.readings.length} readings); CPU busy ${r.cpuDuring ? f(100 * r.cpuDuring.busy, 0) : '-'} %, stolen ${r.cpuDuring ? f(100 * r.cpuDuring.steal, 1) : '-'} %`);
  console.log(`  personalisation: ${o.personalise?.ms ?? '-'} ms in the worker, ${f(o.personalise?.wallMs, 0)} ms with collection and messaging (${o.personalise?.samples ?? '-'} samples)`);
  console.log(`  accuracy cm  head still / moved: WebEyeTrack ${f(acc(o.initial))} / ${f(acc(o.final))}` +
    (r.python ? `; webeyetrack track ${f(acc(r.python.initial))} / ${f(acc(r.python.final))}` : '') +
    (r.webgazer ? `; WebGazer ${f(acc(r.webgazer.initial))} / ${f(acc(r.webgazer.final))}` : ''));
  if (r.webgazer) console.log(`  WebGazer: ${f(r.webgazer.samplesPerSecond, 1)} samples/s, ${r.webgazer.clicks} clicks (${r.webgazer.held} held)`);
}
/** Pooled figures and the aims over some of the results (one meshThreads value). */
function pooled(rs) {
  const pool = (sel) => { const v = rs.map(sel).filter(Number.isFinite); return v.length ? v.reduce((a, b) => a + b, 0) / v.length : null; };
  const sps = pool((r) => r.ours.samplesPerSecond), wgSps = pool((r) => r.webgazer?.samplesPerSecond);
  const ourFinal = pool((r) => acc(r.ours.final)), wgFinal = pool((r) => acc(r.webgazer?.final));
  const ourInit = pool((r) => acc(r.ours.initial)), pyInit = pool((r) => acc(r.python?.initial)), pyFinal = pool((r) => acc(r.python?.final));
  const stage = (k) => median(rs.map((r) => r.ours.stages[k]));
  const aims = [
    ['>= 25 samples/s end to end', sps, sps === null ? null : sps >= 25],
    ['>= 3x WebGazer samples/s', wgSps ? sps / wgSps : null, wgSps ? sps / wgSps >= 3 : null],
    ['landmarks <= 20 ms', stage('landmarks'), stage('landmarks') <= 20],
    ['geometry + eye patch <= 3 ms', stage('geometry') + stage('eyePatch'), stage('geometry') + stage('eyePatch') <= 3],
    ['BlazeGaze <= 5 ms', stage('model'), stage('model') <= 5],
    ['9-point personalisation <= 0.5 s (wall)', pool((r) => r.ours.personalise?.wallMs) / 1000, pool((r) => r.ours.personalise?.wallMs) <= 500],
    ['browser within 10 % of webeyetrack track (head still)', pyInit ? ourInit / pyInit : null, pyInit ? ourInit / pyInit <= 1.1 : null],
    ['browser within 10 % of webeyetrack track (head moved)', pyFinal ? ourFinal / pyFinal : null, pyFinal ? ourFinal / pyFinal <= 1.1 : null],
    ['final dots <= 0.6 x WebGazer', wgFinal ? ourFinal / wgFinal : null, wgFinal ? ourFinal / wgFinal <= 0.6 : null],
  ];
  return { sps, wgSps, ourInit, ourFinal, pyInit, pyFinal, wgFinal, aims };
}
const verdict = (ok) => (ok === null ? 'n/a' : ok ? 'PASS' : 'FAIL');
const byArm = ARMS.map((a) => ({ ...a, name: armName(a), ...pooled(results.filter((r) => r.arm === armKey(a))) }));
for (const a of byArm) {
  const n = results.filter((r) => r.arm === armKey(a)).length;
  console.log(`\npooled over ${n} sessions${ARMS.length > 1 ? ` (${a.name})` : ''}: WebEyeTrack ${f(a.sps, 1)} samples/s, WebGazer ${f(a.wgSps, 1)}; accuracy head still / moved ${f(a.ourInit)} / ${f(a.ourFinal)} cm (track ${f(a.pyInit)} / ${f(a.pyFinal)}, WebGazer - / ${f(a.wgFinal)})`);
  for (const [what, value, ok] of a.aims) console.log(`  ${verdict(ok)}  ${what}: ${f(value)}`);
}
if (ARMS.length > 1) {
  console.log(`\nper session, landmarks / BlazeGaze ms per arm (${ARMS.map((a, i) => `${i + 1}: ${armName(a)}`).join('; ')}; same clip, same browser, back to back):`);
  for (const name of [...new Set(results.map((r) => r.name))]) {
    const rs = results.filter((r) => r.name === name);
    console.log(`  ${name}: ${rs.map((r) => `${ARMS.findIndex((a) => armKey(a) === r.arm) + 1}: ${f(r.ours.stages.landmarks, 1)} / ${f(r.ours.stages.model, 1)} (probe ${f(r.probeDuring.median, 1)})`).join('; ')}`);
  }
}
const aims = byArm[0].aims;
const blocked = results.reduce((a, r) => a + r.blocked, 0);
console.log(`requests outside 127.0.0.1: ${blocked}`);
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify({ args, results, aims: aims.map(([what, value, ok]) => ({ what, value, ok })),
  byArm: byArm.map((a) => ({ model: path.relative(REPO_ROOT, a.model), meshThreads: a.meshThreads, aims: a.aims.map(([what, value, ok]) => ({ what, value, ok })) })) }, null, 2));
console.log(`report: ${path.relative(REPO_ROOT, args.out)}`);
if (blocked) process.exitCode = 1;
