// Validation metrics: the one definition of accuracy and precision shared by the tracker's
// validate() and the study server's report (server/quality.py calls the Python twin,
// webeyetrack/tracker/metrics.py). Pinned by tests/golden/metrics_vectors.json in both languages.
//
// For one target t with valid samples s_1..s_n (state 'ok', finite x and y; normalised):
//   accuracy    = mean_i |s_i - t|                         (mean offset of each sample)
//   precision   = sqrt(mean_i |s_i - s_{i-1}|^2), i = 2..n (RMS sample to sample)
//   precisionSd = sqrt(mean_i |s_i - c|^2)                 (SD: RMS distance from the centroid c)
// in cm (on the screen), px, and degrees: the eye is on the normal through the screen centre at
// distance D_i (the sample's faceDistanceCm, else defaultDistanceCm) and the angle between two
// screen points is the angle between their rays from the eye.
// dataLossPct = 100 * (samples not valid) / (all samples). Overall figures are means over the
// targets that have a value (each target weighs the same); overall data loss is over all samples.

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
 * @property {[number, number] | null} centroid  mean of the valid samples, normalised
 * @property {number} dataLossPct
 * @property {ErrorFigures} accuracy
 * @property {ErrorFigures} precision  RMS sample to sample; null with fewer than 2 valid samples
 * @property {ErrorFigures} precisionSd  RMS distance from the centroid; null without valid samples
 *
 * @typedef {Object} ValidationReport
 * @property {PointReport[]} points
 * @property {{accuracy: ErrorFigures, precision: ErrorFigures, precisionSd: ErrorFigures, dataLossPct: number, samples: number, valid: number}} overall
 */

const rad2deg = 180 / Math.PI;
const mean = (a) => (a.length ? a.reduce((s, v) => s + v, 0) / a.length : null);
const rms = (a) => (a.length ? Math.sqrt(mean(a.map((v) => v * v))) : null);

/**
 * Angle (deg) at an eye `dCm` in front of the screen centre between normalised points p and q.
 * @param {[number, number]} p @param {[number, number]} q @param {number} wCm @param {number} hCm @param {number} dCm
 */
export function rayAngleDeg(p, q, wCm, hCm, dCm) {
  const a = [p[0] * wCm, p[1] * hCm, dCm];
  const b = [q[0] * wCm, q[1] * hCm, dCm];
  const cx = a[1] * b[2] - a[2] * b[1], cy = a[2] * b[0] - a[0] * b[2], cz = a[0] * b[1] - a[1] * b[0];
  return Math.atan2(Math.hypot(cx, cy, cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * rad2deg;
}

/**
 * @param {{target: [number, number], samples: {state: string, x: number | null, y: number | null, faceDistanceCm?: number | null}[]}[]} points
 * @param {{widthCm: number, heightCm: number, widthPx: number, heightPx: number}} screen
 * @param {{defaultDistanceCm?: number}} [opts]  distance for samples without one (default 60 cm)
 * @returns {ValidationReport}
 */
export function validationMetrics(points, screen, { defaultDistanceCm = 60 } = {}) {
  if (!Array.isArray(points) || points.length === 0) throw new RangeError('validationMetrics: no points');
  const { widthCm: wCm, heightCm: hCm, widthPx: wPx, heightPx: hPx } = screen;
  /** @param {[[number, number], [number, number], number][]} pairs @param {(a: number[]) => number | null} reduce */
  const figures = (pairs, reduce) => ({
    cm: reduce(pairs.map(([p, q]) => Math.hypot((p[0] - q[0]) * wCm, (p[1] - q[1]) * hCm))),
    deg: reduce(pairs.map(([p, q, d]) => rayAngleDeg(p, q, wCm, hCm, d))),
    px: reduce(pairs.map(([p, q]) => Math.hypot((p[0] - q[0]) * wPx, (p[1] - q[1]) * hPx))),
  });
  /** @type {PointReport[]} */
  const reports = [];
  let all = 0, allValid = 0;
  for (const { target, samples } of points) {
    const t = /** @type {[number, number]} */ ([target[0], target[1]]);
    /** @type {[[number, number], number][]} */
    const ok = samples
      .filter((s) => s.state === 'ok' && Number.isFinite(s.x) && Number.isFinite(s.y))
      .map((s) => [[/** @type {number} */ (s.x), /** @type {number} */ (s.y)],
        s.faceDistanceCm && s.faceDistanceCm > 0 ? s.faceDistanceCm : defaultDistanceCm]);
    const c = ok.length ? /** @type {[number, number]} */ ([mean(ok.map(([p]) => p[0])), mean(ok.map(([p]) => p[1]))]) : null;
    /** @type {[[number, number], [number, number], number][]} */
    const steps = [];
    for (let i = 1; i < ok.length; i++) steps.push([ok[i][0], ok[i - 1][0], ok[i][1]]);
    reports.push({
      target: t,
      samples: samples.length,
      valid: ok.length,
      centroid: c,
      dataLossPct: samples.length ? (100 * (samples.length - ok.length)) / samples.length : 100,
      accuracy: figures(ok.map(([p, d]) => [p, t, d]), mean),
      precision: figures(steps, rms),
      precisionSd: figures(c ? ok.map(([p, d]) => [p, c, d]) : [], rms),
    });
    all += samples.length;
    allValid += ok.length;
  }
  /** @param {'accuracy' | 'precision' | 'precisionSd'} key */
  const over = (key) => Object.fromEntries(['cm', 'deg', 'px'].map((u) => [u, mean(reports.map((r) => r[key][u]).filter((v) => v !== null))]));
  return {
    points: reports,
    overall: {
      accuracy: /** @type {ErrorFigures} */ (over('accuracy')),
      precision: /** @type {ErrorFigures} */ (over('precision')),
      precisionSd: /** @type {ErrorFigures} */ (over('precisionSd')),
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
