// Output correction: the last step of personalisation. Twin of webeyetrack/tracker/correction.py
// (the maths and the reasons are documented there). After the head's SGD steps, per axis:
//   corrected = p + gain * (p - meanP) + offset
//   offset = sum_j n_j (t_j - p_j) / (N (1 + offsetRidge))
//   gain = sum_j n_j (t_j - p_j)(p_j - meanP) / (sum_j n_j (p_j - meanP)^2 + gainRidge N)
// over calibration dots j (samples grouped by identical target, p_j their mean answer), fitted on
// the adapted head's answers to the calibration samples, in the model's output space.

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
  // dots: samples with the exact same target
  /** @type {Map<string, {n: number, p: [number, number], t: [number, number]}>} */
  const dots = new Map();
  for (let i = 0; i < n; i++) {
    const key = `${target[i][0]},${target[i][1]}`;
    const g = dots.get(key) ?? { n: 0, p: [0, 0], t: [Number(target[i][0]), Number(target[i][1])] };
    g.n += 1;
    g.p[0] += pred[i][0];
    g.p[1] += pred[i][1];
    dots.set(key, g);
  }
  /** @type {OutputCorrection} */
  const c = { meanP: [0, 0], gain: [0, 0], offset: [0, 0] };
  for (let a = 0; a < 2; a++) {
    let mean = 0;
    for (let i = 0; i < n; i++) mean += pred[i][a];
    mean /= n;
    let sr = 0, srd = 0, sdd = 0;
    for (const g of dots.values()) {
      const pj = g.p[a] / g.n, r = g.t[a] - pj, d = pj - mean;
      sr += g.n * r; srd += g.n * r * d; sdd += g.n * d * d;
    }
    const den = sdd + gainRidge * n;
    c.meanP[a] = mean;
    c.offset[a] = sr / (n * (1 + offsetRidge));
    c.gain[a] = den > 1e-15 ? srd / den : 0;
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
