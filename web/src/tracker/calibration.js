// Calibration sample collection. Twin of webeyetrack/tracker/calibration.py.
//
// The tracker offers every processed frame (its time, eye state, head pose and the model inputs the
// gaze head needs: embedding + pose vector) to a FrameBuffer. A calibration point is a target plus
// a time window [fromMs, toMs]; its samples are the buffered frames in the window that are
//   * measured ('ok' geometry) with the eyes open, and
//   * still: head speed below `maxHeadSpeedCmS` (face origin, cm/s) and `maxHeadRotDegS`
//     (largest change of yaw/pitch/roll, deg/s) relative to the previous frame.
//   * on the fixation: the binocular iris offset (eye frame, per eye width; FrameFeatures
//     .eyeFeatures) within `maxIrisDeviation` of the window's median, which drops frames in which
//     the eyes had not yet landed on the dot or glanced away.
// At most `maxSamplesPerPoint` are kept, evenly spread over the window.
// Clickstream calibration: a click at a target adds the frames of the `clickWindowMs` before it
// as one point; click points expire after `clickTtlMs` and only the newest `clickCap` are kept.

/**
 * @typedef {Object} CalibrationOptions
 * @property {number} [bufferMs=10000]  how much frame history is kept, ms...
 * @property {number} [maxBufferFrames=3000]  ...and at most this many frames (100 s at 30 fps), whatever the clock does
 * @property {number} [maxHeadSpeedCmS=6]  stillness: face-origin speed limit, cm/s
 * @property {number} [maxHeadRotDegS=25]  stillness: head rotation speed limit, deg/s
 * @property {number} [maxSamplesPerPoint=10]
 * @property {number} [clickWindowMs=500]  frames this long before a click are its samples
 * @property {number} [clickTtlMs=60000]  click points older than this are dropped
 * @property {number} [clickCap=20]  at most this many click points (the oldest go first)
 * @property {number} [maxPoints=64]  at most this many window points (the oldest go first): a long
 *   session that adds points for drift checks without resetting keeps a bounded set
 * @property {number} [maxIrisDeviation=0.06]  fixation: largest |iris - window median| (eye widths)
 *
 * @typedef {Object} FrameRecord
 * @property {number} t  ms
 * @property {boolean} usable  geometry 'ok' and eyes open
 * @property {[number, number, number] | null} faceOriginCm
 * @property {[number, number, number] | null} anglesDeg  yaw, pitch, roll
 * @property {*} [payload]  model inputs (embedding, pose vector), opaque here
 * @property {[number, number] | null} [iris]  binocular mean iris offset (x, y), per eye width
 * @property {boolean} [still]  set by the buffer
 *
 * @typedef {{target: [number, number], records: FrameRecord[], source: 'window' | 'click', t: number}} CalibrationPoint
 */

/** @type {Required<CalibrationOptions>} */
export const CALIBRATION_DEFAULTS = Object.freeze({
  bufferMs: 10000, maxBufferFrames: 3000, maxHeadSpeedCmS: 6, maxHeadRotDegS: 25, maxSamplesPerPoint: 10,
  clickWindowMs: 500, clickTtlMs: 60000, clickCap: 20, maxIrisDeviation: 0.06, maxPoints: 64,
});

/** Mean of the two eyes' iris offsets of FrameFeatures.eyeFeatures (null when absent). */
export function binocularIris(eyeFeatures) {
  if (!eyeFeatures) return null;
  return [0.5 * (eyeFeatures[0] + eyeFeatures[2]), 0.5 * (eyeFeatures[1] + eyeFeatures[3])];
}

const median = (v) => {
  const s = [...v].sort((a, b) => a - b);
  const n = s.length;
  return n % 2 ? s[(n - 1) / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
};

/**
 * The frames whose iris offset is within `maxDev` (max of |dx|, |dy|) of the median of all of them:
 * the fixation the window is mostly made of. Frames without an iris offset are kept.
 * @param {FrameRecord[]} frames @param {number} maxDev @returns {FrameRecord[]}
 */
export function onFixation(frames, maxDev) {
  const irises = frames.filter((f) => f.iris).map((f) => /** @type {[number, number]} */ (f.iris));
  if (irises.length < 3) return frames.slice();
  const mx = median(irises.map((i) => i[0])), my = median(irises.map((i) => i[1]));
  return frames.filter((f) => !f.iris || Math.max(Math.abs(f.iris[0] - mx), Math.abs(f.iris[1] - my)) <= maxDev);
}

/** Pick `k` items evenly spread over `items` (all when there are no more than k). */
export function evenlySpaced(items, k) {
  if (items.length <= k) return items.slice();
  const out = [];
  for (let i = 0; i < k; i++) out.push(items[Math.floor(((i + 0.5) * items.length) / k)]);
  return out;
}

export class CalibrationCollector {
  /** @param {CalibrationOptions} [options] */
  constructor(options = {}) {
    const o = { ...CALIBRATION_DEFAULTS };
    for (const [k, v] of Object.entries(options)) if (v !== undefined) o[k] = v;
    for (const [k, v] of Object.entries(o)) {
      if (!(Number.isFinite(v) && v > 0)) throw new RangeError(`CalibrationCollector: ${k} must be > 0, got ${v}`);
    }
    /** @type {Readonly<Required<CalibrationOptions>>} */
    this.options = Object.freeze(o);
    /** @type {FrameRecord[]} */
    this.frames = [];
    /** @type {CalibrationPoint[]} */
    this.points = [];
    /** @type {CalibrationPoint[]} */
    this.clicks = [];
  }

  /** Offer one frame (in time order). @param {FrameRecord} rec @returns {FrameRecord} */
  addFrame(rec) {
    const prev = this.frames[this.frames.length - 1];
    let still = false;
    if (rec.usable && prev && prev.usable && rec.t > prev.t && rec.faceOriginCm && prev.faceOriginCm
        && rec.anglesDeg && prev.anglesDeg) {
      const dt = (rec.t - prev.t) / 1000;
      const a = rec.faceOriginCm, b = prev.faceOriginCm;
      const speed = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]) / dt;
      const rot = Math.max(...rec.anglesDeg.map((v, i) => Math.abs(v - /** @type {number[]} */ (prev.anglesDeg)[i]))) / dt;
      still = speed < this.options.maxHeadSpeedCmS && rot < this.options.maxHeadRotDegS;
    }
    const r = { ...rec, still };
    this.frames.push(r);
    const cutoff = rec.t - this.options.bufferMs;
    let drop = Math.max(0, this.frames.length - this.options.maxBufferFrames);
    while (drop < this.frames.length && this.frames[drop].t < cutoff) drop++;
    if (drop) this.frames.splice(0, drop);
    return r;
  }

  /** Usable, still frames with fromMs <= t <= toMs. @returns {FrameRecord[]} */
  samplesIn(fromMs, toMs) {
    if (!(toMs >= fromMs)) throw new RangeError(`calibration window must have toMs >= fromMs (${fromMs}, ${toMs})`);
    const inWin = this.frames.filter((f) => f.t >= fromMs && f.t <= toMs && f.usable && f.still);
    return evenlySpaced(onFixation(inWin, this.options.maxIrisDeviation), this.options.maxSamplesPerPoint);
  }

  /**
   * Add a calibration point from a window of buffered frames.
   * @param {[number, number]} target normalised @param {number} fromMs @param {number} toMs
   * @returns {CalibrationPoint}  (records may be empty: the caller reports it)
   */
  addCalibrationPoint(target, fromMs, toMs) {
    const p = { target: /** @type {[number, number]} */ ([target[0], target[1]]), records: this.samplesIn(fromMs, toMs), source: /** @type {'window'} */ ('window'), t: toMs };
    if (p.records.length) {
      this.points.push(p);
      if (this.points.length > this.options.maxPoints) this.points.splice(0, this.points.length - this.options.maxPoints);
    }
    return p;
  }

  /** A click at `target` at time `tMs`: the frames just before it become a click point. */
  addClick(target, tMs) {
    const p = {
      target: /** @type {[number, number]} */ ([target[0], target[1]]),
      records: this.samplesIn(tMs - this.options.clickWindowMs, tMs),
      source: /** @type {'click'} */ ('click'),
      t: tMs,
    };
    if (p.records.length) {
      this.clicks.push(p);
      this.pruneClicks(tMs);
    }
    return p;
  }

  /** Drop expired click points and keep the newest `clickCap`. */
  pruneClicks(nowMs) {
    this.clicks = this.clicks.filter((c) => nowMs - c.t <= this.options.clickTtlMs);
    if (this.clicks.length > this.options.clickCap) this.clicks.splice(0, this.clicks.length - this.options.clickCap);
  }

  /** Every active point (windows, then live clicks). @param {number} nowMs @returns {CalibrationPoint[]} */
  activePoints(nowMs) {
    this.pruneClicks(nowMs);
    return [...this.points, ...this.clicks];
  }

  /** Forget all calibration points (the frame buffer stays). */
  clearPoints() {
    this.points = [];
    this.clicks = [];
  }
}
