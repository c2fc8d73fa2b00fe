// The recent GazeSamples the tracker keeps for validationReport(): bounded by age AND by count, so a
// long session at a high frame rate (or a clock that never advances) cannot grow it without limit.
//
// Stored as a ring of typed arrays (t, x, y, state, distance: 33 bytes a sample), not as the
// GazeSample objects themselves (about 600 bytes each with the head pose): with the default limits
// (10,000 samples, 2 minutes) the ring is allocated once, at construction, so memory is the same in
// the first minute of a session as in its last and nothing per frame is left for the garbage
// collector. A larger maxCount starts at INITIAL_CAPACITY and doubles when full, up to maxCount.
// `between()` rebuilds the fields validationMetrics() reads.

import { GAZE_STATES } from './sample.js';

/**
 * @typedef {Object} HistorySample  what the history keeps of a GazeSample
 * @property {number} t  ms
 * @property {number | null} x  normalised (null unless state 'ok')
 * @property {number | null} y
 * @property {import('./sample.js').GazeState} state
 * @property {number | null} faceDistanceCm
 */

/** Samples the ring holds before it first grows (the default maxCount fits). */
export const INITIAL_CAPACITY = 16384;

export class SampleHistory {
  /**
   * @param {{maxAgeMs: number, maxCount: number}} limits  samples older than maxAgeMs (sample clock)
   *   before the newest are dropped; at most maxCount are kept
   */
  constructor({ maxAgeMs, maxCount }) {
    if (!(maxCount >= 1)) throw new RangeError(`maxCount must be >= 1, got ${maxCount}`);
    this.maxAgeMs = maxAgeMs;
    this.maxCount = Math.floor(maxCount);
    this._alloc(Math.min(this.maxCount, INITIAL_CAPACITY));
    this._start = 0; // ring index of the oldest kept sample
    this._count = 0;
  }

  /** (Re)allocate the ring with `n` slots, keeping the samples in order from slot 0. */
  _alloc(n) {
    const old = this._t ? { t: this._t, x: this._x, y: this._y, d: this._d, s: this._state, cap: this._cap } : null;
    this._cap = n;
    this._t = new Float64Array(n);
    this._x = new Float64Array(n); // NaN = null
    this._y = new Float64Array(n);
    this._d = new Float64Array(n);
    this._state = new Uint8Array(n); // index into GAZE_STATES
    if (!old) return;
    for (let k = 0; k < this._count; k++) {
      const i = (this._start + k) % old.cap;
      this._t[k] = old.t[i]; this._x[k] = old.x[i]; this._y[k] = old.y[i]; this._d[k] = old.d[i]; this._state[k] = old.s[i];
    }
    this._start = 0;
  }

  /** @param {{t: number, x?: number | null, y?: number | null, state?: string, faceDistanceCm?: number | null}} s */
  push(s) {
    if (this._count === this._cap && this._cap < this.maxCount) this._alloc(Math.min(this.maxCount, 2 * this._cap));
    const n = this._cap;
    if (this._count === n) { // full: the oldest goes
      this._start = (this._start + 1) % n;
      this._count--;
    }
    const i = (this._start + this._count) % n;
    this._t[i] = s.t;
    this._x[i] = s.x ?? NaN;
    this._y[i] = s.y ?? NaN;
    this._d[i] = s.faceDistanceCm ?? NaN;
    const k = GAZE_STATES.indexOf(/** @type {any} */ (s.state ?? 'noFace'));
    this._state[i] = k < 0 ? GAZE_STATES.indexOf('noFace') : k;
    this._count++;
    const cutoff = s.t - this.maxAgeMs;
    while (this._count > 1 && this._t[this._start] < cutoff) {
      this._start = (this._start + 1) % n;
      this._count--;
    }
  }

  /** @param {number} k  0 = oldest kept @returns {HistorySample} */
  _at(k) {
    const i = (this._start + k) % this._cap;
    const nul = (v) => (Number.isNaN(v) ? null : v);
    return { t: this._t[i], x: nul(this._x[i]), y: nul(this._y[i]), state: GAZE_STATES[this._state[i]], faceDistanceCm: nul(this._d[i]) };
  }

  /** The kept samples, oldest first. @returns {HistorySample[]} */
  get samples() {
    const out = [];
    for (let k = 0; k < this._count; k++) out.push(this._at(k));
    return out;
  }

  /** Samples with fromMs <= t <= toMs, oldest first. @returns {HistorySample[]} */
  between(fromMs, toMs) {
    const out = [];
    for (let k = 0; k < this._count; k++) {
      const t = this._t[(this._start + k) % this._cap];
      if (t >= fromMs && t <= toMs) out.push(this._at(k));
    }
    return out;
  }

  get length() {
    return this._count;
  }

  clear() {
    this._start = 0;
    this._count = 0;
  }
}
