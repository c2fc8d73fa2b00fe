// Validation metrics: accuracy and precision per target and overall, in cm, degrees and px, plus
// data loss. Twin of webeyetrack/tracker/metrics.py.
//
// For one target with valid ('ok') samples s_1..s_n (normalised; converted with the Screen):
//   accuracy  = mean_i |s_i - target|                          (mean offset)
//   precision = sqrt(mean_i |s_i - s_{i-1}|^2), i = 2..n       (RMS sample to sample)
// in cm (on the screen), px, and degrees: each offset / step e_i (cm) is turned into visual angle
// atan2(e_i, D_i) with D_i the sample's estimated face distance (cm) before averaging.
// dataLossPct = 100 * (samples not 'ok') / (all samples). Overall accuracy and precision are means
// over the targets that have valid samples (each target weighs the same); overall data loss is over
// all samples.

/**
 * @typedef {Object} ErrorFigures
 * @property {number | null} cm
 * @property {number | null} deg
 * @property {number | null} px
 *
 * @typedef {Object} PointReport
 * @property {[number, number]} target  normalised
 * @property {number} samples  all samples in the window
 * @property {number} valid  samples with state 'ok'
 * @property {number} dataLossPct
 * @property {ErrorFigures} accuracy
 * @property {ErrorFigures} precision  null with fewer than 2 valid samples
 *
 * @typedef {Object} ValidationReport
 * @property {PointReport[]} points
 * @property {{accuracy: ErrorFigures, precision: ErrorFigures, dataLossPct: number, samples: number, valid: number}} overall
 */

const rad2deg = 180 / Math.PI;
const mean = (a) => (a.length ? a.reduce((s, v) => s + v, 0) / a.length : null);

/**
 * @param {{target: [number, number], samples: {state: string, x: number | null, y: number | null, faceDistanceCm?: number | null}[]}[]} points
 * @param {{widthCm: number, heightCm: number, widthPx: number, heightPx: number}} screen
 * @param {{defaultDistanceCm?: number}} [opts]  distance for samples without one (default 60 cm)
 * @returns {ValidationReport}
 */
export function validationMetrics(points, screen, { defaultDistanceCm = 60 } = {}) {
  if (!Array.isArray(points) || points.length === 0) throw new RangeError('validationMetrics: no points');
  const cmOf = (dx, dy) => Math.hypot(dx * screen.widthCm, dy * screen.heightCm);
  const pxOf = (dx, dy) => Math.hypot(dx * screen.widthPx, dy * screen.heightPx);
  /** @type {PointReport[]} */
  const reports = [];
  let all = 0, allValid = 0;
  for (const { target, samples } of points) {
    const ok = samples.filter((s) => s.state === 'ok' && Number.isFinite(s.x) && Number.isFinite(s.y));
    const dist = (s) => (s.faceDistanceCm && s.faceDistanceCm > 0 ? s.faceDistanceCm : defaultDistanceCm);
    const off = ok.map((s) => [s.x - target[0], s.y - target[1], dist(s)]);
    const steps = [];
    for (let i = 1; i < ok.length; i++) steps.push([ok[i].x - ok[i - 1].x, ok[i].y - ok[i - 1].y, dist(ok[i])]);
    const rms = (a) => (a.length ? Math.sqrt(mean(a.map((v) => v * v))) : null);
    reports.push({
      target: [target[0], target[1]],
      samples: samples.length,
      valid: ok.length,
      dataLossPct: samples.length ? (100 * (samples.length - ok.length)) / samples.length : 100,
      accuracy: {
        cm: mean(off.map(([dx, dy]) => cmOf(dx, dy))),
        deg: mean(off.map(([dx, dy, d]) => Math.atan2(cmOf(dx, dy), d) * rad2deg)),
        px: mean(off.map(([dx, dy]) => pxOf(dx, dy))),
      },
      precision: {
        cm: rms(steps.map(([dx, dy]) => cmOf(dx, dy))),
        deg: rms(steps.map(([dx, dy, d]) => Math.atan2(cmOf(dx, dy), d) * rad2deg)),
        px: rms(steps.map(([dx, dy]) => pxOf(dx, dy))),
      },
    });
    all += samples.length;
    allValid += ok.length;
  }
  const over = (key, unit) => mean(reports.map((r) => r[key][unit]).filter((v) => v !== null));
  return {
    points: reports,
    overall: {
      accuracy: { cm: over('accuracy', 'cm'), deg: over('accuracy', 'deg'), px: over('accuracy', 'px') },
      precision: { cm: over('precision', 'cm'), deg: over('precision', 'deg'), px: over('precision', 'px') },
      dataLossPct: all ? (100 * (all - allValid)) / all : 100,
      samples: all,
      valid: allValid,
    },
  };
}

/**
 * Calibration / validation target grids, normalised, row by row from the top-left.
 * 9 = 3x3 grid; 5 = the four corners of that grid plus the centre.
 * @param {5 | 9} n @param {number} [margin=0.1]  distance of the outer dots from the screen edge, normalised
 * @returns {[number, number][]}
 */
export function targetGrid(n, margin = 0.1) {
  const a = 0.5 - margin;
  if (n === 9) {
    const out = [];
    for (const y of [-a, 0, a]) for (const x of [-a, 0, a]) out.push([x, y]);
    return out;
  }
  if (n === 5) return [[-a, -a], [a, -a], [0, 0], [-a, a], [a, a]];
  throw new RangeError(`points must be 5 or 9, got ${n}`);
}
