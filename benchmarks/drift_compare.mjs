// Drift under head movement: WebEyeTrack against WebGazer 3.5.3 on the same synthetic sessions.
//
//   node benchmarks/drift_compare.mjs [--sessions 3] [--subjects a-v103,b-v111,...] [--model models_tfjs/blazegaze]
//        [--free-ms 20000] [--dot-ms 1500] [--clicks-per-dot 5] [--out build/bench/drift_compare.json]
//
// AIMS (from the issue; printed with PASS/FAIL beside them, on the pooled figures of all sessions):
//   1. our final-dot error is at most 20 % above our initial-dot error   (ours final / ours initial <= 1.2)
//   2. our final-dot error is at most 0.6 x WebGazer's final-dot error   (ours final / WebGazer final <= 0.6)
// "Error" is validation accuracy (mean offset from the dot); the verdict is given in cm on the
// screen and, separately, in degrees.
//
// SESSIONS. `webeyetrack synth session` renders each one once into build/bench/drift/<name>/ (kept
// for reruns; re-rendered when its script changes). Every script: 15 fps, 640x480, hfov 60 deg,
// screen 34 x 19 cm (camera 1 cm above it), and four phases:
//   0 calibration: 3x3 grid, 1500 ms per dot
//   1 validation "initial": the 5 VALIDATION_TARGETS, 1500 ms per dot, head at its rest pose
//   2 free looking, 20000 ms, head drifting / leaning / turning (the renderer's defaults) AND a
//     head_offset (the rest pose glides there over the phase's first 1.5 s)
//   3 validation "final": the same 5 dots, 1500 ms per dot, with the same head_offset
// Session i uses subject i of --subjects (default astronaut-v103, grace_hopper-v111,
// astronaut-v127: faces the synthetic training set, v000-v059 of each identity, never saw; a
// subject the model card lists among its training subjects is flagged in the output), seed
// 101 + i and head offset i of OFFSETS below; beyond the list both cycle (variation index + 50 per
// round, offsets mirrored except distance). --free-ms / --dot-ms shorten a debugging run (they go
// into the directory name, so the full-length cache is not overwritten). session.y4m is deleted
// after rendering (only a fake camera needs it).
//
// WINDOWS. As in tracker_compare_session.mjs: one window per dot, the frames of truth.csv with that
// phase_index/dot_index and `saccade == 0` (eyes landed). Frames are addressed by their truth.csv
// row (frame k = t_ms of row k), so both trackers see exactly the same frames in every window.
// Scoring: `validationMetrics` (web/src/tracker/metrics.js) on the validation windows, normalised
// coordinates ((0,0) = screen centre, +-0.5 = edges) on a 34 x 19 cm screen of 1280 x 720 px; for
// degrees each sample gets the TRUE eye-to-target distance of its frame (truth.csv
// eye_to_target_cm), for both trackers alike (WebGazer has no distance estimate; the final dots are
// seen from a different distance than the initial ones). Both validation phases show the SAME 5
// dots (VALIDATION_TARGETS, none on the calibration grid), so the final/initial ratio measures the
// head movement, not a different dot set; the "centre only" row is the error of always answering
// the screen centre.
//
// FRAMES. Both trackers read session.webm through a <video> that is seeked, paused, to the middle
// of frame k ((k + 0.5) / fps). Two things make that exact (web/test/browser/session_compare.js
// does the same):
//   * the <video> plays a Blob URL of the file (fetched once through page.route). A route.fulfill
//     answer has no Range support, and Chromium then cannot seek it: currentTime stays 0 and
//     'seeked' still fires, so every "frame" is frame 0.
//   * after 'seeked' it waits for requestVideoFrameCallback to report mediaTime = k / fps: right
//     after 'seeked' Chromium sometimes still paints the previous frame (11 of 214 frames in one test).
// Each page checksums the frame it gave its tracker (our page: the video drawn into a probe
// canvas; WebGazer's: WebGazer's own canvas after its loop painted it); the report says how many
// of the checksums agree between the two pages (all must) and how many repeat the previous frame.
//
// WEBEYETRACK. The mechanism of tracker_compare_session.mjs (trackBrowser in session_compare.js),
// with the exact frame stepping above: a page on `webeyetrack serve`,
// WebEyeTrack.create({modelUrl: --model, focalPx: the session's, screen 34 x 19 cm / 1280 x 720 px,
// camera 1 cm above, calibration.bufferMs and historyMs 1e9}), a detached <video> seeked to frame
// k as above, then tracker.processFrame(video, t_k) with t_k from truth.csv; right after the last
// calibration frame every calibration window is added (`addCalibrationPoint`, adapt: false) and the head is
// personalised once (`personalise`). One sample per frame.
//
// WEBGAZER 3.5.3 (node_modules/webgazer, dist/webgazer.js; nothing fetched from a CDN). A second
// page on the same 127.0.0.1 origin, viewport 1280 x 720 (the "screen"); dist/webgazer.js, its
// bundled MediaPipe face_mesh (dist/mediapipe/face_mesh, the same @mediapipe/face_mesh
// 0.4.1633559619 build we use) and session.webm are served from disk by playwright `page.route`
// under /__wg__/. How the frames reach it, deterministically and one by one:
//   * webgazer.setStaticVideo(stream) with a MediaStream of a black 640x480 canvas, then
//     webgazer.begin(): WebGazer builds its own <video id="webgazerVideoFeed">, its canvas
//     (sized to the video, 640x480), starts MediaPipe and runs one iteration of its loop().
//   * window.requestAnimationFrame is wrapped before WebGazer starts: an async-function callback
//     (WebGazer's loop() is the only one: `async function loop()`, which re-schedules itself with
//     requestAnimationFrame at its end) is held instead of scheduled; everything else goes to the
//     real requestAnimationFrame. The script checks it is always the same function.
//   * WebGazer's own <video> is then pointed at session.webm (srcObject = null, src = a Blob URL
//     of the file, paused, autoplay off). For every frame k: seek that video to frame k as above,
//     then run ONE iteration of WebGazer's own loop() (the held callback) and await it. That
//     iteration does what it does on a webcam: paints the video into its canvas, finds the
//     face (MediaPipe on the video element), cuts the eye patches, runs ridge regression + its
//     Kalman filter and calls the gaze listener (webgazer.setGazeListener) with {x, y} in page px,
//     or null (no face / eye features; also before any click). So: one prediction per truth.csv
//     frame, in order, nothing skipped, nothing timed by the wall clock.
//   * Calibration: in each calibration window, on --clicks-per-dot (default 5) frames spread
//     evenly over the window, right after that frame's loop iteration:
//     webgazer.recordScreenPosition(x_px, y_px, 'click') with the dot at
//     x_px = (x + 0.5) * 1280, y_px = (y + 0.5) * 720 (page px). 9 dots x 5 = 45 clicks, as in
//     WebGazer's own calibration page (5 clicks per dot); WebGazer keeps only its last 50 clicks
//     (DataWindow(50) in util_regression.mjs), so more would silently drop the first dots:
//     clicks x dots is capped at 50.
//   * Scoring: the listener's {x, y} on the validation frames mapped back to normalised
//     (x / 1280 - 0.5, y / 720 - 0.5); null counts as lost ('noFace'). WebGazer has no blink state.
// WebGazer options: all defaults (ridge regression 'ridge', applyKalmanFilter true, trackEye
// 'both', its video preview / face overlay / feedback box / gaze dot shown, mouse listeners on, no
// mouse events happen), except faceMeshSolutionPath (the local copy) and
// saveDataAcrossSessions(false) (nothing from an earlier run in IndexedDB; the browser profile is
// fresh anyway). webgazer.begin() alerts "works only over https" on http://127.0.0.1; the alert is
// dismissed and noted. Its loop is driven as above instead of by the display's frame clock.
//
// Every request not to 127.0.0.1 is blocked and recorded by the test harness; the script prints
// how many there were and fails (exit code 1) if there was any.
//
// Output: a table per session and pooled over all sessions (initial / final accuracy in cm and
// deg, precision in cm, drift = final / initial accuracy, WebEyeTrack final / WebGazer final, data
// loss), the aims with PASS/FAIL, and everything (per-dot reports, per-frame predictions) in
// --out. Slow: both trackers run MediaPipe on SwiftShader in headless Chromium. A full session is
// 727 frames: on this project's 2-core machine, shared with a training job, about 75 s to render,
// 6-7 min for WebEyeTrack and 4 min for WebGazer (11-13 min a session).

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { validationMetrics } from '../web/src/tracker/metrics.js';
import { REPO_ROOT, launchBrowser, startServer, tempDir } from '../web/test/browser/harness.js';
import { installPageHelpers } from '../web/test/browser/session_compare.js';
import { protocolScript } from './lib/live_sessions.mjs';

const { values: args } = parseArgs({
  options: {
    sessions: { type: 'string', default: '3' },
    subjects: { type: 'string' },
    model: { type: 'string', default: path.join(REPO_ROOT, 'models_tfjs', 'blazegaze') },
    'free-ms': { type: 'string', default: '20000' },
    'dot-ms': { type: 'string', default: '1500' },
    'clicks-per-dot': { type: 'string', default: '5' },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'drift_compare.json') },
  },
});
const nSessions = Number(args.sessions);
const freeMs = Number(args['free-ms']);
const dotMs = Number(args['dot-ms']);
if (!(nSessions >= 1) || !(freeMs > 0) || !(dotMs > 0)) throw new Error('--sessions, --free-ms and --dot-ms must be positive');

const VIEW = { width: 1280, height: 720 }; // the page viewport = the screen, in px
const SCREEN = { widthCm: 34, heightCm: 19, widthPx: VIEW.width, heightPx: VIEW.height, cameraOffsetCm: 1 };
const WG_MAX_CLICKS = 50; // webgazer/src/util_regression.mjs: dataWindow = 50
// Faces the synthetic training set never saw (it renders v000-v059 of each identity); the
// shipped model card lists its training subjects, and a session on one of them is flagged.
const SUBJECTS = args.subjects ? args.subjects.split(',').map((x) => x.trim()).filter(Boolean) : ['astronaut-v103', 'grace_hopper-v111', 'astronaut-v127'];
const OFFSETS = [
  { x_cm: 4, distance_cm: -8, yaw_deg: 8 },
  { x_cm: -5, y_cm: 2, distance_cm: 7, yaw_deg: -10 },
  { x_cm: 3, y_cm: -2, distance_cm: -5, yaw_deg: -6, pitch_deg: 6 },
];
const PY = path.join(REPO_ROOT, '.venv', 'bin');
const WG_DIR = path.join(REPO_ROOT, 'node_modules', 'webgazer');

const modelDir = path.resolve(args.model);
const card = JSON.parse(readFileSync(path.join(modelDir, 'model_card.json'), 'utf8'));
if (card.test_fixture) console.warn(`NOTE: ${card.name} is the TEST FIXTURE model: its errors are not gaze accuracy`);
const trainSubjects = new Set(card.training?.data?.subjects?.train ?? []);
const wgVersion = JSON.parse(readFileSync(path.join(WG_DIR, 'package.json'), 'utf8')).version;
if (wgVersion !== '3.5.3') throw new Error(`node_modules/webgazer is ${wgVersion}, expected 3.5.3 (run npm ci)`);

/** Session i: subject, seed, head offset, script. */
function sessionSpec(i) {
  const round = Math.floor(i / SUBJECTS.length);
  const base = SUBJECTS[i % SUBJECTS.length];
  const [identity, variation] = base.split('-v');
  const subject = round === 0 ? base : `${identity}-v${String(Number(variation) + 50 * round).padStart(3, '0')}`;
  const sign = round % 2 === 0 ? 1 : -1;
  const offset = Object.fromEntries(Object.entries(OFFSETS[i % OFFSETS.length]).map(([k, v]) => [k, k === 'distance_cm' ? v : sign * v]));
  const seed = 101 + i;
  const script = protocolScript({ seed, subject, fps: 15, offset, dotMs, freeMs,
    free: { drift_cm: 3, lean_cm: 10, yaw_deg: 15, pitch_deg: 8 } });
  const short = freeMs !== 20000 || dotMs !== 1500 ? `-free${freeMs}-dot${dotMs}` : '';
  return { name: `${i}-${subject}${short}`, subject, seed, offset, script, seenInTraining: trainSubjects.has(subject) };
}

/** Render (or reuse) the session; returns its truth rows and metadata. */
function loadSession(spec) {
  const dir = path.join(REPO_ROOT, 'build', 'bench', 'drift', spec.name);
  const scriptFile = path.join(dir, 'bench_script.json');
  const want = JSON.stringify(spec.script, null, 2);
  const cached = existsSync(path.join(dir, 'truth.csv')) && existsSync(path.join(dir, 'session.webm')) && existsSync(scriptFile) && readFileSync(scriptFile, 'utf8') === want;
  if (!cached) {
    rmSync(dir, { recursive: true, force: true });
    mkdirSync(dir, { recursive: true });
    const tmp = tempDir('webeyetrack-drift-');
    writeFileSync(path.join(tmp, 'script.yaml'), want); // JSON is YAML
    console.log(`rendering ${spec.name} ...`);
    execFileSync(path.join(PY, 'webeyetrack'), ['synth', 'session', '--script', path.join(tmp, 'script.yaml'), '--out', dir], { stdio: 'inherit' });
    rmSync(tmp, { recursive: true, force: true });
    rmSync(path.join(dir, 'session.y4m'), { force: true }); // only for a fake camera; ~0.5 MB a frame
    writeFileSync(scriptFile, want);
  }
  const rows = readFileSync(path.join(dir, 'truth.csv'), 'utf8').trim().split(/\r?\n/);
  const head = rows[0].split(',');
  const truth = rows.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [head[i], v])));
  const meta = JSON.parse(readFileSync(path.join(dir, 'session.json'), 'utf8'));
  return { dir, video: path.join(dir, 'session.webm'), truth, meta };
}

/** One window per dot of the phase with index `phaseIndex`: the truth rows (frame indices) with the eyes on it. */
function windows(truth, phaseIndex) {
  const by = new Map();
  truth.forEach((r, k) => {
    if (Number(r.phase_index) !== phaseIndex || r.saccade !== '0' || r.dot_index === '-1') return;
    const w = by.get(r.dot_index) ?? { target: [Number(r.dot_x), Number(r.dot_y)], frames: [] };
    w.frames.push(k);
    by.set(r.dot_index, w);
  });
  return [...by.values()].map((w) => ({ ...w, fromMs: Number(truth[w.frames[0]].t_ms), toMs: Number(truth[w.frames.at(-1)].t_ms) }));
}

/** Our tracker on every frame of the session (the tracker_compare_session.mjs mechanism). */
async function runOurs(context, serverUrl, s) {
  const page = await context.newPage();
  await page.setViewportSize(VIEW);
  page.on('console', (m) => { if (m.text().startsWith('[drift]')) console.log(m.text()); });
  page.on('pageerror', (e) => console.error(`[ours page error] ${e.message}`));
  await page.route((url) => url.hostname === '127.0.0.1' && url.pathname.startsWith('/__cmp__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__cmp__\//, ''));
    const file = rel === 'session.webm' ? s.video : path.join(modelDir, rel.replace(/^model\//, ''));
    if (!file.startsWith(s.dir) && !file.startsWith(modelDir)) return route.fulfill({ status: 404, body: 'not found' });
    if (!existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: file.endsWith('.webm') ? 'video/webm' : undefined });
  });
  await page.addInitScript(installPageHelpers);
  await page.goto(`${serverUrl}/api/health`);
  const t0 = Date.now();
  const samples = await page.evaluate(async ({ times, fps, calib, focal, screen, name }) => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: '/__cmp__/model/', focalPx: focal, screen, calibration: { bufferMs: 1e9, maxBufferFrames: 1e9 }, historyMs: 1e9, historyMax: 1e9 });
    const v = document.createElement('video');
    v.muted = true;
    // a Blob URL: route.fulfill answers without Range support, and Chromium then cannot seek
    // (currentTime stays 0, 'seeked' still fires: every "frame" would be frame 0)
    v.src = URL.createObjectURL(await (await fetch('/__cmp__/session.webm')).blob());
    await new Promise((r, j) => { v.onloadeddata = r; v.onerror = () => j(new Error('video failed to load')); });
    // probe canvas: only for the frame checksum (the tracker reads the video itself)
    const probe = document.createElement('canvas');
    probe.width = v.videoWidth;
    probe.height = v.videoHeight;
    const pctx = probe.getContext('2d', { willReadFrequently: true });
    const lastCalib = Math.max(...calib.map((w) => w.toMs));
    const out = [];
    let calibrated = false;
    for (let k = 0; k < times.length; k++) {
      const t = times[k];
      await window.__seekFrame(v, k, fps);
      pctx.drawImage(v, 0, 0, probe.width, probe.height);
      const sum = window.__frameSum(pctx.getImageData(0, 0, probe.width, probe.height).data);
      const smp = await tracker.processFrame(v, t);
      out.push({ t: smp.t, x: smp.x, y: smp.y, state: smp.state, sum });
      if (!calibrated && t >= lastCalib) {
        for (const w of calib) await tracker.addCalibrationPoint(w.target, { fromMs: w.fromMs, toMs: w.toMs, adapt: false });
        await tracker.personalise(t);
        calibrated = true;
      }
      if ((k + 1) % 100 === 0) console.log(`[drift] ${name} WebEyeTrack ${k + 1}/${times.length} frames`);
    }
    await tracker.dispose();
    return out;
  }, { times: s.truth.map((r) => Number(r.t_ms)), fps: s.meta.fps, calib: s.calib, focal: s.meta.focal_px, screen: SCREEN, name: s.spec.name });
  await page.close();
  return { samples, ms: Date.now() - t0 };
}

/** WebGazer on every frame of the session, driven one loop iteration per frame (see the header). */
async function runWebGazer(context, serverUrl, s, clickFrames) {
  const page = await context.newPage();
  await page.setViewportSize(VIEW);
  const dialogs = [];
  page.on('dialog', (d) => { dialogs.push(`${d.type()}: ${d.message()}`); d.dismiss().catch(() => {}); });
  page.on('console', (m) => { if (m.text().startsWith('[drift]')) console.log(m.text()); });
  page.on('pageerror', (e) => console.error(`[webgazer page error] ${e.message}`));
  const dist = path.join(WG_DIR, 'dist');
  const types = { '.js': 'text/javascript', '.wasm': 'application/wasm', '.data': 'application/octet-stream', '.binarypb': 'application/octet-stream', '.webm': 'video/webm', '.map': 'application/json' };
  await page.route((url) => url.hostname === '127.0.0.1' && url.pathname.startsWith('/__wg__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__wg__\//, ''));
    if (rel === 'index.html') {
      return route.fulfill({ contentType: 'text/html', body: '<!doctype html><html><head><meta charset="utf-8"><title>WebGazer drift</title></head><body></body></html>' });
    }
    const file = rel === 'session.webm' ? s.video : path.join(dist, rel);
    if ((file !== s.video && !file.startsWith(dist + path.sep)) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: types[path.extname(file)] });
  });
  await page.addInitScript(installPageHelpers);
  // Hold WebGazer's loop instead of letting the display clock run it (installed before any page script).
  await page.addInitScript(() => {
    const real = window.requestAnimationFrame.bind(window);
    window.__wgLoop = { fn: null, calls: 0, others: 0 };
    window.requestAnimationFrame = (cb) => {
      if (typeof cb === 'function' && cb.constructor && cb.constructor.name === 'AsyncFunction') {
        const L = window.__wgLoop;
        if (L.fn && L.fn !== cb) throw new Error('a second async requestAnimationFrame callback: not only WebGazer\'s loop');
        L.fn = cb;
        L.calls++;
        return 0;
      }
      window.__wgLoop.others++;
      return real(cb);
    };
  });
  await page.goto(`${serverUrl}/__wg__/index.html`);
  await page.addScriptTag({ url: '/__wg__/webgazer.js' });
  const t0 = Date.now();
  const res = await page.evaluate(async ({ n, fps, width, height, clicks, view, name }) => {
    const wg = window.webgazer;
    const L = window.__wgLoop;
    const wait = (cond, ms, what) => new Promise((resolve, reject) => {
      const until = performance.now() + ms;
      const tick = () => {
        if (cond()) resolve();
        else if (performance.now() > until) reject(new Error(`timed out waiting for ${what}`));
        else setTimeout(tick, 50);
      };
      tick();
    });
    wg.params.faceMeshSolutionPath = '/__wg__/mediapipe/face_mesh';
    wg.saveDataAcrossSessions(false);
    let last;
    wg.setGazeListener((data) => { last = data; });
    // A black canvas stream only to let begin() build its video element and start MediaPipe.
    const canvas = document.createElement('canvas');
    canvas.width = width;
    canvas.height = height;
    const ctx = canvas.getContext('2d');
    const paint = () => { ctx.fillStyle = '#000'; ctx.fillRect(0, 0, width, height); };
    paint();
    const stream = canvas.captureStream();
    const painter = setInterval(paint, 100);
    wg.setStaticVideo(stream);
    wg.begin();
    await wait(() => L.fn, 180000, 'WebGazer to start (its first loop iteration)');
    clearInterval(painter);
    const loop = L.fn;
    const v = document.getElementById(wg.params.videoElementId);
    if (!(v instanceof HTMLVideoElement)) throw new Error('WebGazer video element not found');
    v.autoplay = false;
    v.muted = true;
    v.pause();
    v.srcObject = null;
    stream.getTracks().forEach((t) => t.stop());
    const src = URL.createObjectURL(await (await fetch('/__wg__/session.webm')).blob()); // seekable (see runOurs)
    await new Promise((r, j) => { v.onloadeddata = r; v.onerror = () => j(new Error('session.webm failed to load in WebGazer\'s video')); v.src = src; });
    v.pause();
    const wgCanvas = wg.getVideoElementCanvas();
    if (v.videoWidth !== width || v.videoHeight !== height || wgCanvas.width !== width || wgCanvas.height !== height) {
      throw new Error(`size mismatch: video ${v.videoWidth}x${v.videoHeight}, WebGazer canvas ${wgCanvas.width}x${wgCanvas.height}, session ${width}x${height}`);
    }
    const clickAt = new Map(clicks.map((c) => [c.frame, c.target]));
    const out = [];
    let recorded = 0;
    for (let k = 0; k < n; k++) {
      await window.__seekFrame(v, k, fps);
      last = undefined;
      const before = L.calls;
      await loop(performance.now());
      if (last === undefined || L.calls !== before + 1 || L.fn !== loop) throw new Error(`frame ${k}: WebGazer's loop did not run exactly once`);
      // what WebGazer's loop just painted into its own canvas and analysed
      const sum = window.__frameSum(wgCanvas.getContext('2d', { willReadFrequently: true }).getImageData(0, 0, width, height).data);
      out.push(last && Number.isFinite(last.x) && Number.isFinite(last.y) ? { x: last.x, y: last.y, sum } : { sum });
      const target = clickAt.get(k);
      if (target) {
        const had = wg.getRegression()[0].getData().length;
        wg.recordScreenPosition((target[0] + 0.5) * view.width, (target[1] + 0.5) * view.height, 'click');
        recorded += wg.getRegression()[0].getData().length - had;
      }
      if ((k + 1) % 100 === 0) console.log(`[drift] ${name} WebGazer ${k + 1}/${n} frames`);
    }
    return { out, recorded, held: wg.getRegression()[0].getData().length, others: L.others, regression: wg.getRegression().map((r) => r.name), params: { applyKalmanFilter: wg.params.applyKalmanFilter, trackEye: wg.params.trackEye, faceMeshSolutionPath: wg.params.faceMeshSolutionPath, saveDataAcrossSessions: wg.params.saveDataAcrossSessions } };
  }, { n: s.truth.length, fps: s.meta.fps, width: s.meta.width, height: s.meta.height, clicks: clickFrames, view: VIEW, name: s.spec.name });
  await page.close();
  const samples = res.out.map((p, k) => {
    const ok = p.x !== undefined;
    return {
      t: Number(s.truth[k].t_ms),
      x: ok ? p.x / VIEW.width - 0.5 : null,
      y: ok ? p.y / VIEW.height - 0.5 : null,
      xPx: ok ? p.x : null, yPx: ok ? p.y : null,
      state: ok ? 'ok' : 'noFace',
      sum: p.sum,
    };
  });
  return { samples, ms: Date.now() - t0, clicksAsked: clickFrames.length, clicksRecorded: res.recorded, clicksHeld: res.held, otherRafCallbacks: res.others, regression: res.regression, params: res.params, dialogs };
}

/** validationMetrics over windows, each sample with the frame's true eye-to-target distance. */
function score(wins, samplesOf) {
  return validationMetrics(wins.map((w) => ({
    target: w.target,
    samples: w.frames.map((k) => ({ ...samplesOf(w)[k], faceDistanceCm: Number(w.truth[k].eye_to_target_cm) })),
  })), SCREEN);
}

const specs = Array.from({ length: nSessions }, (_, i) => sessionSpec(i));
const sessions = specs.map((spec) => {
  const s = { spec, ...loadSession(spec) };
  s.calib = windows(s.truth, 0);
  s.initial = windows(s.truth, 1);
  s.final = windows(s.truth, 3);
  if (s.calib.length !== 9 || s.initial.length !== 5 || s.final.length !== 5) throw new Error(`${spec.name}: expected 9 calibration and 2 x 5 validation dots`);
  return s;
});

let clicksPerDot = Number(args['clicks-per-dot']);
if (!(clicksPerDot >= 1) || !Number.isInteger(clicksPerDot)) throw new Error('--clicks-per-dot must be a positive integer');
const maxPerDot = Math.floor(WG_MAX_CLICKS / 9);
if (clicksPerDot > maxPerDot) {
  console.warn(`--clicks-per-dot ${clicksPerDot}: WebGazer keeps only its last ${WG_MAX_CLICKS} clicks; using ${maxPerDot}`);
  clicksPerDot = maxPerDot;
}

await build();
const server = await startServer();
const browser = await launchBrowser();
const results = [];
try {
  for (const s of sessions) {
    console.log(`session ${s.spec.name}: ${s.truth.length} frames, head offset ${JSON.stringify(s.spec.offset)}`);
    if (s.spec.seenInTraining) console.warn(`  NOTE: ${s.spec.subject} is one of ${card.name}'s training subjects: our figures are flattered`);
    const ours = await runOurs(browser.context, server.url, s);
    console.log(`  WebEyeTrack done in ${(ours.ms / 1000).toFixed(0)} s`);
    const clickFrames = s.calib.flatMap((w) => Array.from({ length: Math.min(clicksPerDot, w.frames.length) }, (_, j) => ({
      frame: w.frames[Math.floor(((j + 0.5) * w.frames.length) / Math.min(clicksPerDot, w.frames.length))], target: w.target,
    })));
    const wg = await runWebGazer(browser.context, server.url, s, clickFrames);
    console.log(`  WebGazer done in ${(wg.ms / 1000).toFixed(0)} s (${wg.clicksRecorded}/${wg.clicksAsked} clicks recorded)`);
    const repeats = (a) => a.filter((o, k) => k > 0 && o.sum === a[k - 1].sum).length;
    const frameCheck = {
      frames: s.truth.length,
      identical: ours.samples.filter((o, k) => o.sum === wg.samples[k].sum).length,
      repeatedOurs: repeats(ours.samples), repeatedWebGazer: repeats(wg.samples),
    };
    console.log(`  frame checksums identical in both pages: ${frameCheck.identical}/${frameCheck.frames}; a frame equal to the previous one: ours ${frameCheck.repeatedOurs}, WebGazer ${frameCheck.repeatedWebGazer}`);
    results.push({ s, ours, wg, frameCheck });
  }
} finally {
  await browser.close();
  await server.stop();
}

// ---- figures ----
const withTruth = (s, wins) => wins.map((w) => ({ ...w, truth: s.truth }));
const trackers = { ours: 'WebEyeTrack', wg: 'WebGazer' };
function figures(parts) {
  // parts: [{s, ours, wg}]; windows of all parts pooled (each dot weighs the same)
  const f = {};
  for (const key of Object.keys(trackers)) {
    const wins = (kind) => parts.flatMap(({ s, ...r }) => withTruth(s, s[kind]).map((w) => ({ ...w, samples: r[key].samples })));
    const rep = (kind) => score(wins(kind), (w) => w.samples);
    const initial = rep('initial');
    const final = rep('final');
    f[key] = {
      initial, final,
      driftCm: final.overall.accuracy.cm / initial.overall.accuracy.cm,
      driftDeg: final.overall.accuracy.deg / initial.overall.accuracy.deg,
    };
  }
  // the accuracy of always answering the screen centre: the floor any tracker must beat
  const centre = (kind) => {
    const d = parts.flatMap(({ s }) => s[kind].map((w) => Math.hypot(w.target[0] * SCREEN.widthCm, w.target[1] * SCREEN.heightCm)));
    return d.reduce((a, b) => a + b, 0) / d.length;
  };
  f.centreBaselineCm = { initial: centre('initial'), final: centre('final') };
  f.finalRatioCm = f.ours.final.overall.accuracy.cm / f.wg.final.overall.accuracy.cm;
  f.finalRatioDeg = f.ours.final.overall.accuracy.deg / f.wg.final.overall.accuracy.deg;
  return f;
}
const num = (v, d = 2) => (v === null || v === undefined || !Number.isFinite(v) ? '-' : v.toFixed(d));
function table(title, f) {
  const lines = [title,
    '  tracker       initial: acc cm  deg   prec cm  loss %  |  final: acc cm  deg   prec cm  loss %  |  drift final/initial cm (deg)'];
  for (const [key, label] of Object.entries(trackers)) {
    const { initial: i, final: o } = f[key];
    lines.push(`  ${label.padEnd(12)}  ${num(i.overall.accuracy.cm).padStart(15)} ${num(i.overall.accuracy.deg).padStart(5)} ${num(i.overall.precision.cm).padStart(8)} ${num(i.overall.dataLossPct, 1).padStart(7)}  | ${num(o.overall.accuracy.cm).padStart(13)} ${num(o.overall.accuracy.deg).padStart(5)} ${num(o.overall.precision.cm).padStart(8)} ${num(o.overall.dataLossPct, 1).padStart(7)}  |  ${num(f[key].driftCm)} (${num(f[key].driftDeg)})`);
  }
  lines.push(`  ${'centre only'.padEnd(12)}  ${num(f.centreBaselineCm.initial).padStart(15)}${' '.repeat(25)}| ${num(f.centreBaselineCm.final).padStart(13)}   (always answering the screen centre)`);
  lines.push(`  WebEyeTrack final / WebGazer final accuracy: ${num(f.finalRatioCm)} (cm), ${num(f.finalRatioDeg)} (deg)`);
  return lines.join('\n');
}

const perSession = results.map((r) => ({ r, f: figures([r]) }));
const overall = figures(results);
const aim = (ok) => (ok ? 'PASS' : 'FAIL');
const aims = {
  driftCm: { value: overall.ours.driftCm, limit: 1.2, pass: overall.ours.driftCm <= 1.2 },
  driftDeg: { value: overall.ours.driftDeg, limit: 1.2, pass: overall.ours.driftDeg <= 1.2 },
  vsWebGazerCm: { value: overall.finalRatioCm, limit: 0.6, pass: overall.finalRatioCm <= 0.6 },
  vsWebGazerDeg: { value: overall.finalRatioDeg, limit: 0.6, pass: overall.finalRatioDeg <= 0.6 },
};
const report = {
  model: card.name, modelDir: path.relative(REPO_ROOT, modelDir), testFixture: Boolean(card.test_fixture), webgazer: wgVersion,
  screen: SCREEN, clicksPerDot, aims,
  overall: { ours: overall.ours, webgazer: overall.wg, finalRatioCm: overall.finalRatioCm, finalRatioDeg: overall.finalRatioDeg, centreBaselineCm: overall.centreBaselineCm },
  sessions: perSession.map(({ r, f }) => ({
    name: r.s.spec.name, dir: path.relative(REPO_ROOT, r.s.dir), subject: r.s.spec.subject, subjectInModelTraining: r.s.spec.seenInTraining, seed: r.s.spec.seed, headOffset: r.s.spec.offset,
    script: r.s.spec.script, frames: r.s.truth.length,
    windows: { calibration: r.s.calib.map(({ target, fromMs, toMs }) => ({ target, fromMs, toMs })), initial: r.s.initial.map(({ target, fromMs, toMs }) => ({ target, fromMs, toMs })), final: r.s.final.map(({ target, fromMs, toMs }) => ({ target, fromMs, toMs })) },
    ours: { ms: r.ours.ms, ...f.ours, frameSamples: r.ours.samples },
    webgazer: { ms: r.wg.ms, clicksAsked: r.wg.clicksAsked, clicksRecorded: r.wg.clicksRecorded, clicksHeld: r.wg.clicksHeld, regression: r.wg.regression, params: r.wg.params, otherRafCallbacks: r.wg.otherRafCallbacks, dialogs: r.wg.dialogs, ...f.wg, frameSamples: r.wg.samples },
    finalRatioCm: f.finalRatioCm, finalRatioDeg: f.finalRatioDeg, centreBaselineCm: f.centreBaselineCm, frameCheck: r.frameCheck,
  })),
  blocked: browser.blocked,
};
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify(report, null, 2));
console.log('');
console.log(`model ${card.name}${card.test_fixture ? ' (TEST FIXTURE)' : ''}; WebGazer ${wgVersion} (ridge, Kalman on, ${clicksPerDot} clicks per calibration dot); screen 34 x 19 cm = ${VIEW.width} x ${VIEW.height} px; deg from the true eye-to-target distance`);
for (const { r, f } of perSession) {
  const seen = r.s.spec.seenInTraining ? ', SUBJECT IN THE MODEL\'S TRAINING SET' : '';
  console.log(table(`session ${r.s.spec.name} (seed ${r.s.spec.seed}, head offset ${JSON.stringify(r.s.spec.offset)}, ${r.s.truth.length} frames, WebGazer clicks ${r.wg.clicksRecorded}/${r.wg.clicksAsked}${seen})`, f));
}
console.log(table(`OVERALL: ${results.length} session(s), ${results.length * 5} initial + ${results.length * 5} final dots pooled`, overall));
console.log('AIMS (pooled over all sessions):');
console.log(`  1. our final-dot error <= 1.2 x our initial-dot error:   cm ${num(aims.driftCm.value)}  ${aim(aims.driftCm.pass)}   deg ${num(aims.driftDeg.value)}  ${aim(aims.driftDeg.pass)}`);
console.log(`  2. our final-dot error <= 0.6 x WebGazer's final error:  cm ${num(aims.vsWebGazerCm.value)}  ${aim(aims.vsWebGazerCm.pass)}   deg ${num(aims.vsWebGazerDeg.value)}  ${aim(aims.vsWebGazerDeg.pass)}`);
const dialogs = [...new Set(results.flatMap((r) => r.wg.dialogs))];
if (dialogs.length) console.log(`WebGazer dialogs (dismissed): ${dialogs.join(' | ')}`);

console.log(`requests outside 127.0.0.1: ${browser.blocked.length}; report ${path.relative(REPO_ROOT, args.out)}`);
const badFrames = results.filter((r) => r.frameCheck.identical !== r.frameCheck.frames);
if (badFrames.length) {
  console.error(`FAIL: the two trackers were not given identical frames in ${badFrames.map((r) => r.s.spec.name).join(', ')} (see frameCheck)`);
  process.exitCode = 1;
}
if (browser.blocked.length) {
  console.error(`FAIL: ${browser.blocked.length} request(s) left 127.0.0.1 (blocked):\n  ${browser.blocked.join('\n  ')}`);
  process.exitCode = 1;
}
