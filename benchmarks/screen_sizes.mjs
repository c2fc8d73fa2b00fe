// Does the tracker hold on screens other than the one BlazeGaze was trained for? Synthetic sessions
// of never-seen faces (9 calibration + 5 validation dots, head at rest 60 cm away) on laptop and
// monitor screens, tracked by `webeyetrack track` (the same pipeline as the browser: see
// web/test/browser/session_accuracy.test.js). Two columns per session:
//   screen-aware: the tracker is told the real screen; the model's answer (normalised on the card's
//                 output_screen) is re-expressed on it (webeyetrack/geometry/screen.py screen_transform)
//   naive:        the tracker is told the model's own screen, i.e. the model's normalised answer is
//                 used as if it were on the participant's screen (what the tracker did before)
// and the error of always answering the screen centre. Errors in cm on the real screen.
//
//   node benchmarks/screen_sizes.mjs [--subjects a,b] [--model DIR] [--no-naive] [--out build/bench/screen_sizes.json]
//
// --no-naive skips the naive column (half the tracking time), e.g. to compare two models.
//
// Sessions are rendered once into build/bench/screens/ (about 40 s each; tracking about 20 s each).

import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { outputScreen } from '../web/src/tracker/gaze_model.js';
import { REPO_ROOT } from '../web/test/browser/harness.js';
import { TRAINED_MODEL_DIR, centreBaselineCm, dotWindows, readSession, renderSession, scoreWindows, trackPython } from '../web/test/browser/session_compare.js';

const { values: args } = parseArgs({
  options: {
    subjects: { type: 'string', default: 'grace_hopper-v093,astronaut-v107' },
    model: { type: 'string', default: TRAINED_MODEL_DIR },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'screen_sizes.json') },
    'no-naive': { type: 'boolean', default: false },
  },
});

// [label, width cm, height cm, camera above the top edge cm]
const SCREENS = [
  ['13.3" laptop 16:10', 28.6, 17.9, 0.7],
  ['15.6" laptop (training screen)', 34, 19, 1],
  ['21.5" monitor', 47.6, 26.8, 2],
  ['24" monitor', 53.1, 29.9, 2],
  ['27" monitor', 59.8, 33.6, 2.5],
];
const card = JSON.parse(readFileSync(path.join(args.model, 'model_card.json'), 'utf8'));
const modelScreen = outputScreen(card);
const rows = [];
for (const subject of args.subjects.split(',')) {
  for (const [label, w, h, off] of SCREENS) {
    const script = { seed: 11, subject, fps: 15, width: 640, height: 480, hfov_deg: 60,
      screen: { width_cm: w, height_cm: h, camera_offset_cm: off }, head: { x_cm: 0, y_cm: 4, distance_cm: 60 },
      phases: [{ type: 'calibration', grid: 3, dot_ms: 1500, margin: 0.1 }, { type: 'validation', points: 5, dot_ms: 1500, margin: 0.1 }] };
    const dir = path.join(REPO_ROOT, 'build', 'bench', 'screens', `${subject}-${w}x${h}`);
    mkdirSync(path.dirname(dir), { recursive: true });
    const session = readSession(renderSession(script, dir));
    const calib = dotWindows(session.truth, 'calibration');
    const valid = dotWindows(session.truth, 'validation');
    const aware = scoreWindows(trackPython(session, calib, args.model).samples, valid, session.script).overall;
    const naive = args['no-naive'] ? null
      : scoreWindows(trackPython(session, calib, args.model, { screen: modelScreen }).samples, valid, session.script).overall;
    const row = { subject, screen: label, width_cm: w, height_cm: h, camera_offset_cm: off,
      aware_cm: aware.accuracy.cm, aware_deg: aware.accuracy.deg, naive_cm: naive ? naive.accuracy.cm : null, centre_cm: centreBaselineCm(valid, session.script) };
    rows.push(row);
    console.log(`${subject.padEnd(18)} ${label.padEnd(32)} screen-aware ${row.aware_cm.toFixed(2)} cm (${row.aware_deg.toFixed(2)} deg)  naive ${naive ? `${row.naive_cm.toFixed(2)} cm` : 'n/a'}  centre ${row.centre_cm.toFixed(2)} cm`);
  }
}
const mean = (k) => rows.reduce((a, r) => a + r[k], 0) / rows.length;
console.log(`mean over ${rows.length} sessions: screen-aware ${mean('aware_cm').toFixed(2)} cm, naive ${args['no-naive'] ? 'n/a' : `${mean('naive_cm').toFixed(2)} cm`}, centre ${mean('centre_cm').toFixed(2)} cm`);
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify({ model: card.exported_at, rows }, null, 2));
