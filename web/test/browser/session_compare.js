// Run one synthetic session (training/synth: session.webm + truth.csv) through the tracker in
// headless Chromium and through `webeyetrack track` in Python, calibrated on the same dots and
// scored on the same dots. Shared by benchmarks/tracker_compare_session.mjs, benchmarks/
// drift_compare.mjs and web/test/browser/session_accuracy.test.js.
//
// Windows: one per dot of a phase, over the frames with the eyes on the dot (truth.csv
// `saccade == 0`). The browser steps through the WebM frame by frame (seek, then
// tracker.processFrame once requestVideoFrameCallback shows frame k is presented), so no frame is skipped and frame k has t = k * 1000 / fps on both sides;
// after the last calibration frame the calibration points are added and the head is personalised
// once (what `webeyetrack track --calib` does).

import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';

import { validationMetrics } from '../../src/tracker/metrics.js';
import { Screen } from '../../src/geometry/screen.js';
import { REPO_ROOT, tempDir } from './harness.js';

const PY = path.join(REPO_ROOT, '.venv', 'bin');
export const TRAINED_MODEL_DIR = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');

/** Render `script` (an object; JSON is YAML) into `dir` unless it already holds a session. */
export function renderSession(script, dir) {
  // --reuse keeps a session rendered from the same script by the same renderer version
  const tmp = tempDir('webeyetrack-script-');
  const file = path.join(tmp, 'script.yaml');
  writeFileSync(file, JSON.stringify(script));
  execFileSync(path.join(PY, 'webeyetrack'), ['synth', 'session', '--script', file, '--out', dir, '--reuse'], { stdio: ['ignore', 'ignore', 'inherit'] });
  return dir;
}

/** truth.csv rows (strings), the frame rate and the resolved script of a rendered session. */
export function readSession(dir) {
  const rows = readFileSync(path.join(dir, 'truth.csv'), 'utf8').trim().split(/\r?\n/);
  const head = rows[0].split(',');
  const truth = rows.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [head[i], v])));
  const fps = 1000 / (Number(truth[1].t_ms) - Number(truth[0].t_ms));
  const meta = JSON.parse(readFileSync(path.join(dir, 'session.json'), 'utf8'));
  return { dir, video: path.join(dir, 'session.webm'), truth, fps, script: meta.script ?? meta };
}

/**
 * One window per dot of the phases of type `phase` (only phase number `phaseIndex` if given).
 * @returns {{target: [number, number], fromMs: number, toMs: number, phaseIndex: number}[]}
 */
export function dotWindows(truth, phase, phaseIndex = null) {
  const by = new Map();
  for (const r of truth) {
    if (r.phase !== phase || r.saccade !== '0') continue;
    if (phaseIndex !== null && Number(r.phase_index) !== phaseIndex) continue;
    const k = `${r.phase_index}/${r.dot_index}`;
    const t = Number(r.t_ms);
    const w = by.get(k) ?? { target: [Number(r.dot_x), Number(r.dot_y)], fromMs: t, toMs: t, phaseIndex: Number(r.phase_index) };
    w.toMs = t;
    by.set(k, w);
  }
  return [...by.values()];
}

/** The phase numbers of the phases of type `phase`, in order. */
export function phaseIndices(truth, phase) {
  return [...new Set(truth.filter((r) => r.phase === phase).map((r) => Number(r.phase_index)))].sort((a, b) => a - b);
}

/** Camera focal length (px) and screen of a session's script. */
export function sessionCamera(script) {
  const w = Number(script.width ?? 640);
  const focal = script.focal_px ? Number(script.focal_px) : (w / 2) / Math.tan((Number(script.hfov_deg ?? 60) * Math.PI) / 360);
  const sc = script.screen ?? {};
  const screen = { widthCm: Number(sc.width_cm ?? 34), heightCm: Number(sc.height_cm ?? 19), widthPx: 1920, heightPx: 1080, cameraOffsetCm: Number(sc.camera_offset_cm ?? 1) };
  return { focal, screen };
}

/**
 * Page helpers, installed with `page.addInitScript(installPageHelpers)` or
 * `page.evaluate(installPageHelpers)` (the function is serialised, so it must stay self-contained):
 * `__seekFrame(video, k, fps)`: seek a paused <video> to the middle of frame k and resolve once
 *   that frame is the one presented (requestVideoFrameCallback with mediaTime = k / fps): right
 *   after 'seeked' Chromium sometimes still paints the previous frame.
 * `__frameSum(rgba)`: a checksum of a frame's pixels (FNV-1a over the RGB of every 13th pixel), so
 *   a report can show that two trackers were given identical frames.
 */
export function installPageHelpers() {
  window.__seekFrame = async (v, k, fps) => {
    const want = (k + 0.5) / fps;
    const presented = new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`frame ${k}: not presented within 30 s of the seek`)), 30000);
      const onFrame = (_now, md) => {
        if (Math.abs(md.mediaTime - k / fps) < 0.5 / fps) {
          clearTimeout(timer);
          resolve();
        } else v.requestVideoFrameCallback(onFrame);
      };
      v.requestVideoFrameCallback(onFrame);
    });
    await new Promise((r) => { v.onseeked = r; v.currentTime = want; });
    await presented;
    if (Math.abs(v.currentTime - want) > 0.25 / fps) throw new Error(`frame ${k}: seek to ${want} s landed at ${v.currentTime} s`);
  };
  window.__frameSum = (data) => {
    let h = 0x811c9dc5;
    for (let i = 0; i < data.length; i += 4 * 13) {
      for (let c = 0; c < 3; c++) h = Math.imul(h ^ data[i + c], 0x01000193) >>> 0;
    }
    return h;
  };
}

/**
 * `webeyetrack track` on the session: per-frame {t, x, y, state} and the wall time. `opts.screen`
 * ({widthCm, heightCm, cameraOffsetCm}) is the screen the tracker is told (default: the session's).
 */
export function trackPython(session, calib, modelDir, opts = {}) {
  const { focal } = sessionCamera(session.script);
  const screen = opts.screen ?? sessionCamera(session.script).screen;
  const tmp = tempDir('webeyetrack-track-');
  const calibCsv = path.join(tmp, 'calib.csv');
  writeFileSync(calibCsv, 't_start_ms,t_end_ms,x,y\n' + calib.map((w) => `${w.fromMs},${w.toMs},${w.target[0]},${w.target[1]}`).join('\n') + '\n');
  const predCsv = path.join(tmp, 'pred.csv');
  const t0 = Date.now();
  execFileSync(path.join(PY, 'webeyetrack'), ['track', session.video, '--calib', calibCsv, '--out', predCsv, '--model', modelDir,
    '--screen-cm', String(screen.widthCm), String(screen.heightCm), '--camera-offset-cm', String(screen.cameraOffsetCm), '--focal-px', String(focal)], { stdio: ['ignore', 'ignore', 'inherit'] });
  const samples = readFileSync(predCsv, 'utf8').trim().split(/\r?\n/).slice(1).map((l) => {
    const [t, x, y, state] = l.trim().split(',');
    return { t: Number(t), x: x === '' ? null : Number(x), y: y === '' ? null : Number(y), state };
  });
  return { samples, ms: Date.now() - t0 };
}

/**
 * The tracker library in Chromium on the session, frame by frame. `page` must be on the server's
 * origin (any page). The session video and the model are served to it under /__session__/.
 * @returns {Promise<{samples: {t: number, x: number | null, y: number | null, state: string}[], ms: number}>}
 */
export async function trackBrowser(page, session, calib, modelDir) {
  const { focal, screen } = sessionCamera(session.script);
  await page.route('**/__session__/**', (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__session__\//, ''));
    const file = rel === 'session.webm' ? session.video : path.join(modelDir, rel.replace(/^model\//, ''));
    if (!existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: file.endsWith('.webm') ? 'video/webm' : undefined });
  });
  await page.evaluate(installPageHelpers);
  const t0 = Date.now();
  const samples = await page.evaluate(async ({ n, fps, calib, focal, screen }) => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: '/__session__/model/', focalPx: focal, screen, calibration: { bufferMs: 1e9, maxBufferFrames: 1e9 }, historyMs: 1e9, historyMax: 1e9 });
    const v = document.createElement('video');
    v.muted = true;
    // A Blob URL, not the routed URL: a response without Range support is not seekable, and
    // Chromium then silently leaves currentTime at 0 (every "frame" would be the first one).
    const res = await fetch('/__session__/session.webm');
    if (!res.ok) throw new Error(`session video: HTTP ${res.status}`);
    v.src = URL.createObjectURL(await res.blob());
    await new Promise((r, j) => { v.onloadeddata = r; v.onerror = () => j(new Error('video failed to load')); });
    const lastCalib = Math.max(...calib.map((w) => w.toMs));
    const out = [];
    let calibrated = false;
    for (let k = 0; k < n; k++) {
      const t = (k * 1000) / fps;
      await window.__seekFrame(v, k, fps);
      out.push(await tracker.processFrame(v, t));
      if (!calibrated && t >= lastCalib) {
        for (let i = 0; i < calib.length; i++) await tracker.addCalibrationPoint(calib[i].target, { fromMs: calib[i].fromMs, toMs: calib[i].toMs, adapt: false });
        await tracker.personalise(t);
        calibrated = true;
      }
    }
    await tracker.dispose();
    return out.map((s) => ({ t: s.t, x: s.x, y: s.y, state: s.state }));
  }, { n: session.truth.length, fps: session.fps, calib, focal, screen });
  await page.unroute('**/__session__/**');
  return { samples, ms: Date.now() - t0 };
}

/** Validation report (metrics.js) of `samples` on `windows`, on the session's screen. */
export function scoreWindows(samples, windows, script) {
  const { screen } = sessionCamera(script);
  return validationMetrics(windows.map((w) => ({ target: w.target, samples: samples.filter((s) => s.t >= w.fromMs - 1e-6 && s.t <= w.toMs + 1e-6) })), new Screen(screen));
}

/** Accuracy (cm) of always answering the screen centre on `windows`: the floor any tracker must beat. */
export function centreBaselineCm(windows, script) {
  const { screen } = sessionCamera(script);
  const d = windows.map((w) => Math.hypot(w.target[0] * screen.widthCm, w.target[1] * screen.heightCm));
  return d.reduce((a, b) => a + b, 0) / d.length;
}
