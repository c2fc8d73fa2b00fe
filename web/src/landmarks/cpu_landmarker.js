// The CPU landmark path: MediaPipe's face mesh pipeline (short-range detector -> region of
// interest -> attention mesh with iris refinement -> region for the next frame) on wasm, so that
// it runs in a Web Worker without WebGL, with the same models and the same pre- and
// post-processing as Python's mediapipe FaceMesh (webeyetrack/landmarks.py).
//
// Runtimes: the detector (run only while no face is tracked) on TF.js's wasm backend; the mesh,
// run on every frame, on onnxruntime-web (`facemesh-attention.onnx`, written by `webeyetrack
// build-assets` from the same TF.js model, webeyetrack/landmark_onnx.py) or on TF.js
// (`meshRuntime`). onnxruntime runs the mesh's ~890 small ops without TF.js's per-kernel
// overhead: about 40 % less time per frame here (docs/tracker/landmarks_onnx.md).
//
//   const lm = await createCpuFaceLandmarker({ tf, modelBase: '/assets/landmarks/' });
//   const r = await lm.detect({ data, width, height });   // RGBA or RGB bytes; LandmarkResult + timings
//   lm.reset();                                     // forget the tracked face (next frame detects)
//   lm.close();
//
// Tracking (FaceMesh with static_image_mode=False): the detector runs only while no face is
// tracked; afterwards each frame's mesh looks where the previous frame's landmarks were, and the
// face is lost when the mesh's face flag falls below 0.5. `staticImageMode` runs the detector on
// every call (FaceMesh static_image_mode=True, as the training data and golden vectors use).

import { projectDetection, decodeDetections, detectorInput, weightedNms, DETECTOR_INPUT, DETECTOR_SCORE_THRESHOLD } from './detector.js';
import { meshInput, MESH_INPUT, MESH_PRESENCE_THRESHOLD, projectLandmarks, refineLandmarks } from './mesh.js';
import { installFastGather } from './fast_gather.js';
import { loadFolded } from './graph_fold.js';
import { DETECTION_ROTATION_KEYPOINTS, roiFromBox, roiFromLandmarks, rotationFromKeypoints } from './roi.js';
import { DEFAULT_ORT_BASE, importOrt } from '../tracker/onnx_encoder.js';

/** File names of the two models under `modelBase` (fetched by `webeyetrack build-assets`). */
export const DETECTOR_MODEL_FILE = 'facemesh-detection-short.json';
export const MESH_MODEL_FILE = 'facemesh-attention.json';
/** The same mesh as ONNX (webeyetrack/landmark_onnx.py): inputs and outputs named `<TF.js node>:0`. */
export const MESH_ONNX_FILE = 'facemesh-attention.onnx';
export const MESH_RUNTIMES = Object.freeze(['auto', 'onnx', 'tfjs']);

export const DEFAULT_LANDMARK_MODEL_BASE = '/assets/landmarks/';

/**
 * Output node of the attention mesh graph model for each raw output (identified against
 * Python's FaceMesh on the golden images; see web/test/unit/landmarks_cpu.test.js).
 */
export const MESH_OUTPUT_NODES = Object.freeze({
  faceFlag: 'Identity',
  mesh: 'Identity_4',
  lips: 'Identity_3',
  leftEye: 'Identity_1',
  rightEye: 'Identity_5',
  leftIris: 'Identity_2',
  rightIris: 'Identity_6',
});

/** Throws a RangeError unless ``value`` is a meshThreads option: 'auto' or an integer 1-8. */
export function checkMeshThreads(value) {
  if (!(value === 'auto' || (Number.isInteger(value) && value >= 1 && value <= 8))) throw new RangeError(`meshThreads must be 'auto' or an integer 1-8, got ${JSON.stringify(value)}`);
}

/** Logical cores from which `meshThreads: 'auto'` gives the mesh a second onnxruntime thread. */
export const MESH_TWO_THREADS_MIN_CORES = 4;

/**
 * How many onnxruntime-web threads the mesh gets. Threads need cross-origin isolation
 * (SharedArrayBuffer); without it onnxruntime runs one whatever is asked. 'auto': two on a
 * cross-origin isolated page with at least MESH_TWO_THREADS_MIN_CORES logical cores, else one.
 * The page's main thread, the landmark worker and the tracker worker (BlazeGaze) are busy at once,
 * so a second mesh thread helps only where a core is free for it. Measured live on the 2-core
 * machine (docs/tracker/realtime.md, twenty-first session), two threads without spinning against
 * one: BlazeGaze slower in 8 of 8 paired sessions (pooled 10.4 vs 8.0 ms; 13.1 vs 8.2 against a
 * page without isolation), 2-3 fewer samples per second, landmarks level (24.9 vs 26.3 ms). (The
 * twentieth session had found two threads faster, 12.6-16.4 vs 19.4-27.4 ms, in runs where TF.js's
 * threaded wasm binary also ran on both arms.) 4+ cores are not measured here.
 * @param {{requested?: 'auto' | number, crossOriginIsolated?: boolean, hardwareConcurrency?: number}} o
 * @returns {{threads: number, reason: string}}
 */
export function chooseMeshThreads({ requested = 'auto', crossOriginIsolated = false, hardwareConcurrency = 1 }) {
  if (requested === 'auto') {
    if (!crossOriginIsolated) return { threads: 1, reason: 'auto: not cross-origin isolated, one thread' };
    const cores = Math.max(1, Math.floor(Number(hardwareConcurrency) || 1));
    return cores >= MESH_TWO_THREADS_MIN_CORES
      ? { threads: 2, reason: `auto: cross-origin isolated, ${cores} logical cores` }
      : { threads: 1, reason: `auto: cross-origin isolated, but ${cores} logical core${cores > 1 ? 's' : ''}: a second mesh thread would take BlazeGaze's core` };
  }
  checkMeshThreads(requested);
  if (requested > 1 && !crossOriginIsolated) return { threads: 1, reason: `requested ${requested}, but the page is not cross-origin isolated: 1 thread` };
  return { threads: requested, reason: 'requested' };
}

/**
 * @typedef {import('../geometry/eye_patch.js').RGBImage} RGBImage
 * @typedef {import('./roi.js').Roi} Roi
 * @typedef {Object} CpuLandmarkResult  a LandmarkResult (../landmarks.js) plus what this path did
 * @property {boolean} facePresent
 * @property {Float64Array | null} landmarksPx  478 x (u, v, z * width) pixels
 * @property {number} numFaces  faces the detector found when it ran; 1 while tracking; 0 without a face
 * @property {number} width @property {number} height
 * @property {boolean} detected  the detector ran for this frame
 * @property {number} presence  the mesh's face-presence score (0 without a face)
 * @property {Roi | null} roi  the region the mesh looked at
 * @property {{detectorMs: number, meshMs: number, totalMs: number}} timings
 *
 * @typedef {Object} CpuLandmarkerOptions
 * @property {any} tf  the caller's TF.js module (its backend is used as set, e.g. 'wasm')
 * @property {string} [modelBase='/assets/landmarks/']  URL prefix of the two graph models
 * @property {{detector: any, mesh?: any}} [ioHandlers]  tf.io handlers instead of URLs (tests, Node)
 * @property {'auto' | 'onnx' | 'tfjs'} [meshRuntime='auto']  where the mesh runs: 'onnx' on
 *   onnxruntime-web (an error if it cannot start), 'tfjs' on TF.js, 'auto' onnx and TF.js
 *   when onnxruntime-web or the ONNX file cannot be loaded (the reason in `meshRuntimeReason`)
 * @property {'auto' | number} [meshThreads='auto']  onnxruntime-web threads for the mesh (chooseMeshThreads);
 *   the chosen count and why in `meshThreads` / `meshThreadsReason`
 * @property {any} [ort]  the onnxruntime-web module (else imported from `ortBase`)
 * @property {string} [ortBase]  URL folder of onnxruntime-web's ort.wasm.min.mjs and its wasm
 * @property {string | Uint8Array} [onnxModel]  the ONNX mesh (URL or bytes) [modelBase + MESH_ONNX_FILE]
 * @property {boolean} [staticImageMode=false]  detect on every call instead of tracking
 * @property {number} [minDetectionConfidence=0.5]
 * @property {number} [minTrackingConfidence=0.5]  face-flag threshold while tracking
 */

/**
 * TF.js's wasm backend has no int32 MatMul; the attention mesh uses three (an index "repeat"
 * inside its bilinear-transform subgraph, with small integers). Rewrite each as
 * Cast(float) -> MatMul(float) -> Cast(int32) under the original node name, which is exact for
 * integers below 2^24.
 * @param {any} topology  graph-model modelTopology (mutated)
 * @returns {number}  nodes rewritten
 */
export function castIntMatMuls(topology) {
  const extra = [];
  let n = 0;
  for (const node of topology.node) {
    if (node.op !== 'MatMul' || node.attr?.T?.type !== 'DT_INT32') continue;
    const name = node.name;
    const casts = node.input.map((inp, i) => ({
      name: `${name}/wet_float_${i}`, op: 'Cast', input: [inp],
      attr: { Truncate: { b: false }, SrcT: { type: 'DT_INT32' }, DstT: { type: 'DT_FLOAT' } },
    }));
    extra.push(...casts, {
      name: `${name}/wet_float_matmul`, op: 'MatMul', input: casts.map((c) => c.name),
      attr: { ...node.attr, T: { type: 'DT_FLOAT' } },
    });
    node.op = 'Cast';
    node.input = [`${name}/wet_float_matmul`];
    node.attr = { Truncate: { b: false }, SrcT: { type: 'DT_FLOAT' }, DstT: { type: 'DT_INT32' } };
    n++;
  }
  topology.node.push(...extra);
  return n;
}


function withSlash(base) {
  return base.endsWith('/') ? base : `${base}/`;
}

/**
 * Load the two models and return a landmarker.
 * @param {CpuLandmarkerOptions} options
 */
export async function createCpuFaceLandmarker(options) {
  const { tf } = options;
  if (!tf) throw new TypeError('createCpuFaceLandmarker needs the TF.js module as options.tf');
  const opts = {
    modelBase: DEFAULT_LANDMARK_MODEL_BASE,
    staticImageMode: false,
    minDetectionConfidence: DETECTOR_SCORE_THRESHOLD,
    minTrackingConfidence: MESH_PRESENCE_THRESHOLD,
    meshRuntime: 'auto',
    meshThreads: 'auto',
    ...options,
  };
  const threadChoice = chooseMeshThreads({ requested: opts.meshThreads, crossOriginIsolated: Boolean(globalThis.crossOriginIsolated), hardwareConcurrency: globalThis.navigator?.hardwareConcurrency });
  if (!MESH_RUNTIMES.includes(opts.meshRuntime)) throw new RangeError(`meshRuntime must be one of ${MESH_RUNTIMES.join(', ')}, got ${JSON.stringify(opts.meshRuntime)}`);
  const base = withSlash(opts.modelBase);
  installFastGather(tf); // the mesh's bilinear sampling: row copies instead of the wasm Gather
  // Both models take a fixed input (batch 1): int32 MatMuls go through float (castIntMatMuls) and
  // shape-only subgraphs are folded into constants (graph_fold.js), before the model is built.
  const load = async (which, file, inputShape) => {
    const handler = opts.ioHandlers?.[which] ?? tf.io.http(base + file);
    try {
      const artifacts = await handler.load();
      castIntMatMuls(artifacts.modelTopology);
      return (await loadFolded(tf, artifacts, inputShape)).model;
    } catch (err) {
      throw new Error(`could not load the ${which} model ${opts.ioHandlers?.[which] ? '' : base + file}: ${err?.message ?? err} (run webeyetrack build-assets)`, { cause: err });
    }
  };
  const tfjsMesh = () => load('mesh', MESH_MODEL_FILE, [1, MESH_INPUT, MESH_INPUT, 3]);
  const onnxMesh = async () => {
    const ort = opts.ort ?? (await importOrt(opts.ortBase ?? DEFAULT_ORT_BASE));
    const src = opts.onnxModel ?? base + MESH_ONNX_FILE;
    let bytes = src;
    if (typeof src === 'string') {
      const res = await fetch(src);
      if (!res.ok) throw new Error(`${src}: HTTP ${res.status} (run webeyetrack build-assets)`);
      bytes = new Uint8Array(await res.arrayBuffer());
    }
    // process-wide in onnxruntime-web and read when its wasm starts: the mesh is its only user here
    ort.env.wasm.numThreads = threadChoice.threads;
    // no spinning: a thread waiting for work would otherwise keep a core busy that the tracker
    // worker needs (two spinning mesh threads kept both cores 95 % busy and made landmarks and
    // BlazeGaze slower than one thread; without spinning both were faster)
    const session = await ort.InferenceSession.create(bytes, {
      executionProviders: ['wasm'], graphOptimizationLevel: 'all',
      ...(threadChoice.threads > 1 ? { extra: { session: { intra_op: { allow_spinning: '0' } } } } : {}),
    });
    return new OnnxMesh(ort, session);
  };
  const detectorP = load('detector', DETECTOR_MODEL_FILE, [1, DETECTOR_INPUT, DETECTOR_INPUT, 3]);
  detectorP.catch(() => {}); // awaited below; a failure while the mesh loads is not unhandled
  let mesh;
  let reason;
  const dropDetector = () => detectorP.then((d) => d.dispose(), () => {});
  if (opts.meshRuntime === 'tfjs') {
    mesh = new TfjsMesh(tf, await tfjsMesh().catch(async (err) => { await dropDetector(); throw err; }));
    reason = 'requested';
  } else {
    try {
      mesh = await onnxMesh();
      reason = opts.meshRuntime === 'onnx' ? 'requested' : 'auto: onnxruntime-web started';
    } catch (err) {
      if (opts.meshRuntime === 'onnx') {
        await dropDetector();
        throw new Error(`meshRuntime "onnx": the ONNX mesh did not start: ${err?.message ?? err}`, { cause: err });
      }
      mesh = new TfjsMesh(tf, await tfjsMesh().catch(async (e) => { await dropDetector(); throw e; }));
      reason = `auto: onnxruntime-web did not start (${err?.message ?? err}); TF.js mesh`;
    }
  }
  let detector;
  try {
    detector = await detectorP;
  } catch (err) {
    mesh.dispose();
    throw err;
  }
  const threads = mesh.runtime === 'onnx' ? threadChoice : { threads: 1, reason: 'the TF.js mesh' };
  return new CpuFaceLandmarker(tf, detector, mesh, { ...opts, meshRuntimeReason: reason, meshThreads: threads.threads, meshThreadsReason: threads.reason });
}

/** The attention mesh on TF.js (a graph model with its shape subgraphs folded). */
class TfjsMesh {
  constructor(tf, model) {
    this.tf = tf;
    this.model = model;
    this.runtime = 'tfjs';
    this._nodes = Object.values(MESH_OUTPUT_NODES);
  }

  /** @param {Float32Array} input  [1, 192, 192, 3] @returns {Promise<ArrayLike<number>[]>} in MESH_OUTPUT_NODES order */
  async run(input) {
    const tf = this.tf;
    return tf.tidy(() => this.model.execute(tf.tensor4d(input, [1, MESH_INPUT, MESH_INPUT, 3]), this._nodes).map((t) => t.dataSync()));
  }

  dispose() {
    this.model.dispose();
  }
}

/** The attention mesh on onnxruntime-web (facemesh-attention.onnx). */
class OnnxMesh {
  constructor(ort, session) {
    this.ort = ort;
    this.session = session;
    this.runtime = 'onnx';
    this._input = session.inputNames[0];
    this._outputs = Object.values(MESH_OUTPUT_NODES).map((n) => `${n}:0`);
    const missing = this._outputs.filter((n) => !session.outputNames.includes(n));
    if (missing.length) throw new Error(`the ONNX mesh has no output ${missing.join(', ')} (outputs: ${session.outputNames.join(', ')})`);
  }

  /** @param {Float32Array} input  [1, 192, 192, 3] @returns {Promise<ArrayLike<number>[]>} in MESH_OUTPUT_NODES order */
  async run(input) {
    const out = await this.session.run({ [this._input]: new this.ort.Tensor('float32', input, [1, MESH_INPUT, MESH_INPUT, 3]) });
    return this._outputs.map((n) => out[n].data);
  }

  dispose() {
    this.session.release?.().catch?.(() => {});
  }
}

export class CpuFaceLandmarker {
  constructor(tf, detector, mesh, opts) {
    this.tf = tf;
    this.detector = detector;
    this.mesh = mesh;
    this.opts = opts;
    this.backend = 'cpu';
    /** where the mesh runs ('onnx' | 'tfjs') and why */
    this.meshRuntime = mesh.runtime;
    this.meshRuntimeReason = opts.meshRuntimeReason;
    /** onnxruntime threads the mesh runs on (1 on TF.js) and why */
    this.meshThreads = opts.meshThreads ?? 1;
    this.meshThreadsReason = opts.meshThreadsReason ?? '';
    /** @type {Promise<unknown>} calls run one after the other (the tracked region is state) */
    this._queue = Promise.resolve();
    /** @type {Roi | null} region for the next frame, from this frame's landmarks */
    this.tracked = null;
    this.closed = false;
    this._detIn = new Float32Array(DETECTOR_INPUT * DETECTOR_INPUT * 3);
    this._meshIn = new Float32Array(MESH_INPUT * MESH_INPUT * 3);
    this._meshKeys = Object.keys(MESH_OUTPUT_NODES);
  }

  /** Forget the tracked face: the next frame runs the detector. */
  reset() {
    this.tracked = null;
  }

  /**
   * Faces the detector finds in the frame, best first (normalised to the frame).
   * @param {RGBImage} image
   * @returns {import('./detector.js').Detection[]}
   */
  detectFaces(image) {
    const tf = this.tf;
    const { input, toImage } = detectorInput(image, this._detIn);
    const raw = tf.tidy(() => this.detector.execute(tf.tensor4d(input, [1, DETECTOR_INPUT, DETECTOR_INPUT, 3])).dataSync());
    return weightedNms(decodeDetections(raw, this.opts.minDetectionConfidence)).map((d) => projectDetection(d, toImage));
  }

  /**
   * Run the mesh on one region.
   * @param {RGBImage} image
   * @param {Roi} roi
   */
  async runMesh(image, roi) {
    const values = await this.mesh.run(meshInput(image, roi, this._meshIn));
    /** @type {any} */
    const raw = {};
    this._meshKeys.forEach((k, i) => {
      raw[k] = values[i];
    });
    const presence = raw.faceFlag[0];
    return { raw, presence };
  }

  /**
   * Landmarks of the tracked (or newly detected) face.
   * @param {RGBImage} image  RGBA (ImageData) or RGB bytes
   * @returns {Promise<CpuLandmarkResult>}
   */
  detect(image) {
    const run = this._queue.then(() => this._detect(image));
    this._queue = run.catch(() => {});
    return run;
  }

  /** @param {RGBImage} image @returns {Promise<CpuLandmarkResult>} */
  async _detect(image) {
    if (this.closed) throw new Error('FaceLandmarker is closed');
    const { width, height } = image;
    if (!width || !height) throw new Error('image has no pixels');
    const t0 = performance.now();
    let detectorMs = 0;
    let detected = false;
    let numFaces = 1;
    let roi = this.opts.staticImageMode ? null : this.tracked;
    if (!roi) {
      detected = true;
      const faces = this.detectFaces(image);
      detectorMs = performance.now() - t0;
      numFaces = faces.length;
      if (!faces.length) {
        this.tracked = null;
        return this._empty(width, height, detected, detectorMs, t0);
      }
      const d = faces[0];
      const [a, b] = DETECTION_ROTATION_KEYPOINTS;
      const rot = rotationFromKeypoints(d.keypoints[2 * a] * width, d.keypoints[2 * a + 1] * height, d.keypoints[2 * b] * width, d.keypoints[2 * b + 1] * height);
      roi = roiFromBox(d.box, rot, width, height);
    }
    const t1 = performance.now();
    const { raw, presence } = await this.runMesh(image, roi);
    if (this.closed) throw new Error('FaceLandmarker is closed');
    const meshMs = performance.now() - t1;
    if (presence < this.opts.minTrackingConfidence) {
      this.tracked = null;
      const r = this._empty(width, height, detected, detectorMs, t0);
      r.presence = presence;
      r.timings.meshMs = meshMs;
      return r;
    }
    const { norm, px } = projectLandmarks(refineLandmarks(raw), roi, width, height);
    this.tracked = this.opts.staticImageMode ? null : roiFromLandmarks(norm, width, height);
    return {
      facePresent: true, landmarksPx: px, numFaces: Math.max(numFaces, 1), width, height,
      detected, presence, roi, timings: { detectorMs, meshMs, totalMs: performance.now() - t0 },
    };
  }

  _empty(width, height, detected, detectorMs, t0) {
    return {
      facePresent: false, landmarksPx: null, numFaces: 0, width, height, detected, presence: 0, roi: null,
      timings: { detectorMs, meshMs: 0, totalMs: performance.now() - t0 },
    };
  }

  close() {
    if (this.closed) return;
    this.closed = true;
    this.detector.dispose();
    this.mesh.dispose();
  }
}
