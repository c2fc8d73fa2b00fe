// One Euro filter (Casiez, Roussel & Vogel, CHI 2012) for the point of gaze, with a reset after gaps.
// Twin of webeyetrack/tracker/one_euro.py (same maths, same defaults, parity-tested).
//
// Per axis: dx = (x - x_prev) / dt is low-passed at `dCutoffHz`; the signal is low-passed at
// cutoff = minCutoffHz + beta * |dx_hat|, with alpha(fc, dt) = 1 / (1 + 1 / (2 pi fc dt)).
// Slow movement (fixations) -> low cutoff -> less jitter; fast movement (saccades) -> high cutoff
// -> little lag. Units: x in normalised screen units ([-0.5, 0.5]), t in ms, cutoffs in Hz, beta in
// Hz per (normalised unit per second).

/**
 * @typedef {Object} OneEuroOptions
 * @property {number} [minCutoffHz=1.0]  cutoff while the gaze is still (lower = smoother, more lag)
 * @property {number} [beta=3.0]  cutoff increase per normalised-unit/s of speed (higher = less lag in saccades)
 * @property {number} [dCutoffHz=1.0]  cutoff of the speed estimate
 * @property {number} [resetAfterMs=250]  a gap longer than this (no valid sample) restarts the filter
 */

/** @type {Required<OneEuroOptions>} */
export const ONE_EURO_DEFAULTS = Object.freeze({ minCutoffHz: 1.0, beta: 3.0, dCutoffHz: 1.0, resetAfterMs: 250 });

/**
 * Smoothing factor of a first-order low-pass at cutoff `fcHz` for a step of `dtS` seconds.
 * @param {number} fcHz @param {number} dtS @returns {number} in (0, 1]
 */
export function smoothingAlpha(fcHz, dtS) {
  const tau = 1.0 / (2.0 * Math.PI * fcHz);
  return 1.0 / (1.0 + tau / dtS);
}

/** One Euro filter on a vector of fixed length (2 for a point of gaze). */
export class OneEuroFilter {
  /** @param {OneEuroOptions} [options] */
  constructor(options = {}) {
    const o = { ...ONE_EURO_DEFAULTS };
    for (const [k, v] of Object.entries(options)) if (v !== undefined) o[k] = v;
    for (const k of ['minCutoffHz', 'dCutoffHz', 'resetAfterMs']) {
      if (!(Number.isFinite(o[k]) && o[k] > 0)) throw new RangeError(`OneEuroFilter: ${k} must be > 0, got ${o[k]}`);
    }
    if (!(Number.isFinite(o.beta) && o.beta >= 0)) throw new RangeError(`OneEuroFilter: beta must be >= 0, got ${o.beta}`);
    /** @type {Readonly<Required<OneEuroOptions>>} */
    this.options = Object.freeze(o);
    this.reset();
  }

  /** Forget the history: the next sample passes through unchanged. */
  reset() {
    /** @type {number | null} */
    this.lastT = null;
    /** @type {number[] | null} */
    this.xHat = null;
    /** @type {number[] | null} */
    this.dxHat = null;
  }

  /**
   * Filter one sample.
   * @param {number} tMs  sample time, ms (strictly increasing; an equal or earlier time restarts the filter)
   * @param {ArrayLike<number>} x  the raw value
   * @returns {number[]}  the filtered value
   */
  filter(tMs, x) {
    const v = Array.from(x);
    const o = this.options;
    if (this.lastT === null || this.xHat === null || tMs - this.lastT > o.resetAfterMs || tMs <= this.lastT
        || this.xHat.length !== v.length) {
      this.lastT = tMs;
      this.xHat = v.slice();
      this.dxHat = v.map(() => 0);
      return v.slice();
    }
    const dt = (tMs - this.lastT) / 1000.0;
    const aD = smoothingAlpha(o.dCutoffHz, dt);
    const out = new Array(v.length);
    for (let i = 0; i < v.length; i++) {
      const dx = (v[i] - this.xHat[i]) / dt;
      const dxHat = aD * dx + (1 - aD) * this.dxHat[i];
      const fc = o.minCutoffHz + o.beta * Math.abs(dxHat);
      const a = smoothingAlpha(fc, dt);
      out[i] = a * v[i] + (1 - a) * this.xHat[i];
      this.dxHat[i] = dxHat;
    }
    this.xHat = out.slice();
    this.lastT = tMs;
    return out;
  }
}
