// WebEyeTrack's options: every default in one place, and the one function that resolves and checks
// what a page passes to WebEyeTrack.create().

import { DEFAULT_CAMERA_OFFSET_CM, DEFAULT_HFOV_DEG, DEFAULT_SCREEN_HEIGHT_CM, DEFAULT_SCREEN_WIDTH_CM } from '../constants.js';
import { DEFAULT_FACE_GEOMETRY_URL } from '../geometry/face_model.js';
import { Screen } from '../geometry/screen.js';
import { ASSET_LAYOUT, assetUrls } from '../assets.js';
import { DEFAULT_FACE_MESH_BASE } from '../landmarks.js';
import { LANDMARK_CHOICES } from './landmark_stage.js';
import { checkMeshThreads, MESH_RUNTIMES } from '../landmarks/cpu_landmarker.js';

/**
 * @typedef {Object} TrackerOptions  every field optional; defaults in brackets
 * @property {string | URL | null} [assetBase=null]  one URL prefix for every asset below (the package's
 *   web/dist/ layout, assets.js ASSET_LAYOUT); an asset option given explicitly still wins. null: the
 *   routes of `webeyetrack serve` below
 * @property {string | null} [modelUrl='/models/blazegaze/']  BlazeGaze export directory (model_card.json,
 *   encoder/, head/); null runs without a model: faces are tracked, gaze stays 'uncalibrated'
 * @property {string} [workerUrl='/static/tracker_worker.js']  the bundled tracker worker
 * @property {import('./landmark_stage.js').LandmarkChoice} [landmarks='auto']  where and how face landmarks run
 *   ('face_mesh': @mediapipe/face_mesh on the main thread; 'cpu': the CPU landmark worker; 'auto': the best here)
 * @property {string} [faceMeshBase='/vendor/face_mesh/']  @mediapipe/face_mesh files ('face_mesh')
 * @property {string} [landmarkWorkerUrl='/static/landmark_worker.js']  the bundled CPU landmark worker ('cpu')
 * @property {string} [landmarkModelBase='/assets/landmarks/']  the CPU path's detector and mesh models ('cpu')
 * @property {string} [faceGeometryUrl='/assets/face_geometry.json']  canonical face
 * @property {string} [tfjsWasmBase='/vendor/tfjs-backend-wasm/']  TF.js wasm binaries
 * @property {string} [ortBase='/vendor/onnxruntime-web/']  onnxruntime-web's module and wasm: the CPU path's mesh ('cpu')
 * @property {'auto' | 'onnx' | 'tfjs'} [meshRuntime='auto']  where the CPU path's mesh runs: onnxruntime-web
 *   (about 40 % faster), TF.js, or onnxruntime-web with TF.js when it cannot start ('cpu')
 * @property {'auto' | number} [meshThreads='auto']  onnxruntime-web threads of that mesh; more than 1 needs a
 *   cross-origin isolated page (COOP/COEP, which `webeyetrack serve` sends by default); 'auto': 2 there
 *   with 4+ logical cores, else 1 ('cpu'; chooseMeshThreads says why)
 * @property {'wasm' | 'webgl' | 'cpu'} [backend='wasm']  TF.js backend in the worker (wasm is fastest headless)
 * @property {{widthCm?: number, heightCm?: number, widthPx?: number, heightPx?: number, cameraOffsetCm?: number}} [screen]
 *   [34 x 19 cm, window.screen.width x height px (CSS px), camera 1 cm above the top edge]
 * @property {MediaTrackConstraints} [camera={width: 640, height: 480, facingMode: 'user'}]  getUserMedia video constraints
 * @property {number | null} [focalPx=null]  camera focal length in px; null: from hfovDeg
 * @property {number} [hfovDeg=60]  assumed horizontal field of view when focalPx is null
 * @property {import('./one_euro.js').OneEuroOptions | false} [smoothing]  One Euro [minCutoffHz 1, beta 3, dCutoffHz 1, resetAfterMs 250]; false: off
 * @property {import('./fixation.js').FixationOptions} [fixation]  I-VT [30 deg/s, minDurationMs 60, maxGapMs 75]
 * @property {import('./calibration.js').CalibrationOptions} [calibration]  sample collection [bufferMs 10000, maxBufferFrames 3000, maxHeadSpeedCmS 6,
 *   maxHeadRotDegS 25, maxSamplesPerPoint 10, clickWindowMs 500, clickTtlMs 60000, clickCap 20, maxPoints 64,
 *   maxIrisDeviation 0.06]
 * @property {boolean} [clickstream=false]  clicks on the page add calibration points (with time-to-live and cap)
 * @property {number} [earThreshold=0.2]  eye aspect ratio below which an eye counts as closed
 * @property {boolean} [features=false]  every result carries the frame's features (landmarks, pose, eye patch; onResult)
 * @property {string} [userId='default']  IndexedDB key part for saveCalibration()
 * @property {string | null} [deviceId=null]  IndexedDB key part; null: the camera's label and resolution
 * @property {number} [historyMs=120000]  GazeSamples kept for validationReport(), by age...
 * @property {number} [historyMax=10000]  ...and at most this many
 * @property {number} [statsWindow=120]  frames over which lastTimings' latency p50 / p95 are taken
 * @property {boolean | 'adaptive' | null} [holdInput=null]  the frame loop's holdInput (frame_loop.js): hold the
 *   newest frame offered while landmarks run; null: 'adaptive' for the CPU (worker) landmark path, false on the main thread
 */

export const TRACKER_DEFAULTS = Object.freeze({
  assetBase: null,
  modelUrl: '/models/blazegaze/',
  workerUrl: '/static/tracker_worker.js',
  landmarks: 'auto',
  faceMeshBase: DEFAULT_FACE_MESH_BASE,
  landmarkWorkerUrl: '/static/landmark_worker.js',
  landmarkModelBase: '/assets/landmarks/',
  faceGeometryUrl: DEFAULT_FACE_GEOMETRY_URL,
  tfjsWasmBase: '/vendor/tfjs-backend-wasm/',
  ortBase: '/vendor/onnxruntime-web/',
  meshRuntime: 'auto',
  meshThreads: 'auto',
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
  features: false,
  userId: 'default',
  deviceId: null,
  historyMs: 120000,
  historyMax: 10000,
  statsWindow: 120,
  holdInput: null,
});

/**
 * Defaults filled in and checked; throws RangeError on a bad value.
 * @param {TrackerOptions} options
 * @param {{width?: number, height?: number}} [display]  the screen in CSS px [window.screen]
 * @returns {Required<TrackerOptions>}
 */
export function resolveOptions(options = {}, display = globalThis.screen) {
  const known = new Set(Object.keys(TRACKER_DEFAULTS));
  for (const k of Object.keys(options)) if (!known.has(k)) throw new RangeError(`unknown option ${k} (known: ${[...known].join(', ')})`);
  const opts = /** @type {any} */ ({ ...TRACKER_DEFAULTS });
  for (const [k, v] of Object.entries(options)) if (v !== undefined) opts[k] = v;
  if (opts.assetBase !== null) {
    const urls = assetUrls(opts.assetBase);
    for (const k of Object.keys(ASSET_LAYOUT)) if (options[k] === undefined) opts[k] = urls[k];
    opts.assetBase = urls.workerUrl.slice(0, -ASSET_LAYOUT.workerUrl.length);
  }
  if (!['wasm', 'webgl', 'cpu'].includes(opts.backend)) throw new RangeError(`backend must be wasm, webgl or cpu, got ${opts.backend}`);
  if (!LANDMARK_CHOICES.includes(opts.landmarks)) throw new RangeError(`landmarks must be one of ${LANDMARK_CHOICES.join(', ')}, got ${opts.landmarks}`);
  if (!MESH_RUNTIMES.includes(opts.meshRuntime)) throw new RangeError(`meshRuntime must be one of ${MESH_RUNTIMES.join(', ')}, got ${opts.meshRuntime}`);
  checkMeshThreads(opts.meshThreads);
  if (![null, true, false, 'adaptive'].includes(opts.holdInput)) throw new RangeError(`holdInput must be true, false, 'adaptive' or null, got ${opts.holdInput}`);
  for (const k of ['historyMax', 'statsWindow']) if (!(Number.isInteger(opts[k]) && opts[k] >= 1)) throw new RangeError(`${k} must be an integer >= 1, got ${opts[k]}`);
  opts.screen = {
    widthCm: DEFAULT_SCREEN_WIDTH_CM, heightCm: DEFAULT_SCREEN_HEIGHT_CM, cameraOffsetCm: DEFAULT_CAMERA_OFFSET_CM,
    widthPx: display?.width || 1920, heightPx: display?.height || 1080, ...opts.screen,
  };
  new Screen(opts.screen); // validates
  return opts;
}
