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

import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { REPO_ROOT, launchBrowser, startServer } from '../web/test/browser/harness.js';
import { dotWindows, readSession, renderSession, scoreWindows, trackBrowser, trackPython } from '../web/test/browser/session_compare.js';

const { values: args } = parseArgs({
  options: {
    session: { type: 'string' },
    model: { type: 'string' },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'tracker_compare_session.json') },
  },
});
const trained = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const modelDir = path.resolve(args.model ?? (existsSync(path.join(trained, 'model_card.json')) ? trained : path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model')));
const card = JSON.parse(readFileSync(path.join(modelDir, 'model_card.json'), 'utf8'));
if (card.test_fixture) console.warn(`NOTE: ${card.name}: errors are not gaze accuracy, only a Python/JS comparison`);

// astronaut-v107: a face the training set (v000-v059 of each identity) never saw
const script = { seed: 3, subject: 'astronaut-v107', fps: 15, width: 640, height: 480, hfov_deg: 60, screen: { width_cm: 34, height_cm: 19, camera_offset_cm: 1 },
  phases: [{ type: 'calibration', grid: 3, dot_ms: 1500, margin: 0.1 }, { type: 'validation', points: 5, dot_ms: 1500, margin: 0.1 }] };
// rendered once, kept for reruns
const session = readSession(args.session ? path.resolve(args.session) : renderSession(script, path.join(REPO_ROOT, 'build', 'bench', 'compare_session')));
const truth = session.truth;
const sessionDir = session.dir;
const calib = dotWindows(truth, 'calibration');
const valid = dotWindows(truth, 'validation');
if (!calib.length || !valid.length) throw new Error(`${sessionDir}: the session needs calibration and validation dots`);

const py = trackPython(session, calib, modelDir);
const pred = py.samples;
const pyMs = py.ms;

await build();
const server = await startServer();
const browser = await launchBrowser();
let js, jsMs;
try {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  ({ samples: js, ms: jsMs } = await trackBrowser(page, session, calib, modelDir));
} finally {
  await browser.close();
  await server.stop();
}

const score = (samples) => scoreWindows(samples, valid, session.script);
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
