// Same pipeline, same answers? The tracker in headless Chromium and `webeyetrack track` in Python
// on the same synthetic session (training/synth: WebM + truth.csv), calibrated on the same dots and
// scored on the same validation dots.
//
//   node benchmarks/tracker_compare_session.mjs [--session DIR] [--model DIR] [--out build/bench/compare.json]
//
// Without --session a short one is rendered into build/bench/compare_session/ (once) (3x3 calibration + 5 validation dots, 1.5 s each,
// 15 fps; `webeyetrack synth session`). Calibration windows are the frames of each calibration dot
// after the eyes have landed (truth.csv `saccade == 0`); validation windows likewise. The browser
// steps through the WebM frame by frame (seek, then tracker.processFrame), so no frame is skipped;
// Python runs `webeyetrack track` on the same file. Reported: validation accuracy / precision per
// side (cm, px; degrees from the 60 cm default distance on both sides, PRED.csv has no distance),
// and per-frame differences between the two sides' points on the validation frames.
// With the TEST FIXTURE model (default while models_tfjs/ has no trained model) the errors are
// meaningless as accuracy; the comparison still tests that both sides compute the same thing.

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { validationMetrics } from '../web/src/tracker/metrics.js';
import { Screen } from '../web/src/geometry/screen.js';
import { REPO_ROOT, launchBrowser, startServer, tempDir } from '../web/test/browser/harness.js';

const { values: args } = parseArgs({
  options: {
    session: { type: 'string' },
    model: { type: 'string' },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'tracker_compare_session.json') },
  },
});
const PY = path.join(REPO_ROOT, '.venv', 'bin');
const trained = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const modelDir = path.resolve(args.model ?? (existsSync(path.join(trained, 'model_card.json')) ? trained : path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model')));
const card = JSON.parse(readFileSync(path.join(modelDir, 'model_card.json'), 'utf8'));
if (card.test_fixture) console.warn(`NOTE: ${card.name}: errors are not gaze accuracy, only a Python/JS comparison`);
const tmp = tempDir('webeyetrack-compare-');

let sessionDir = args.session && path.resolve(args.session);
const script = { seed: 3, fps: 15, width: 640, height: 480, hfov_deg: 60, screen: { width_cm: 34, height_cm: 19, camera_offset_cm: 1 },
  phases: [{ type: 'calibration', grid: 3, dot_ms: 1500, margin: 0.1 }, { type: 'validation', points: 5, dot_ms: 1500, margin: 0.1 }] };
if (!sessionDir) {
  // rendered once, kept for reruns
  sessionDir = path.join(REPO_ROOT, 'build', 'bench', 'compare_session');
}
if (!existsSync(path.join(sessionDir, 'truth.csv'))) {
  writeFileSync(path.join(tmp, 'script.yaml'), JSON.stringify(script)); // JSON is YAML
  execFileSync(path.join(PY, 'webeyetrack'), ['synth', 'session', '--script', path.join(tmp, 'script.yaml'), '--out', sessionDir], { stdio: 'inherit' });
}
const video = path.join(sessionDir, 'session.webm');
const rows = readFileSync(path.join(sessionDir, 'truth.csv'), 'utf8').trim().split(/\r?\n/);
const head = rows[0].split(',');
const truth = rows.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [head[i], v])));
const fps = 1000 / (Number(truth[1].t_ms) - Number(truth[0].t_ms));

/** Windows of one phase type: one per dot, over the frames with the eyes on it. */
function windows(phase) {
  const by = new Map();
  for (const r of truth) {
    if (r.phase !== phase || r.saccade !== '0') continue;
    const k = `${r.phase_index}/${r.dot_index}`;
    const t = Number(r.t_ms);
    const w = by.get(k) ?? { target: [Number(r.dot_x), Number(r.dot_y)], fromMs: t, toMs: t };
    w.toMs = t;
    by.set(k, w);
  }
  return [...by.values()];
}
const calib = windows('calibration');
const valid = windows('validation');
if (!calib.length || !valid.length) throw new Error(`${sessionDir}: the session needs calibration and validation dots`);
const focal = (Number(script.width) / 2) / Math.tan((script.hfov_deg * Math.PI) / 360);

// Python
const calibCsv = path.join(tmp, 'calib.csv');
writeFileSync(calibCsv, 't_start_ms,t_end_ms,x,y\n' + calib.map((w) => `${w.fromMs},${w.toMs},${w.target[0]},${w.target[1]}`).join('\n') + '\n');
const predCsv = path.join(tmp, 'pred.csv');
let t0 = Date.now();
execFileSync(path.join(PY, 'webeyetrack'), ['track', video, '--calib', calibCsv, '--out', predCsv, '--model', modelDir, '--screen-cm', '34', '19', '--focal-px', String(focal)], { stdio: 'inherit' });
const pyMs = Date.now() - t0;
const pred = readFileSync(predCsv, 'utf8').trim().split(/\r?\n/).slice(1).map((l) => {
  const [t, x, y, state] = l.trim().split(',');
  return { t: Number(t), x: x === '' ? null : Number(x), y: y === '' ? null : Number(y), state };
});

// Browser
await build();
const server = await startServer();
const browser = await launchBrowser();
let js;
try {
  const page = await browser.context.newPage();
  await page.route('**/__cmp__/**', (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__cmp__\//, ''));
    const file = rel === 'session.webm' ? video : path.join(modelDir, rel.replace(/^model\//, ''));
    if (!existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: file.endsWith('.webm') ? 'video/webm' : undefined });
  });
  await page.goto(`${server.url}/api/health`);
  t0 = Date.now();
  js = await page.evaluate(async ({ n, fps, calib, focal }) => {
    const { WebEyeTrack } = await import('/static/webeyetrack.js');
    const tracker = await WebEyeTrack.create({ modelUrl: '/__cmp__/model/', focalPx: focal,
      screen: { widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080, cameraOffsetCm: 1 }, calibration: { bufferMs: 1e9 }, historyMs: 1e9 });
    const v = document.createElement('video');
    v.muted = true;
    v.src = '/__cmp__/session.webm';
    await new Promise((r, j) => { v.onloadeddata = r; v.onerror = () => j(new Error('video failed to load')); });
    const lastCalib = Math.max(...calib.map((w) => w.toMs));
    const out = [];
    let calibrated = false;
    for (let k = 0; k < n; k++) {
      const t = (k * 1000) / fps;
      await new Promise((r) => { v.onseeked = r; v.currentTime = (k + 0.5) / fps; });
      out.push(await tracker.processFrame(v, t));
      if (!calibrated && t >= lastCalib) {
        for (let i = 0; i < calib.length; i++) await tracker._call('addPoint', { ...calib[i], adapt: false });
        await tracker._call('personalise', { t });
        calibrated = true;
      }
    }
    await tracker.dispose();
    return out.map((s) => ({ t: s.t, x: s.x, y: s.y, state: s.state }));
  }, { n: truth.length, fps, calib, focal });
} finally {
  await browser.close();
  await server.stop();
}
const jsMs = Date.now() - t0;

const screen = new Screen({ widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080 });
const score = (samples) => validationMetrics(valid.map((w) => ({ target: w.target, samples: samples.filter((s) => s.t >= w.fromMs - 1e-6 && s.t <= w.toMs + 1e-6) })), screen);
const pyReport = score(pred);
const jsReport = score(js);
const diffs = [];
let agree = 0, total = 0;
for (const w of valid) {
  for (let i = 0; i < Math.min(js.length, pred.length); i++) {
    if (js[i].t < w.fromMs - 1e-6 || js[i].t > w.toMs + 1e-6) continue;
    total++;
    if (js[i].state === pred[i].state) agree++;
    if (js[i].state === 'ok' && pred[i].state === 'ok') diffs.push(Math.hypot((js[i].x - pred[i].x) * 34, (js[i].y - pred[i].y) * 19));
  }
}
diffs.sort((a, b) => a - b);
const res = {
  session: sessionDir, model: card.name, testFixture: Boolean(card.test_fixture), frames: truth.length,
  calibrationDots: calib.length, validationDots: valid.length,
  python: { ms: pyMs, overall: pyReport.overall }, browser: { ms: jsMs, overall: jsReport.overall },
  accuracyRatio: jsReport.overall.accuracy.cm / pyReport.overall.accuracy.cm,
  perFrameDiffCm: { median: diffs[Math.floor(diffs.length / 2)], p90: diffs[Math.floor(diffs.length * 0.9)], n: diffs.length },
  stateAgreementPct: (100 * agree) / total, blocked: browser.blocked,
  frameSamples: { python: pred, browser: js },
};
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify(res, null, 2));
const f = (r) => `accuracy ${r.overall.accuracy.cm?.toFixed(2)} cm / ${r.overall.accuracy.deg?.toFixed(2)} deg, precision ${r.overall.precision.cm?.toFixed(2)} cm, data loss ${r.overall.dataLossPct.toFixed(1)} %`;
console.log(`${res.frames} frames, ${res.calibrationDots} calibration + ${res.validationDots} validation dots, model ${res.model}`);
console.log(`python : ${f(res.python)}  (${(pyMs / 1000).toFixed(0)} s)`);
console.log(`browser: ${f(res.browser)}  (${(jsMs / 1000).toFixed(0)} s)`);
console.log(`browser / python accuracy: ${res.accuracyRatio.toFixed(3)}; per-frame |browser - python| median ${res.perFrameDiffCm.median?.toFixed(3)} cm, p90 ${res.perFrameDiffCm.p90?.toFixed(3)} cm over ${diffs.length} frames; states agree on ${res.stateAgreementPct.toFixed(1)} %`);
console.log(`requests outside 127.0.0.1: ${browser.blocked.length}; report ${path.relative(REPO_ROOT, args.out)}`);
rmSync(tmp, { recursive: true, force: true });
