// WebEyeTrack: the browser eye tracker developers embed (the facade; each job has its module).
//
//   const tracker = await WebEyeTrack.create({ screen: { widthCm: 34, heightCm: 19 } });
//   tracker.onGaze((s) => { if (s.state === 'ok') moveDot(s.xPx, s.yPx); });
//   await tracker.start();                      // opens the camera (or pass a MediaStream / <video>)
//   await tracker.calibrate({ points: 9 });     // built-in dots; personalises the gaze head
//   const report = await tracker.validate({ points: 5 });
//   await tracker.saveCalibration();            // IndexedDB, per user + device + model
//   tracker.dispose();
//
// Modules: options.js (defaults), video_source.js (camera, frame callbacks), landmark_stage.js
// (where landmarks run), frame_loop.js (the pipelined loop, drops, latency), tracker_client.js (the
// tracker worker over rpc.js), history.js (recent samples), stats.js, calibration_flow.js +
// dot_ui.js (built-in dots), calibration_store.js (IndexedDB), metrics.js (validation).
// The worker (tracker_worker.js) runs the Tracker (tracker.js): geometry, eye patch, BlazeGaze,
// personalisation, smoothing and fixations.

import { Intrinsics } from '../geometry/camera.js';
import { Screen } from '../geometry/screen.js';
import { runDots } from './calibration_flow.js';
import { calibrationKey, deleteHead, loadHead, modelId, saveHead } from './calibration_store.js';
import { FrameLoop } from './frame_loop.js';
import { SampleHistory } from './history.js';
import { createLandmarkStage } from './landmark_stage.js';
import { targetGrid, validationMetrics } from './metrics.js';
import { resolveOptions } from './options.js';
import { RateMeter } from './stats.js';
import { TrackerClient } from './tracker_client.js';
import { cameraId, everyVideoFrame, openVideoSource } from './video_source.js';

/** @typedef {import('./options.js').TrackerOptions} TrackerOptions */

let warnedAlias = false;

export class WebEyeTrack {
  /**
   * Use WebEyeTrack.create().
   * @param {Required<TrackerOptions>} opts
   * @param {TrackerClient} client
   * @param {import('./landmark_stage.js').LandmarkStage} landmarkStage
   * @param {{backend: string, model: {name: string, testFixture: boolean, embeddingDim: number} | null}} info
   */
  constructor(opts, client, landmarkStage, info) {
    this.options = opts;
    this.client = client;
    this.landmarkStage = landmarkStage;
    /** TF.js backend and model of the worker; where the landmarks run */
    this.info = { ...info, landmarks: {
      where: landmarkStage.where, backend: landmarkStage.backend,
      ...(landmarkStage.info?.meshRuntime ? { meshRuntime: landmarkStage.info.meshRuntime, meshRuntimeReason: landmarkStage.info.meshRuntimeReason } : {}),
      ...(landmarkStage.info?.meshThreads ? { meshThreads: landmarkStage.info.meshThreads, meshThreadsReason: landmarkStage.info.meshThreadsReason, isolated: landmarkStage.info.isolated } : {}),
      ...(landmarkStage.fallback ? { fallback: landmarkStage.fallback } : {}),
    } };
    this.screen = new Screen(opts.screen);
    /** @type {'idle' | 'running' | 'paused' | 'stopped' | 'disposed'} */
    this.status = 'idle';
    this.gazeListeners = new Set();
    this.fixationListeners = new Set();
    this.resultListeners = new Set();
    this.history = new SampleHistory({ maxAgeMs: opts.historyMs, maxCount: opts.historyMax });
    /** @type {import('./sample.js').GazeSample | null} */
    this.lastSample = null;
    this.rate = new RateMeter();
    this.loop = new FrameLoop({
      landmarks: landmarkStage,
      process: (frame) => this._track(frame),
      deliver: (result, timings) => this._deliver(result, timings),
      window: opts.statsWindow,
      holdInput: opts.holdInput ?? undefined,
    });
    /** @type {import('./video_source.js').VideoSource | null} */
    this.source = null;
    /** @type {(() => void) | null} */
    this._stopFrames = null;
    this._onClick = null;
    /** @type {string | null} frame size the worker's intrinsics were made for */
    this._configured = null;
  }

  /**
   * Load everything (the landmark stage, the worker, TF.js, the model) and resolve when ready.
   * Rejects with a clear message when an option is wrong or an asset or the model cannot load.
   * @param {TrackerOptions} [options]
   * @returns {Promise<WebEyeTrack>}
   */
  static async create(options = {}) {
    const opts = resolveOptions(options);
    const client = TrackerClient.open(opts.workerUrl);
    const abs = (u) => (u === null ? null : new URL(u, globalThis.location?.href).href);
    const [info, stage] = await Promise.allSettled([
      client.init({
        modelUrl: abs(opts.modelUrl), backend: opts.backend, wasmBase: abs(opts.tfjsWasmBase),
        faceGeometryUrl: abs(opts.faceGeometryUrl), screen: opts.screen,
        tracker: { smoothing: opts.smoothing, fixation: opts.fixation, calibration: opts.calibration, earThreshold: opts.earThreshold },
      }),
      createLandmarkStage(opts),
    ]);
    if (info.status === 'rejected' || stage.status === 'rejected') {
      client.close(new Error('WebEyeTrack.create failed'));
      if (stage.status === 'fulfilled') stage.value.close();
      const err = info.status === 'rejected' ? info.reason : /** @type {PromiseRejectedResult} */ (stage).reason;
      throw new Error(`WebEyeTrack.create failed: ${err?.message ?? err}`, { cause: err });
    }
    if (info.value.model?.testFixture) console.warn(`WebEyeTrack: ${info.value.model.name} is a test fixture, not a trained gaze model`);
    return new WebEyeTrack(opts, client, stage.value, info.value);
  }

  _alive() {
    if (this.status === 'disposed') throw new Error('tracker is disposed');
    return this.client;
  }

  /** @param {(s: import('./sample.js').GazeSample) => void} cb @returns {() => void} unsubscribe */
  onGaze(cb) {
    this.gazeListeners.add(cb);
    return () => this.gazeListeners.delete(cb);
  }

  /** @param {(e: import('./fixation.js').FixationEvent) => void} cb @returns {() => void} unsubscribe */
  onFixation(cb) {
    this.fixationListeners.add(cb);
    return () => this.fixationListeners.delete(cb);
  }

  /**
   * Every frame's whole result: {sample, events, features, timings}; `features` (landmarks, pose,
   * eye patch, ...) only with the `features: true` option, else null.
   * @param {(r: import('./result.js').TrackerResult, timings: import('./frame_loop.js').LoopTimings) => void} cb
   * @returns {() => void} unsubscribe
   */
  onResult(cb) {
    this.resultListeners.add(cb);
    return () => this.resultListeners.delete(cb);
  }

  /**
   * Start tracking a source: a MediaStream, an HTMLVideoElement, or nothing (opens the camera with
   * `options.camera`). Rejects with the browser's reason (e.g. NotAllowedError, NotFoundError).
   * @param {MediaStream | HTMLVideoElement} [source]
   */
  async start(source = undefined) {
    this._alive();
    if (this.status === 'running' || this.status === 'paused') await this.stop();
    this.source = await openVideoSource(source, this.options.camera);
    const video = this.source.video;
    await this._configureFor(video.videoWidth, video.videoHeight);
    if (this.options.clickstream && !this._onClick) {
      this._onClick = (ev) => this.addClick(ev.clientX, ev.clientY).catch(() => {});
      globalThis.addEventListener?.('click', this._onClick);
    }
    this.status = 'running';
    this._stopFrames = everyVideoFrame(video, (tMs, captureMs) => {
      if (this.status === 'running') this.loop.offer(() => createImageBitmap(video), tMs, captureMs);
    });
  }

  /** The video being tracked (null before start()). */
  get video() {
    return this.source?.video ?? null;
  }

  /**
   * Process one frame now and deliver its GazeSample to the listeners (step through a recorded
   * video frame by frame, e.g. after seeking a paused <video>; no frame is dropped). The camera
   * intrinsics follow the source's size.
   * @param {HTMLVideoElement | HTMLCanvasElement | ImageBitmap | OffscreenCanvas | HTMLImageElement} source
   * @param {number} tMs  the frame's time (strictly increasing)
   * @returns {Promise<import('./sample.js').GazeSample>}
   */
  async processFrame(source, tMs) {
    this._alive();
    const r = await this.loop.step(() => createImageBitmap(source), tMs);
    return r.sample;
  }

  /** Tracker stage of the loop: the worker, with intrinsics for this frame's size. @param {import('./frame_loop.js').LoopFrame} frame */
  async _track(frame) {
    const w = frame.landmarks.width || frame.bitmap?.width || frame.pixels?.width || 0;
    const h = frame.landmarks.height || frame.bitmap?.height || frame.pixels?.height || 0;
    await this._configureFor(w, h);
    return this.client.process(frame, { features: this.options.features });
  }

  /** (Re)send the camera intrinsics when the frame size changes. */
  async _configureFor(w, h) {
    if (this._configured === `${w}x${h}`) return;
    const intr = this.options.focalPx ? Intrinsics.fromFocal(w, h, this.options.focalPx) : Intrinsics.fromFov(w, h, this.options.hfovDeg);
    await this._alive().configure({ fx: intr.fx, fy: intr.fy, cx: intr.cx, cy: intr.cy, width: w, height: h });
    this._configured = `${w}x${h}`;
  }

  /** @param {import('./result.js').TrackerResult} result @param {import('./frame_loop.js').LoopTimings} timings */
  _deliver(result, timings) {
    const { sample, events } = result;
    this.lastSample = sample;
    this.history.push(sample);
    this.rate.tick();
    for (const cb of this.resultListeners) cb(result, timings);
    for (const cb of this.gazeListeners) cb(sample);
    for (const e of events) for (const cb of this.fixationListeners) cb(e);
  }

  /** Per-stage and capture-to-sample times of the last delivered frame, ms, with latency p50 / p95 over the last `statsWindow` frames. */
  get lastTimings() {
    return this.loop.lastTimings;
  }

  /** Frames delivered. */
  get frames() {
    return this.loop.frames;
  }

  /** Frames dropped (the landmark stage was busy, or a fresher frame superseded one). */
  get dropped() {
    return this.loop.dropped;
  }

  /** Samples per second delivered (last full second). */
  get fps() {
    return this.rate.value;
  }

  /** Counts, drop reasons, and p50 / p95 of the latency and of every stage over the last `statsWindow` frames. */
  stats() {
    return { ...this.loop.stats(), fps: this.fps };
  }

  /** Stop processing frames (the camera stays open). */
  pause() {
    if (this.status === 'running') this.status = 'paused';
  }

  resume() {
    if (this.status === 'paused') this.status = 'running';
  }

  /** Stop tracking, close a camera the tracker opened itself, and wait for frames in flight. */
  async stop() {
    if (this.status === 'disposed') return;
    this.status = 'stopped';
    this._stopFrames?.();
    this._stopFrames = null;
    this.source?.close();
    if (this._onClick) globalThis.removeEventListener?.('click', this._onClick);
    this._onClick = null;
    await this.loop.drain();
  }

  /** Stop, free every tensor in the worker, end the worker and the landmark stage. */
  async dispose() {
    if (this.status === 'disposed') return;
    await this.stop();
    try {
      await this.client.dispose();
    } finally {
      this.status = 'disposed';
      this.client.close(new Error('tracker disposed'));
      this.landmarkStage.close();
      this.gazeListeners.clear();
      this.fixationListeners.clear();
      this.resultListeners.clear();
    }
  }

  /** TF.js memory in the worker ({numTensors, numBytes, ...}) and the page's JS heap (Chromium only). */
  async memory() {
    const tfMem = await this._alive().memory();
    const heap = /** @type {any} */ (performance).memory?.usedJSHeapSize ?? null;
    // a worker landmark stage (the CPU path) has TF.js tensors of its own
    const landmarks = typeof this.landmarkStage.memory === 'function' ? await this.landmarkStage.memory() : null;
    return { ...tfMem, jsHeapBytes: heap, landmarks };
  }

  /**
   * Programmatic calibration: the person fixated `target` (normalised) between fromMs and toMs
   * (the GazeSample clock). Eyes-open, still frames of that window become samples, and (unless
   * `adapt` is false) the gaze head is re-personalised on every calibration point so far.
   * @param {[number, number] | {x: number, y: number}} target
   * @param {{fromMs: number, toMs: number, adapt?: boolean}} window
   * @returns {Promise<{samples: number, points: number, adapt: import('./gaze_model.js').AdaptResult | null}>}
   */
  async addCalibrationPoint(target, { fromMs, toMs, adapt = true }) {
    const t = Array.isArray(target) ? target : [target.x, target.y];
    return this._alive().addCalibrationPoint(t, fromMs, toMs, adapt);
  }

  /**
   * @deprecated the old name of addCalibrationPoint (same arguments, same result)
   * @param {[number, number] | {x: number, y: number}} target
   * @param {{fromMs: number, toMs: number}} window
   */
  addCalibrationSample(target, window) {
    if (!warnedAlias) console.warn('WebEyeTrack: addCalibrationSample is deprecated, call addCalibrationPoint');
    warnedAlias = true;
    return this.addCalibrationPoint(target, window);
  }

  /** Clickstream calibration: a click at page pixel (clientX, clientY), treated as a fixation on it. */
  async addClick(clientX, clientY) {
    const w = globalThis.innerWidth || this.screen.widthPx, h = globalThis.innerHeight || this.screen.heightPx;
    const t = this.lastSample ? this.lastSample.t : 0;
    return this._alive().addClick([clientX / w - 0.5, clientY / h - 0.5], t);
  }

  /**
   * Personalise the gaze head on every active calibration point now (after addCalibrationPoint
   * with adapt: false); null when no point has samples.
   * @param {number} [tMs]  the GazeSample clock's now [the last sample's time]
   */
  async personalise(tMs = this.lastSample?.t ?? 0) {
    return this._alive().personalise(tMs);
  }

  /** Forget calibration (back to 'uncalibrated'). */
  async resetCalibration() {
    return this._alive().resetCalibration();
  }

  /**
   * Built-in calibration: dots on a full-window overlay; for each dot, the eyes-open, still frames
   * after `settleMs` become calibration samples; then the gaze head is personalised.
   * @param {{points?: 5 | 9, dotMs?: number, settleMs?: number, margin?: number, container?: HTMLElement}} [opts]
   *   [points 9, dotMs 1800, settleMs 600, margin 0.1]
   */
  async calibrate({ points = 9, dotMs = 1800, settleMs = 600, margin = 0.1, container = undefined } = {}) {
    if (!this.info.model) throw new Error('no gaze model loaded: calibration needs a BlazeGaze model (modelUrl)');
    if (this.status !== 'running') throw new Error('start() the tracker first');
    await this.resetCalibration();
    const windows = await runDots(this, targetGrid(points, margin), { dotMs, settleMs, container });
    const perPoint = [];
    for (const w of windows) {
      const r = await this.addCalibrationPoint(w.target, { fromMs: w.fromMs, toMs: w.toMs, adapt: false });
      perPoint.push({ target: w.target, samples: r.samples });
    }
    const adapt = await this.personalise(windows[windows.length - 1].toMs);
    if (!adapt) throw new Error('calibration failed: no usable samples (eyes closed, head moving or no face on every dot)');
    return { points: perPoint, adapt };
  }

  /**
   * Validation report for windows of recorded samples (programmatic; no UI).
   * @param {{target: [number, number], fromMs: number, toMs: number}[]} windows
   * @returns {import('./metrics.js').ValidationReport}
   */
  validationReport(windows) {
    return validationMetrics(windows.map((w) => ({ target: w.target, samples: this.history.between(w.fromMs, w.toMs) })), this.screen);
  }

  /**
   * Built-in validation: dots, then accuracy / precision / data loss per dot and overall.
   * @param {{points?: 5 | 9, dotMs?: number, settleMs?: number, margin?: number, container?: HTMLElement}} [opts]
   */
  async validate({ points = 5, dotMs = 1500, settleMs = 600, margin = 0.1, container = undefined } = {}) {
    if (this.status !== 'running') throw new Error('start() the tracker first');
    const windows = await runDots(this, targetGrid(points, margin), { dotMs, settleMs, container });
    return this.validationReport(windows);
  }

  /** The IndexedDB key of this user, device and model. */
  async calibrationKey() {
    const head = await this._alive().getHead();
    const device = this.options.deviceId || cameraId(this.video);
    return { key: calibrationKey(this.options.userId, device, modelId(head.card, head.weights)), head };
  }

  /** Save the personalised head to IndexedDB. @returns {Promise<string>} the key */
  async saveCalibration() {
    const { key, head } = await this.calibrationKey();
    if (!head.personalised) throw new Error('nothing to save: the tracker is not calibrated');
    await saveHead(key, head.weights, { screen: this.options.screen, correction: head.correction ?? null });
    return key;
  }

  /** Restore a saved head; false when none is saved for this user, device and model. */
  async loadCalibration() {
    const { key } = await this.calibrationKey();
    const rec = await loadHead(key);
    if (!rec) return false;
    await this._alive().setHead(rec.weights, rec.meta?.correction ?? null);
    return true;
  }

  /** Delete the saved head of this user, device and model. */
  async clearCalibration() {
    const { key } = await this.calibrationKey();
    await deleteHead(key);
  }
}
