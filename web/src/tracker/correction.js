// Output correction: the last step of personalisation. Twin of webeyetrack/tracker/correction.py
// (the maths and the reasons are documented there). After the head's SGD steps, per axis:
//   corrected = p + gain * (p - meanP) + offset
//   offset = sum(t - p) / (N (1 + offsetRidge)),  gain = sum((t - p)(p - meanP)) / (sum((p - meanP)^2) + gainRidge N)
// fitted on the adapted head's answers to the calibration samples, in the model's output space.

/** @typedef {{meanP: [number, number], gain: [number, number], offset: [number, number]}} OutputCorrection */

/**
 * The card's adaptation.output_correction, checked; null when the card has none.
 * @param {any} card @returns {{gainRidge: number, offsetRidge: number} | null}
 */
export function cardCorrectionOptions(card) {
  const oc = card?.adaptation?.output_correction;
  if (oc === undefined || oc === null) return null;
  const g = Number(oc.gain_ridge), o = Number(oc.offset_ridge);
  if (!Number.isFinite(g) || !Number.isFinite(o) || g < 0 || o < 0) {
    throw new Error(`model card: adaptation.output_correction needs gain_ridge and offset_ridge >= 0, got ${JSON.stringify(oc)}`);
  }
  return { gainRidge: g, offsetRidge: o };
}

/**
 * @param {ArrayLike<number>[]} pred  N answers [x, y]
 * @param {ArrayLike<number>[]} target  N targets [x, y]
 * @param {{gainRidge: number, offsetRidge: number}} o
 * @returns {OutputCorrection}
 */
export function fitOutputCorrection(pred, target, { gainRidge, offsetRidge }) {
  const n = pred.length;
  if (!n || n !== target.length) throw new Error(`fitOutputCorrection: need matching non-empty arrays, got ${n} and ${target.length}`);
  /** @type {OutputCorrection} */
  const c = { meanP: [0, 0], gain: [0, 0], offset: [0, 0] };
  for (let a = 0; a < 2; a++) {
    let mean = 0;
    for (let i = 0; i < n; i++) mean += pred[i][a];
    mean /= n;
    let sr = 0, srd = 0, sdd = 0;
    for (let i = 0; i < n; i++) {
      const r = target[i][a] - pred[i][a], d = pred[i][a] - mean;
      sr += r; srd += r * d; sdd += d * d;
    }
    const den = sdd + gainRidge * n;
    c.meanP[a] = mean;
    c.offset[a] = sr / (n * (1 + offsetRidge));
    c.gain[a] = den > 0 ? srd / den : 0;
  }
  return c;
}

/** @param {OutputCorrection} c @param {[number, number]} p @returns {[number, number]} */
export function applyOutputCorrection(c, p) {
  return [p[0] + c.gain[0] * (p[0] - c.meanP[0]) + c.offset[0], p[1] + c.gain[1] * (p[1] - c.meanP[1]) + c.offset[1]];
}

/** A stored correction (IndexedDB, worker messages), checked; null for null/undefined. @returns {OutputCorrection | null} */
export function checkCorrection(c) {
  if (c === undefined || c === null) return null;
  const ok = (v) => Array.isArray(v) && v.length === 2 && v.every(Number.isFinite);
  if (!ok(c.meanP) || !ok(c.gain) || !ok(c.offset)) throw new Error(`bad output correction ${JSON.stringify(c)}`);
  return { meanP: [...c.meanP], gain: [...c.gain], offset: [...c.offset] };
}
