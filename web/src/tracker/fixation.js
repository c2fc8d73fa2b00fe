// Online I-VT fixation detection (Salvucci & Goldberg 2000; thresholds as in Olsen 2012, the
// Tobii I-VT filter). Twin of webeyetrack/tracker/fixation.py.
//
// The angular velocity between consecutive valid samples is
//   v = atan2(|p_i - p_{i-1}|_cm, D) / dt   (deg/s)
// with p the on-screen gaze in cm (from the Screen's size) and D the estimated face distance (cm).
// Samples below `velocityThresholdDegS` are fixation samples. A run of them becomes a fixation
// (a 'start' event, with a new id) once it lasts `minDurationMs`; it ends (an 'end' event, same id)
// at the first faster sample, or when no valid sample arrived for more than `maxGapMs` (blinks
// shorter than that are bridged, as in Tobii's gap fill-in).

import { Screen } from '../geometry/screen.js';

/**
 * @typedef {Object} FixationOptions
 * @property {number} [velocityThresholdDegS=30]  I-VT threshold, deg/s (Tobii I-VT default)
 * @property {number} [minDurationMs=60]  shorter runs are not reported (Tobii: discard short fixations)
 * @property {number} [maxGapMs=75]  longer gaps without a valid sample end the fixation (Tobii gap fill-in)
 * @property {number} [defaultDistanceCm=60]  face distance used when a sample has none, cm
 *
 * @typedef {Object} FixationEvent
 * @property {'start' | 'end'} type
 * @property {number} id  1, 2, ... per detector
 * @property {number} t  time of the event (ms): the start time for 'start', the last fixation sample for 'end'
 * @property {number} startMs
 * @property {number} durationMs  so far ('start') or total ('end')
 * @property {number} x  centroid of the fixation samples so far, normalised
 * @property {number} y
 * @property {number} samples  fixation samples so far
 */

/** @type {Required<FixationOptions>} */
export const FIXATION_DEFAULTS = Object.freeze({
  velocityThresholdDegS: 30, minDurationMs: 60, maxGapMs: 75, defaultDistanceCm: 60,
});

/**
 * Angular speed between two normalised gaze points, deg/s.
 * @param {[number, number]} a @param {[number, number]} b  normalised
 * @param {number} dtMs @param {number} distanceCm @param {Screen} screen
 */
export function angularVelocityDegS(a, b, dtMs, distanceCm, screen) {
  const dx = (b[0] - a[0]) * screen.widthCm;
  const dy = (b[1] - a[1]) * screen.heightCm;
  const deg = (Math.atan2(Math.hypot(dx, dy), distanceCm) * 180) / Math.PI;
  return deg / (dtMs / 1000.0);
}

export class FixationDetector {
  /** @param {FixationOptions} [options] @param {Screen} [screen] */
  constructor(options = {}, screen = new Screen()) {
    const o = { ...FIXATION_DEFAULTS };
    for (const [k, v] of Object.entries(options)) if (v !== undefined) o[k] = v;
    for (const [k, v] of Object.entries(o)) {
      if (!(Number.isFinite(v) && v > 0)) throw new RangeError(`FixationDetector: ${k} must be > 0, got ${v}`);
    }
    /** @type {Readonly<Required<FixationOptions>>} */
    this.options = Object.freeze(o);
    this.screen = screen;
    this.nextId = 1;
    this.reset();
  }

  /** Forget the current run (ids keep counting). */
  reset() {
    /** @type {{t: number, x: number, y: number} | null} */
    this.last = null;
    /** @type {{startMs: number, lastMs: number, sx: number, sy: number, n: number, id: number | null} | null} */
    this.run = null;
  }

  /** @returns {number | null} id of the fixation in progress, if one is confirmed */
  get currentId() {
    return this.run?.id ?? null;
  }

  /**
   * Feed one sample; invalid ones (blink, no face, uncalibrated) have x = y = null.
   * @param {number} tMs
   * @param {number | null} x  normalised
   * @param {number | null} y
   * @param {number | null} [distanceCm]
   * @returns {{fixationId: number | null, events: FixationEvent[]}}
   */
  push(tMs, x, y, distanceCm = null) {
    /** @type {FixationEvent[]} */
    const events = [];
    const o = this.options;
    const valid = x !== null && y !== null && Number.isFinite(x) && Number.isFinite(y);
    if (this.last && tMs - this.last.t > o.maxGapMs) {
      this._end(events);
      this.last = null;
    }
    if (!valid) return { fixationId: this.currentId, events };
    const d = distanceCm && distanceCm > 0 ? distanceCm : o.defaultDistanceCm;
    if (this.last === null) {
      this.run = { startMs: tMs, lastMs: tMs, sx: x, sy: y, n: 1, id: null };
    } else {
      const v = angularVelocityDegS([this.last.x, this.last.y], [x, y], tMs - this.last.t, d, this.screen);
      if (v < o.velocityThresholdDegS && this.run) {
        this.run.lastMs = tMs;
        this.run.sx += x;
        this.run.sy += y;
        this.run.n += 1;
      } else {
        this._end(events);
        this.run = { startMs: tMs, lastMs: tMs, sx: x, sy: y, n: 1, id: null };
      }
    }
    this.last = { t: tMs, x, y };
    const r = this.run;
    if (r && r.id === null && r.lastMs - r.startMs >= o.minDurationMs) {
      r.id = this.nextId++;
      events.push(this._event('start', r, r.startMs));
    }
    return { fixationId: this.currentId, events };
  }

  /** End the fixation in progress (e.g. on stop()). @returns {FixationEvent[]} */
  flush() {
    const events = [];
    this._end(events);
    this.last = null;
    return events;
  }

  _end(events) {
    if (this.run && this.run.id !== null) events.push(this._event('end', this.run, this.run.lastMs));
    this.run = null;
  }

  /** @returns {FixationEvent} */
  _event(type, r, t) {
    return {
      type, id: /** @type {number} */ (r.id), t, startMs: r.startMs, durationMs: r.lastMs - r.startMs,
      x: r.sx / r.n, y: r.sy / r.n, samples: r.n,
    };
  }
}
