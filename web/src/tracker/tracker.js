// Tracker: everything after the landmarks, for one camera and one person: geometry (FrameGeometry),
// eye patch, BlazeGaze (GazeModel), calibration collection and personalisation, and the signal
// pipeline (GazePipeline). Twin of webeyetrack/tracker/tracker.py (same name, same method names in
// camelCase; Python's Tracker also runs the landmarks, here the page's landmark stage does). No DOM,
// no globals: the tracker worker runs one (tracker_worker.js), and so can Node.

import { HEAD_POSE_METHOD } from '../constants.js';
import { Intrinsics } from '../geometry/camera.js';
import { eulerAnglesDeg } from '../geometry/head_pose.js';
import { warpEyePatch } from '../geometry/eye_patch.js';
import { FrameGeometry } from '../geometry/frame.js';
import { ScreenTransform, screenTransform } from '../geometry/screen.js';
import { CalibrationCollector, binocularIris } from './calibration.js';
import { GazePipeline, summarize } from './pipeline.js';
import { resultFeatures } from './result.js';

/**
 * @typedef {import('./result.js').FrameTimings} FrameTimings
 * @typedef {import('./result.js').TrackerResult} TrackerResult
 *
 * @typedef {Object} TrackerOptions
 * @property {import('./pipeline.js').PipelineOptions['smoothing']} [smoothing]
 * @property {import('./fixation.js').FixationOptions} [fixation]
 * @property {import('./calibration.js').CalibrationOptions} [calibration]
 * @property {number} [earThreshold]
 */

export class Tracker {
  /**
   * @param {import('../geometry/face_model.js').FaceModel} faceModel
   * @param {import('../geometry/screen.js').Screen} screen
   * @param {import('./gaze_model.js').GazeModel | null} model  null: geometry only, every face sample 'uncalibrated'
   * @param {TrackerOptions} [options]
   */
  constructor(faceModel, screen, model, options = {}) {
    this.faceModel = faceModel;
    this.screen = screen;
    this.model = model;
    /** the model answers on its training screen (card output_screen); samples are on `screen` */
    this.toScreen = model ? screenTransform(model.screen, screen) : new ScreenTransform();
    this.options = options;
    this.pipeline = new GazePipeline(screen, options);
    this.collector = new CalibrationCollector(options.calibration ?? {});
    /** @type {FrameGeometry | null} */
    this.geometry = null;
    /** @type {Uint8Array} reused eye-patch buffer */
    this.patch = new Uint8Array(128 * 512 * 3);
    /** @type {import('./gaze_model.js').AdaptResult | null} */
    this.lastAdapt = null;
  }

  /** Camera intrinsics (call when the video size is known, or changes). @param {{fx: number, fy: number, cx: number, cy: number, width: number, height: number}} i */
  configure(i) {
    const intr = new Intrinsics(i.fx, i.fy, i.cx, i.cy, i.width, i.height);
    // the model's pose inputs must be computed as in its training data (card geometry)
    this.geometry = new FrameGeometry(intr, this.faceModel, this.options.earThreshold, null, this.model?.headPoseMethod ?? HEAD_POSE_METHOD);
  }

  /**
   * One frame.
   * @param {number} tMs  the frame's time (strictly increasing)
   * @param {Float64Array | null} landmarksPx  478*3 (u, v, z*width) px of the largest face, or null
   * @param {import('../geometry/eye_patch.js').RGBImage | null} image  the same frame's pixels (RGB/RGBA)
   * @param {number} [numFaces]
   * @param {{features?: boolean}} [options]  features: also return the frame's features (copies; off by default)
   * @returns {TrackerResult}
   */
  process(tMs, landmarksPx, image, numFaces = 1, { features = false } = {}) {
    if (!this.geometry) throw new Error('Tracker: configure() the camera first');
    const t0 = performance.now();
    const f = this.geometry.process(landmarksPx, null, landmarksPx ? numFaces : 0);
    const t1 = performance.now();
    /** @type {[number, number] | null} */
    let raw = null;
    const ok = f.status === 'ok' && f.recon && f.patchHomography;
    const open = ok && f.eyeState === 'open';
    let payload = null;
    let warped = false;
    if (ok && image && (features || (open && this.model))) {
      warpEyePatch(image, /** @type {number[][]} */ (f.patchHomography), this.patch);
      warped = true;
    }
    const t2 = performance.now();
    if (ok && open && image && this.model) {
      const recon = /** @type {NonNullable<typeof f.recon>} */ (f.recon);
      const embedding = this.model.embed(this.patch);
      const pose = this.model.headInput(recon.R, recon.faceOriginCm, f.eyeFeatures);
      payload = { embedding, pose };
      if (this.model.personalised) raw = this.toScreen.apply(this.model.predict(embedding, pose));
    }
    const t3 = performance.now();
    const recon = f.recon;
    this.collector.addFrame({
      t: tMs,
      usable: Boolean(payload),
      faceOriginCm: recon ? [recon.faceOriginCm[0], recon.faceOriginCm[1], recon.faceOriginCm[2]] : null,
      anglesDeg: recon ? /** @type {[number, number, number]} */ (eulerAnglesDeg(recon.R)) : null,
      payload,
      iris: binocularIris(f.eyeFeatures),
    });
    const { sample, events } = this.pipeline.step(tMs, summarize(f), raw);
    return {
      sample,
      events,
      features: features ? resultFeatures(f, landmarksPx, this.geometry.intrinsics, image, warped ? this.patch : null) : null,
      timings: { geometry: t1 - t0, eyePatch: t2 - t1, model: t3 - t2 },
    };
  }

  /** @returns {import('./gaze_model.js').GazeModel} */
  requireModel() {
    if (!this.model) throw new Error('no gaze model loaded (modelUrl was null or failed): calibration needs a BlazeGaze model');
    return this.model;
  }

  /**
   * Add a calibration point from buffered frames and re-personalise on all active points.
   * @param {[number, number]} target normalised @param {number} fromMs @param {number} toMs
   * @returns {{samples: number, points: number, adapt: import('./gaze_model.js').AdaptResult | null}}
   */
  addCalibrationPoint(target, fromMs, toMs, adapt = true) {
    this.requireModel();
    const p = this.collector.addCalibrationPoint(target, fromMs, toMs);
    return { samples: p.records.length, points: this.collector.points.length, adapt: adapt ? this.personalise(toMs) : null };
  }

  /** A click at `target` (clickstream calibration). */
  addClick(target, tMs, adapt = true) {
    this.requireModel();
    const p = this.collector.addClick(target, tMs);
    return { samples: p.records.length, points: this.collector.clicks.length, adapt: adapt && p.records.length ? this.personalise(tMs) : null };
  }

  /** Run the card's adaptation on every active calibration point; null when there are none. */
  personalise(nowMs) {
    const model = this.requireModel();
    const samples = this.collector.activePoints(nowMs).flatMap((p) => p.records.map((r) => ({
      embedding: r.payload.embedding, pose: r.payload.pose, target: this.toScreen.invert(p.target),
    })));
    if (!samples.length) return null;
    this.lastAdapt = model.adapt(samples);
    this.pipeline.reset();
    return this.lastAdapt;
  }

  /** Forget calibration: back to the shipped head ('uncalibrated'). */
  resetCalibration() {
    this.collector.clearPoints();
    this.model?.resetHead();
    this.pipeline.reset();
  }

  dispose() {
    this.model?.dispose();
    this.model = null;
  }
}
