// WebEyeTrack: the browser eye tracker developers embed.
//
//   const tracker = await WebEyeTrack.create({ screen: { widthCm: 34, heightCm: 19 } });
//   tracker.onGaze((s) => { if (s.state === 'ok') moveDot(s.xPx, s.yPx); });
//   await tracker.start();                      // opens the camera (or pass a MediaStream / <video>)
//   await tracker.calibrate({ points: 9 });     // built-in dots; personalises the gaze head
//   const report = await tracker.validate({ points: 5 });
//   await tracker.saveCalibration();            // IndexedDB, per user + device + model
//   tracker.dispose();
//
// Threads: face landmarks (@mediapipe/face_mesh) run on the main thread in a
// requestVideoFrameCallback loop, because face_mesh needs a DOM (it adds <script> and WebGL
// <canvas> elements) and cannot start in a Web Worker. Each frame is captured once as an
// ImageBitmap, landmarks are computed on that bitmap, and the bitmap is transferred (not copied)
// to the tracker worker (tracker_worker.js), which runs geometry, eye patch, BlazeGaze,
// personalisation, smoothing and fixations. Frames arriving while the previous one is still being
// processed are skipped, so the page never queues work.

import { DEFAULT_CAMERA_OFFSET_CM, DEFAULT_HFOV_DEG, DEFAULT_SCREEN_HEIGHT_CM, DEFAULT_SCREEN_WIDTH_CM } from '../constants.js';
import { Intrinsics } from '../geometry/camera.js';
import { DEFAULT_FACE_GEOMETRY_URL } from '../geometry/face_model.js';
import { Screen } from '../geometry/screen.js';
import { createFaceLandmarker, DEFAULT_FACE_MESH_BASE } from '../landmarks.js';
import { calibrationKey, deleteHead, loadHead, modelId, saveHead } from './calibration_store.js';
import { targetGrid, validationMetrics } from './metrics.js';

/**
 * @typedef {Object} TrackerOptions  every field optional; defaults in brackets
 * @property {string | null} [modelUrl='/models/blazegaze/']  BlazeGaze export directory (model_card.json,
 *   encoder/, head/); null runs without a model: faces are tracked, gaze stays 'uncalibrated'
 * @property {string} [workerUrl='/static/tracker_worker.js']  the bundled tracker worker
 * @property {string} [faceMeshBase='/vendor/face_mesh/']  @mediapipe/face_mesh files
 * @property {string} [faceGeometryUrl='/assets/face_geometry.json']  canonical face
 * @property {string} [tfjsWasmBase='/vendor/tfjs-backend-wasm/']  TF.js wasm binaries
 * @property {'wasm' | 'webgl' | 'cpu'} [backend='wasm']  TF.js backend in the worker (wasm is fastest headless)
 * @property {{widthCm?: number, heightCm?: number, widthPx?: number, heightPx?: number, cameraOffsetCm?: number}} [screen]
 *   [34 x 19 cm, window.screen.width x height px (CSS px), camera 1 cm above the top edge]
 * @property {MediaTrackConstraints} [camera={width: 640, height: 480, facingMode: 'user'}]  getUserMedia video constraints
 * @property {number | null} [focalPx=null]  camera focal length in px; null: from hfovDeg
 * @property {number} [hfovDeg=60]  assumed horizontal field of view when focalPx is null
 * @property {import('./one_euro.js').OneEuroOptions | false} [smoothing]  One Euro [minCutoffHz 1, beta 3, dCutoffHz 1, resetAfterMs 250]; false: off
 * @property {import('./fixation.js').FixationOptions} [fixation]  I-VT [30 deg/s, minDurationMs 60, maxGapMs 75]
 * @property {import('./calibration.js').CalibrationOptions} [calibration]  sample collection [bufferMs 10000, maxHeadSpeedCmS 6,
 *   maxHeadRotDegS 25, maxSamplesPerPoint 10, clickWindowMs 500, clickTtlMs 60000, clickCap 20,
 *   maxIrisDeviation 0.06]
 * @property {boolean} [clickstream=false]  clicks on the page add calibration points (with time-to-live and cap)
 * @property {number} [earThreshold=0.2]  eye aspect ratio below which an eye counts as closed
 * @property {string} [userId='default']  IndexedDB key part for saveCalibration()
 * @property {string | null} [deviceId=null]  IndexedDB key part; null: the camera's label and resolution
 * @property {number} [historyMs=120000]  GazeSamples kept for validationReport()
 */

const DEFAULTS = {
  modelUrl: '/models/blazegaze/',
  workerUrl: '/static/tracker_worker.js',
  faceMeshBase: DEFAULT_FACE_MESH_BASE,
  faceGeometryUrl: DEFAULT_FACE_GEOMETRY_URL,
  tfjsWasmBase: '/vendor/tfjs-backend-wasm/',
  backend: 'wasm',
  screen: {},
  camera: { width: 640, height: 480, facingMode: 'user' },
  focalPx: null,
  hfovDeg: DEFAULT_HFOV_DEG,
  smoothing: {},
  fixation: {},
  calibration: {},
  clickstream: false,
  earThreshold: 0.2,
  userId: 'default',
  deviceId: null,
  historyMs: 120000,
};

/** Small request/response wrapper over a worker. */
function rpc(worker) {
  let next = 1;
  const pending = new Map();
  worker.onmessage = (ev) => {
    const p = pending.get(ev.data.id);
    if (!p) return;
    pending.delete(ev.data.id);
    if (ev.data.ok) p.resolve(ev.data.result);
    else p.reject(new Error(ev.data.error));
  };
  const fail = (err) => {
    for (const p of pending.values()) p.reject(err);
    pending.clear();
  };
  worker.onerror = (ev) => fail(new Error(`tracker worker failed: ${ev.message ?? 'could not start (check workerUrl)'}`));
  return {
    call(type, fields = {}, transfer = []) {
      const id = next++;
      return new Promise((resolve, reject) => {
        pending.set(id, { resolve, reject });
        worker.postMessage({ id, type, ...fields }, transfer);
      });
    },
    fail,
  };
}

export class WebEyeTrack {
  /** Use WebEyeTrack.create(). */
  constructor(opts, worker, call, landmarker, info) {
    this.options = opts;
    this.worker = worker;
    this._rpc = call;
    this.landmarker = landmarker;
    /** @type {{backend: string, model: {name: string, testFixture: boolean, embeddingDim: number} | null}} */
    this.info = info;
    this.screen = new Screen(opts.screen);
    /** @type {'idle' | 'running' | 'paused' | 'stopped' | 'disposed'} */
    this.status = 'idle';
    this.gazeListeners = new Set();
    this.fixationListeners = new Set();
    /** @type {import('./sample.js').GazeSample[]} */
    this.history = [];
    /** @type {import('./sample.js').GazeSample | null} */
    this.lastSample = null;
    /** per-stage times of the last frame (ms) */
    this.lastTimings = null;
    this.frames = 0;
    this.dropped = 0;
    this.video = null;
    this.ownStream = null;
    this.busy = false;
    this.loopHandle = null;
    this._onClick = null;
    this._fps = { since: 0, count: 0, value: 0 };
    /** @type {string | null} frame size the worker's intrinsics were made for */
    this._configured = null;
  }

  /**
   * Load everything (MediaPipe, the worker, TF.js, the model) and resolve when ready.
   * Rejects with a clear message when an asset or the model cannot load.
   * @param {TrackerOptions} [options]
   * @returns {Promise<WebEyeTrack>}
   */
  static async create(options = {}) {
    const opts = { ...DEFAULTS };
    for (const [k, v] of Object.entries(options)) if (v !== undefined) opts[k] = v;
    if (!['wasm', 'webgl', 'cpu'].includes(opts.backend)) throw new RangeError(`backend must be wasm, webgl or cpu, got ${opts.backend}`);
    const scr = globalThis.screen;
    opts.screen = {
      widthCm: DEFAULT_SCREEN_WIDTH_CM, heightCm: DEFAULT_SCREEN_HEIGHT_CM, cameraOffsetCm: DEFAULT_CAMERA_OFFSET_CM,
      widthPx: scr?.width || 1920, heightPx: scr?.height || 1080, ...opts.screen,
    };
    new Screen(opts.screen); // validates
    const worker = new Worker(opts.workerUrl, { type: 'module' });
    const call = rpc(worker);
    const abs = (u) => (u === null ? null : new URL(u, globalThis.location?.href).href);
    let landmarker = null;
    try {
      const [info, lm] = await Promise.all([
        call.call('init', {
          modelUrl: abs(opts.modelUrl), backend: opts.backend, wasmBase: abs(opts.tfjsWasmBase),
          faceGeometryUrl: abs(opts.faceGeometryUrl), screen: opts.screen,
          core: { smoothing: opts.smoothing, fixation: opts.fixation, calibration: opts.calibration, earThreshold: opts.earThreshold },
        }),
        createFaceLandmarker({ assetBase: opts.faceMeshBase, maxFaces: 2 }),
      ]);
      landmarker = lm;
      if (info.model?.testFixture) console.warn(`WebEyeTrack: ${info.model.name} is a test fixture, not a trained gaze model`);
      return new WebEyeTrack(opts, worker, call, landmarker, info);
    } catch (err) {
      worker.terminate();
      landmarker?.close();
      throw new Error(`WebEyeTrack.create failed: ${err?.message ?? err}`, { cause: err });
    }
  }

  /** Worker request. */
  _call(type, fields, transfer) {
    if (this.status === 'disposed') return Promise.reject(new Error('tracker is disposed'));
    return this._rpc.call(type, fields, transfer);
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
   * Start tracking a source: a MediaStream, an HTMLVideoElement, or nothing (opens the camera with
   * `options.camera`). Rejects with the browser's reason (e.g. NotAllowedError, NotFoundError).
   * @param {MediaStream | HTMLVideoElement} [source]
   */
  async start(source = undefined) {
    if (this.status === 'disposed') throw new Error('tracker is disposed');
    if (this.status === 'running' || this.status === 'paused') await this.stop();
    let video;
    if (source instanceof HTMLVideoElement) {
      video = source;
    } else {
      let stream = source;
      if (!stream) {
        if (!navigator.mediaDevices?.getUserMedia) throw new Error('this browser has no camera API (navigator.mediaDevices.getUserMedia)');
        stream = await navigator.mediaDevices.getUserMedia({ video: this.options.camera, audio: false });
        this.ownStream = stream;
      }
      video = document.createElement('video');
      video.muted = true;
      video.playsInline = true;
      video.srcObject = stream;
    }
    this.video = video;
    if (video.readyState < 2) await new Promise((resolve, reject) => {
      video.addEventListener('loadeddata', resolve, { once: true });
      video.addEventListener('error', () => reject(new Error('the video source failed to load')), { once: true });
    });
    if (video.paused) await video.play();
    await this._configureFor(video.videoWidth, video.videoHeight);
    if (this.options.clickstream && !this._onClick) {
      this._onClick = (ev) => this.addClick(ev.clientX, ev.clientY).catch(() => {});
      globalThis.addEventListener?.('click', this._onClick);
    }
    this.status = 'running';
    this._schedule();
  }

  _schedule() {
    const v = this.video;
    if (!v || this.status !== 'running') return;
    if ('requestVideoFrameCallback' in v) this.loopHandle = v.requestVideoFrameCallback((now, meta) => this._onFrame(meta.mediaTime * 1000));
    else this.loopHandle = requestAnimationFrame(() => this._onFrame(v.currentTime * 1000));
  }

  async _onFrame(tMs) {
    if (this.status !== 'running') return;
    this._schedule();
    if (this.busy) {
      this.dropped++;
      return;
    }
    try {
      await this.processFrame(/** @type {HTMLVideoElement} */ (this.video), tMs);
    } catch (err) {
      if (this.status === 'running') console.error('WebEyeTrack frame failed:', err);
    }
  }

  /**
   * Process one frame now and deliver its GazeSample to the listeners (the start() loop calls
   * this; call it yourself to step through a recorded video frame by frame, e.g. after seeking a
   * paused <video>). The camera intrinsics follow the source's size.
   * @param {HTMLVideoElement | HTMLCanvasElement | ImageBitmap | OffscreenCanvas | HTMLImageElement} source
   * @param {number} tMs  the frame's time (strictly increasing)
   * @returns {Promise<import('./sample.js').GazeSample>}
   */
  async processFrame(source, tMs) {
    if (this.busy) throw new Error('processFrame: the previous frame is still being processed');
    this.busy = true;
    const t0 = performance.now();
    try {
      const bitmap = await createImageBitmap(source);
      let lm;
      try {
        await this._configureFor(bitmap.width, bitmap.height);
        lm = await this.landmarker.detect(bitmap);
      } catch (err) {
        bitmap.close();
        throw err;
      }
      const t1 = performance.now();
      const r = await this._call('frame', { t: tMs, bitmap, landmarksPx: lm.landmarksPx, numFaces: lm.numFaces }, [bitmap]);
      const t2 = performance.now();
      this.lastTimings = { landmarks: t1 - t0, ...r.timings, worker: t2 - t1, total: t2 - t0 };
      this.frames++;
      this._tickFps();
      this._deliver(r.sample, r.events);
      return r.sample;
    } finally {
      this.busy = false;
    }
  }

  /** (Re)send the camera intrinsics when the frame size changes. */
  async _configureFor(w, h) {
    if (this._configured === `${w}x${h}`) return;
    const intr = this.options.focalPx ? Intrinsics.fromFocal(w, h, this.options.focalPx) : Intrinsics.fromFov(w, h, this.options.hfovDeg);
    await this._call('configure', { intrinsics: { fx: intr.fx, fy: intr.fy, cx: intr.cx, cy: intr.cy, width: w, height: h } });
    this._configured = `${w}x${h}`;
  }


  _tickFps() {
    const now = performance.now();
    const f = this._fps;
    if (!f.since) f.since = now;
    f.count++;
    if (now - f.since >= 1000) {
      f.value = (1000 * f.count) / (now - f.since);
      f.since = now;
      f.count = 0;
    }
  }

  /** Frames per second delivered (last full second). */
  get fps() {
    return this._fps.value;
  }

  _deliver(sample, events) {
    this.lastSample = sample;
    this.history.push(sample);
    const cutoff = sample.t - this.options.historyMs;
    let drop = 0;
    while (drop < this.history.length && this.history[drop].t < cutoff) drop++;
    if (drop) this.history.splice(0, drop);
    for (const cb of this.gazeListeners) cb(sample);
    for (const e of events) for (const cb of this.fixationListeners) cb(e);
  }

  /** Stop processing frames (the camera stays open). */
  pause() {
    if (this.status === 'running') this.status = 'paused';
  }

  resume() {
    if (this.status === 'paused') {
      this.status = 'running';
      this._schedule();
    }
  }

  /** Stop tracking and close a camera the tracker opened itself. */
  async stop() {
    if (this.status === 'disposed') return;
    this.status = 'stopped';
    if (this.video && this.loopHandle !== null && 'cancelVideoFrameCallback' in this.video) this.video.cancelVideoFrameCallback(this.loopHandle);
    this.loopHandle = null;
    if (this.ownStream) for (const track of this.ownStream.getTracks()) track.stop();
    this.ownStream = null;
    if (this._onClick) globalThis.removeEventListener?.('click', this._onClick);
    this._onClick = null;
    while (this.busy) await new Promise((r) => setTimeout(r, 5));
  }

  /** Stop, free every tensor in the worker, end the worker and MediaPipe. */
  async dispose() {
    if (this.status === 'disposed') return;
    await this.stop();
    try {
      await this._call('dispose');
    } finally {
      this.status = 'disposed';
      this.worker.terminate();
      this._rpc.fail(new Error('tracker disposed'));
      this.landmarker.close();
      this.gazeListeners.clear();
      this.fixationListeners.clear();
    }
  }

  /** TF.js memory in the worker ({numTensors, numBytes, ...}) and the page's JS heap (Chromium only). */
  async memory() {
    const tfMem = await this._call('memory');
    const heap = /** @type {any} */ (performance).memory?.usedJSHeapSize ?? null;
    return { ...tfMem, jsHeapBytes: heap };
  }

  /**
   * Programmatic calibration: the person fixated `target` (normalised) between fromMs and toMs
   * (the GazeSample clock). Eyes-open, still frames of that window become samples, and the gaze
   * head is re-personalised on every calibration point so far.
   * @param {[number, number] | {x: number, y: number}} target
   * @param {{fromMs: number, toMs: number}} window
   */
  addCalibrationSample(target, { fromMs, toMs }) {
    const t = Array.isArray(target) ? target : [target.x, target.y];
    return this._call('addPoint', { target: t, fromMs, toMs });
  }

  /** Clickstream calibration: a click at page pixel (clientX, clientY), treated as a fixation on it. */
  addClick(clientX, clientY) {
    const w = globalThis.innerWidth || this.screen.widthPx, h = globalThis.innerHeight || this.screen.heightPx;
    const t = this.lastSample ? this.lastSample.t : 0;
    return this._call('click', { target: [clientX / w - 0.5, clientY / h - 0.5], t });
  }

  /** Forget calibration (back to 'uncalibrated'). */
  resetCalibration() {
    return this._call('reset');
  }

  /** Wait until the tracker has processed a frame at or after GazeSample time `tMs`. */
  _waitUntil(tMs, timeoutMs = 10000) {
    return new Promise((resolve, reject) => {
      if (this.lastSample && this.lastSample.t >= tMs) return resolve(this.lastSample);
      const timer = setTimeout(() => {
        off();
        reject(new Error('no frames processed (is the tracker started and a face visible?)'));
      }, timeoutMs);
      const off = this.onGaze((s) => {
        if (s.t >= tMs) {
          clearTimeout(timer);
          off();
          resolve(s);
        }
      });
    });
  }

  /** A full-window overlay with one dot; returns {show(target), remove()}. */
  _dotOverlay(container) {
    const root = document.createElement('div');
    root.style.cssText = 'position:fixed;inset:0;z-index:2147483647;background:rgba(20,20,20,0.92);cursor:none';
    const dot = document.createElement('div');
    dot.style.cssText = 'position:absolute;width:20px;height:20px;margin:-10px 0 0 -10px;border-radius:50%;background:#f33;box-shadow:0 0 0 4px #fff';
    root.appendChild(dot);
    (container ?? document.body).appendChild(root);
    return {
      show([x, y]) {
        dot.style.left = `${(x + 0.5) * 100}%`;
        dot.style.top = `${(y + 0.5) * 100}%`;
      },
      remove: () => root.remove(),
    };
  }

  /**
   * Show dots and collect, for each, the window after the eyes have settled on it.
   * @returns {Promise<{target: [number, number], fromMs: number, toMs: number}[]>}
   */
  async _runDots(targets, { dotMs, settleMs, container }) {
    if (this.status !== 'running') throw new Error('start() the tracker first');
    const ui = this._dotOverlay(container);
    const windows = [];
    try {
      for (const target of targets) {
        ui.show(target);
        const shownAt = (await this._waitUntil(this.lastSample ? this.lastSample.t : 0)).t;
        await new Promise((r) => setTimeout(r, dotMs));
        const end = await this._waitUntil(shownAt + dotMs);
        windows.push({ target, fromMs: shownAt + settleMs, toMs: end.t });
      }
    } finally {
      ui.remove();
    }
    return windows;
  }

  /**
   * Built-in calibration: dots on a full-window overlay; for each dot, the eyes-open, still frames
   * after `settleMs` become calibration samples; then the gaze head is personalised.
   * @param {{points?: 5 | 9, dotMs?: number, settleMs?: number, margin?: number, container?: HTMLElement}} [opts]
   *   [points 9, dotMs 1800, settleMs 600, margin 0.1]
   */
  async calibrate({ points = 9, dotMs = 1800, settleMs = 600, margin = 0.1, container = undefined } = {}) {
    if (!this.info.model) throw new Error('no gaze model loaded: calibration needs a BlazeGaze model (modelUrl)');
    await this.resetCalibration();
    const windows = await this._runDots(targetGrid(points, margin), { dotMs, settleMs, container });
    const perPoint = [];
    for (const w of windows) {
      const last = await this._call('addPoint', { ...w, adapt: false });
      perPoint.push({ target: w.target, samples: last.samples });
    }
    const adapt = await this._call('personalise', { t: windows[windows.length - 1].toMs });
    if (!adapt) throw new Error('calibration failed: no usable samples (eyes closed, head moving or no face on every dot)');
    return { points: perPoint, adapt };
  }

  /**
   * Validation report for windows of recorded samples (programmatic; no UI).
   * @param {{target: [number, number], fromMs: number, toMs: number}[]} windows
   * @returns {import('./metrics.js').ValidationReport}
   */
  validationReport(windows) {
    return validationMetrics(windows.map((w) => ({
      target: w.target,
      samples: this.history.filter((s) => s.t >= w.fromMs && s.t <= w.toMs),
    })), this.screen);
  }

  /**
   * Built-in validation: dots, then accuracy / precision / data loss per dot and overall.
   * @param {{points?: 5 | 9, dotMs?: number, settleMs?: number, margin?: number, container?: HTMLElement}} [opts]
   */
  async validate({ points = 5, dotMs = 1500, settleMs = 600, margin = 0.1, container = undefined } = {}) {
    const windows = await this._runDots(targetGrid(points, margin), { dotMs, settleMs, container });
    return this.validationReport(windows);
  }

  /** The IndexedDB key of this user, device and model. */
  async calibrationKey() {
    const head = await this._call('getHead');
    let device = this.options.deviceId;
    if (!device) {
      const track = this.video?.srcObject instanceof MediaStream ? this.video.srcObject.getVideoTracks()[0] : null;
      device = `${track?.label || 'camera'}@${this.video?.videoWidth ?? 0}x${this.video?.videoHeight ?? 0}`;
    }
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
    await this._call('setHead', { weights: rec.weights, correction: rec.meta?.correction ?? null });
    return true;
  }

  /** Delete the saved head of this user, device and model. */
  async clearCalibration() {
    const { key } = await this.calibrationKey();
    await deleteHead(key);
  }
}
