// The pipelined frame loop: two stages, each holding at most one frame, with one slot between them.
//
//   video frame --capture--> [landmark stage] --slot--> [tracker stage (worker)] --> deliver
//
// While the tracker stage handles frame n, the landmark stage already works on frame n+1, so the
// throughput is that of the slowest stage, not of their sum. Nothing queues beyond one frame per
// slot: a frame offered while the landmark stage is busy waits in the input slot (captured, so its
// pixels are those of its time), and a newer frame replaces it, the older being dropped
// ('landmarksBusy'); the landmark stage takes the waiting frame the moment it is free, so it never
// idles until the next camera frame. Likewise a frame whose landmarks are done while the tracker
// slot still holds an older one replaces it, and the older is dropped ('superseded'): the tracker
// always gets the freshest frame. Every drop is counted and its bitmap closed.
//
// The input slot only helps when the page's thread is free while landmarks run (a worker stage).
// A main-thread stage (face_mesh on WebGL) blocks the page: no video frame callback runs meanwhile,
// so a held frame would be as old as the whole landmark run when it starts. Then (holdInput false,
// the default for where === 'main') a frame offered while the stage is busy is dropped at once and
// the next camera frame after the stage frees goes in: fresher frames, at most one frame of idling.
//
// holdInput 'adaptive' (the default for a worker stage) holds only while the landmark stage keeps up with the camera (its median
// over the last runs below the camera's frame interval). A stage slower than the camera would run
// back to back on held frames, and on a machine with two cores that slows every thread enough to
// keep it slower than the camera (docs/tracker/realtime.md, "Two regimes"); then the loop takes
// the next camera frame instead, the stage idles a little, and holding resumes once it keeps up.
// For each delivered frame the
// loop measures the capture-to-result latency and the per-stage times, and keeps the last
// `window` of each (by count) for p50 / p95.
//
// No DOM: the capture, the landmark stage, the tracker stage and the clock are given, so Node
// tests drive it with fakes.

import { RollingWindow } from './stats.js';

/**
 * @typedef {import('./landmark_stage.js').LandmarkStage} LandmarkStage
 * @typedef {import('./landmark_stage.js').LandmarkOutput} LandmarkOutput
 *
 * @typedef {Object} LoopFrame  a frame between the stages
 * @property {number} tMs  the frame's time (media time; the GazeSample's t)
 * @property {number} captureMs  when it was captured, on the loop's clock
 * @property {import('../landmarks.js').LandmarkResult} landmarks
 * @property {ImageBitmap | null} bitmap  the frame for the tracker (main-thread landmark stage)...
 * @property {{data: Uint8ClampedArray, width: number, height: number} | null} pixels  ...or its RGBA pixels
 * @property {number} captureTime  ms spent capturing
 * @property {number} landmarksTime  ms in the landmark stage
 * @property {number} readyMs  when the landmarks were done, on the loop's clock
 *
 * @typedef {Object} LoopTimings  one delivered frame, ms (lastTimings)
 * @property {number} capture  grabbing the frame (createImageBitmap)
 * @property {number} landmarks  the landmark stage
 * @property {number} wait  in the slot, waiting for the tracker stage
 * @property {number} worker  the tracker stage's round trip (its own stages below)
 * @property {number} geometry
 * @property {number} eyePatch
 * @property {number} model
 * @property {number} total  capture to result (this frame's latency)
 * @property {{p50: number | null, p95: number | null, count: number}} latency  capture to result over the window
 * @property {number} dropped  frames dropped so far
 *
 * @typedef {Object} LoopOptions
 * @property {LandmarkStage} landmarks
 * @property {(frame: LoopFrame) => Promise<import('./result.js').TrackerResult>} process  the tracker stage
 * @property {(result: import('./result.js').TrackerResult, timings: LoopTimings) => void} deliver
 * @property {() => number} [now]  ms clock [performance.now]
 * @property {number} [window=120]  frames kept for the latency and stage percentiles
 * @property {boolean | 'adaptive'} [holdInput]  keep the newest frame offered while the landmark stage is busy
 *   ['adaptive' for a worker stage, false for a main-thread one]; 'adaptive': only while the stage keeps up with the camera
 * @property {(err: unknown) => void} [onError]  a frame failed in a stage [console.error]
 */

const STAGES = ['capture', 'landmarks', 'wait', 'worker', 'geometry', 'eyePatch', 'model'];

/** Close a frame's bitmap, if it still has one. @param {LoopFrame | {bitmap?: ImageBitmap | null}} f */
function release(f) {
  f.bitmap?.close?.();
  f.bitmap = null;
}

export class FrameLoop {
  /** @param {LoopOptions} o */
  constructor(o) {
    this.landmarks = o.landmarks;
    /** hold a frame offered while the landmark stage is busy (see the top of this file) */
    /** @type {boolean | 'adaptive'} */
    this.holdInput = o.holdInput ?? (o.landmarks.where !== 'main' ? 'adaptive' : false);
    /** the camera's frame interval (ms, running mean of the offered frames' time steps); null before two frames */
    this.frameIntervalMs = null;
    /** @type {number | null} */
    this.lastOfferT = null;
    /** the landmark stage's last run times ('adaptive' holding) */
    this.landmarkRuns = new RollingWindow(30);
    this.process = o.process;
    this.deliver = o.deliver;
    this.now = o.now ?? (() => performance.now());
    this.onError = o.onError ?? ((err) => console.error('WebEyeTrack frame failed:', err));
    const n = o.window ?? 120;
    this.latency = new RollingWindow(n);
    /** @type {Record<string, RollingWindow>} */
    this.stageTimes = Object.fromEntries(STAGES.map((s) => [s, new RollingWindow(n)]));
    this.frames = 0;
    /** dropped frames by reason */
    this.drops = { landmarksBusy: 0, superseded: 0 };
    this.failed = 0;
    /** @type {LoopTimings | null} */
    this.lastTimings = null;
    this.landmarkBusy = false;
    this.trackerBusy = false;
    this.stepping = false;
    /** @type {{bitmap: Promise<ImageBitmap>, tMs: number, captureMs: number} | null} the input slot */
    this.pending = null;
    /** @type {LoopFrame | null} the slot between the stages */
    this.waiting = null;
    /** @type {(() => void)[]} */
    this.idleWaiters = [];
  }

  /** Frames dropped so far (every reason). */
  get dropped() {
    return this.drops.landmarksBusy + this.drops.superseded;
  }

  /** Whether a frame offered while the landmark stage is busy is held now (see holdInput). */
  get holding() {
    if (this.holdInput !== 'adaptive') return Boolean(this.holdInput);
    const lm = this.landmarkRuns.percentile(50);
    return lm === null || this.frameIntervalMs === null || lm < this.frameIntervalMs;
  }

  /** True when no frame is in either stage or in the slot. */
  get idle() {
    return !this.landmarkBusy && !this.trackerBusy && !this.waiting && !this.pending;
  }

  /**
   * Offer a live frame: it goes to the landmark stage now, or waits in the input slot (replacing,
   * and dropping, an older waiting frame).
   * @param {() => ImageBitmap | Promise<ImageBitmap>} capture  called at once (the frame is grabbed at its time)
   * @param {number} tMs  the frame's time
   * @param {number} [captureMs]  when it was captured, on the loop's clock [now]
   * @returns {boolean}  false when the frame was dropped without being captured
   */
  offer(capture, tMs, captureMs = this.now()) {
    if (this.lastOfferT !== null) {
      const d = tMs - this.lastOfferT;
      if (d > 0 && d < 1000) this.frameIntervalMs = this.frameIntervalMs === null ? d : 0.9 * this.frameIntervalMs + 0.1 * d;
    }
    this.lastOfferT = tMs;
    if (this.stepping || (this.landmarkBusy && !this.holding)) {
      this.drops.landmarksBusy++;
      return false;
    }
    if (!this.landmarkBusy) {
      this._startLandmarks(capture, tMs, captureMs);
      return true;
    }
    if (this.pending) {
      this._dropPending();
      this.drops.landmarksBusy++;
    }
    /** @type {Promise<ImageBitmap>} a failed capture is counted when the landmark stage takes it */
    const bitmap = Promise.resolve().then(capture);
    bitmap.catch(() => {});
    this.pending = { bitmap, tMs, captureMs };
    return true;
  }

  _dropPending() {
    const p = /** @type {NonNullable<typeof this.pending>} */ (this.pending);
    this.pending = null;
    p.bitmap.then((b) => b?.close?.(), () => {});
  }

  /** @param {() => ImageBitmap | Promise<ImageBitmap>} capture */
  _startLandmarks(capture, tMs, captureMs) {
    this.landmarkBusy = true;
    this._landmarks(capture, tMs, captureMs).then((frame) => {
      this.landmarkBusy = false;
      if (frame) this._hand(frame);
      if (this.pending && !this.holding) { // the stage no longer keeps up: wait for the next camera frame
        this._dropPending();
        this.drops.landmarksBusy++;
      }
      const next = this.pending;
      if (next) {
        this.pending = null;
        this._startLandmarks(() => next.bitmap, next.tMs, next.captureMs);
      } else {
        this._settle();
      }
    });
  }

  /**
   * Process one frame through both stages now and resolve with its result (stepping through a
   * recorded video): waits until the loop is idle, drops nothing, delivers as usual.
   * @param {() => ImageBitmap | Promise<ImageBitmap>} capture
   * @param {number} tMs
   * @returns {Promise<import('./result.js').TrackerResult>}
   */
  async step(capture, tMs) {
    while (this.stepping || !this.idle) {
      if (this.stepping) await new Promise((r) => setTimeout(r, 1));
      else await this.drain();
    }
    this.stepping = true;
    this.landmarkBusy = true;
    try {
      const frame = await this._landmarks(capture, tMs, this.now(), true);
      this.landmarkBusy = false;
      this.trackerBusy = true;
      return await this._track(/** @type {LoopFrame} */ (frame), true);
    } finally {
      this.landmarkBusy = false;
      this.trackerBusy = false;
      this.stepping = false;
      this._settle();
    }
  }

  /** Resolves when no frame is in flight. */
  drain() {
    if (this.idle) return Promise.resolve();
    return new Promise((resolve) => this.idleWaiters.push(resolve));
  }

  /** @returns {{frames: number, dropped: number, drops: {landmarksBusy: number, superseded: number}, failed: number,
   *   latency: {p50: number | null, p95: number | null, count: number}, stages: Record<string, {p50: number | null, p95: number | null, count: number}>}} */
  stats() {
    return {
      frames: this.frames,
      dropped: this.dropped,
      drops: { ...this.drops },
      failed: this.failed,
      latency: this.latency.summary(),
      stages: Object.fromEntries(Object.entries(this.stageTimes).map(([k, w]) => [k, w.summary()])),
    };
  }

  /**
   * Capture + landmark stage. Resolves with the frame, or null when a stage failed (reported,
   * counted), unless `raise`.
   * @returns {Promise<LoopFrame | null>}
   */
  async _landmarks(capture, tMs, captureMs, raise = false) {
    let bitmap = null;
    try {
      const c0 = this.now();
      bitmap = await capture();
      const c1 = this.now();
      const out = await this.landmarks.detect(bitmap, tMs);
      this.landmarkRuns.push(out.ms);
      if (out.bitmap !== bitmap) bitmap = null; // the stage consumed it (a worker stage read its pixels)
      return {
        tMs, captureMs, landmarks: out.result, bitmap: out.bitmap, pixels: out.pixels,
        captureTime: c1 - c0, landmarksTime: out.ms, readyMs: this.now(),
      };
    } catch (err) {
      bitmap?.close?.();
      this.failed++;
      if (raise) throw err;
      this.onError(err);
      return null;
    }
  }

  /** A frame with landmarks: to the tracker stage if it is free, else into the slot. @param {LoopFrame} frame */
  _hand(frame) {
    if (!this.trackerBusy) {
      this._run(frame);
      return;
    }
    if (this.waiting) {
      release(this.waiting);
      this.drops.superseded++;
    }
    this.waiting = frame;
  }

  /** @param {LoopFrame} frame */
  _run(frame) {
    this.trackerBusy = true;
    this._track(frame, false).catch(() => {}).finally(() => {
      this.trackerBusy = false;
      const next = this.waiting;
      this.waiting = null;
      if (next) this._run(next);
      else this._settle();
    });
  }

  /** Tracker stage for one frame, then deliver. @param {LoopFrame} frame @param {boolean} raise */
  async _track(frame, raise) {
    const sent = this.now();
    let result;
    try {
      result = await this.process(frame);
    } catch (err) {
      release(frame);
      this.failed++;
      if (raise) throw err;
      this.onError(err);
      return null;
    }
    const done = this.now();
    const total = done - frame.captureMs;
    this.latency.push(total);
    const tt = result.timings ?? { geometry: 0, eyePatch: 0, model: 0 };
    const t = {
      capture: frame.captureTime, landmarks: frame.landmarksTime, wait: sent - frame.readyMs, worker: done - sent,
      geometry: tt.geometry, eyePatch: tt.eyePatch, model: tt.model,
    };
    for (const k of STAGES) this.stageTimes[k].push(t[k]);
    this.frames++;
    this.lastTimings = { ...t, total, latency: this.latency.summary(), dropped: this.dropped };
    try {
      this.deliver(result, this.lastTimings);
    } catch (err) {
      this.onError(err);
    }
    return result;
  }

  _settle() {
    if (!this.idle) return;
    const w = this.idleWaiters;
    this.idleWaiters = [];
    for (const resolve of w) resolve();
  }
}
