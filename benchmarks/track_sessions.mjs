// The live benchmark's sessions (benchmarks/lib/live_sessions.mjs) through `webeyetrack track`
// (Python, every frame, offline) for one or more models, side by side: accuracy on the 5 dots
// with the head still right after calibration and on the same 5 dots after the head moved 5-8 cm
// in depth, 3-5 cm sideways and 6-10 deg. It needs no browser, so it can score more sessions than
// a live run in the same time; what it measures is the model and the tracker, not real time.
//
//   node benchmarks/track_sessions.mjs --model models_tfjs/blazegaze --model RUN/tfjs
//        [--sessions 8] [--subjects astronaut-v161,...] [--out build/bench/track_sessions.json]
//
// With 8 subjects the first 8 sessions are 8 faces; head offsets cycle over 4.

import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { REPO_ROOT } from '../web/test/browser/harness.js';
import { scoreWindows, trackPython } from '../web/test/browser/session_compare.js';
import { SCREEN, prepareSession } from './lib/live_sessions.mjs';

process.env.TQDM_DISABLE = '1';

const { values: args } = parseArgs({
  options: {
    model: { type: 'string', multiple: true },
    sessions: { type: 'string', default: '8' },
    subjects: {
      type: 'string',
      default: 'astronaut-v161,grace_hopper-v173,astronaut-v187,grace_hopper-v149,astronaut-v133,grace_hopper-v141,astronaut-v155,grace_hopper-v167',
    },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'track_sessions.json') },
  },
});
const models = (args.model ?? [path.join(REPO_ROOT, 'models_tfjs', 'blazegaze')]).map((m) => path.resolve(m));
const n = Number(args.sessions);
if (!(n >= 1)) throw new Error('--sessions must be a positive number');
const subjects = args.subjects.split(',').map((x) => x.trim()).filter(Boolean);

const acc = (rep) => rep?.overall?.accuracy?.cm ?? null;
const f = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : '-');
const mean = (v) => { const x = v.filter(Number.isFinite); return x.length ? x.reduce((a, b) => a + b, 0) / x.length : null; };

const rows = [];
for (let i = 0; i < n; i++) {
  const s = prepareSession(i, { subjects, stamp: false });
  const row = { name: s.name, models: {} };
  for (const m of models) {
    const py = trackPython(s, s.calib, m, { screen: SCREEN });
    row.models[m] = {
      calibration: acc(scoreWindows(py.samples, s.calib, s.script)),
      still: acc(scoreWindows(py.samples, s.initial, s.script)),
      moved: acc(scoreWindows(py.samples, s.final, s.script)),
      ms: py.ms,
    };
    const r = row.models[m];
    console.log(`  ${path.relative(REPO_ROOT, m)}: calibration ${f(r.calibration)}, still ${f(r.still)}, moved ${f(r.moved)} cm (${f(r.ms / 1000, 0)} s)`);
  }
  rows.push(row);
}

console.log(`\n${n} sessions through webeyetrack track; accuracy (cm) of the dots, mean over sessions`);
console.log(`${'model'.padEnd(40)} calibration  still  moved   per session (still / moved)`);
const pooled = {};
for (const m of models) {
  const get = (k) => rows.map((r) => r.models[m][k]);
  pooled[m] = { calibration: mean(get('calibration')), still: mean(get('still')), moved: mean(get('moved')) };
  const per = rows.map((r) => `${f(r.models[m].still, 1)}/${f(r.models[m].moved, 1)}`).join('  ');
  console.log(`${path.relative(REPO_ROOT, m).padEnd(40)} ${f(pooled[m].calibration).padStart(11)}  ${f(pooled[m].still).padStart(5)}  ${f(pooled[m].moved).padStart(5)}   ${per}`);
}
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify({ args, models, sessions: rows, pooled }, null, 2));
console.log(`report: ${path.relative(REPO_ROOT, args.out)}`);
