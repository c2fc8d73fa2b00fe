// Face landmarks behind one small interface (browser twin of webeyetrack/landmarks.py).
//
//   const lm = await createFaceLandmarker({ assetBase: '/vendor/face_mesh/' });
//   const r = await lm.detect(videoElement);   // {facePresent, landmarksPx, numFaces, width, height}
//   lm.close();
//
// Default backend: npm @mediapipe/face_mesh 0.4.1633559619 with refineLandmarks (478 points), whose
// wasm and models are loaded from `assetBase` (served by `webeyetrack serve` from node_modules).
// Optional backend: @mediapipe/tasks-vision FaceLandmarker, used when the deployer gives a `.task`
// model URL (`taskModelUrl`); its wasm comes from `tasksWasmBase` (default /vendor/tasks-vision/).
// Landmarks are returned in pixels: (u, v, z * width), see webeyetrack/__init__.py.

// face_mesh.js is a Closure script; bundlers wrap it as CommonJS and it exports `FaceMesh` onto
// module.exports (loaded as a plain <script> it defines globalThis.FaceMesh instead).
import * as faceMeshModule from '@mediapipe/face_mesh';
import { imageSize, largestFaceToPixels } from './landmark_result.js';

export { imageSize, largestFaceToPixels };

/**
 * @typedef {HTMLVideoElement | HTMLImageElement | HTMLCanvasElement | ImageBitmap | OffscreenCanvas} ImageSource
 *
 * @typedef {Object} LandmarkResult
 * @property {boolean} facePresent  a face was found
 * @property {Float64Array | null} landmarksPx  478*3 values, row-major (u, v, z*width) in pixels; null without a face
 * @property {number} numFaces  how many faces MediaPipe found (the largest one is returned)
 * @property {number} width  image width in pixels
 * @property {number} height  image height in pixels
 *
 * @typedef {Object} FaceLandmarkerOptions
 * @property {string} [assetBase='/vendor/face_mesh/']  URL prefix of @mediapipe/face_mesh's files
 * @property {number} [maxFaces=4]  faces MediaPipe looks for (the largest is returned, all are counted)
 * @property {number} [minDetectionConfidence=0.5]
 * @property {number} [minTrackingConfidence=0.5]
 * @property {string | null} [taskModelUrl=null]  a `face_landmarker.task` URL: switches to tasks-vision
 * @property {string} [tasksWasmBase='/vendor/tasks-vision/']  URL prefix of tasks-vision's wasm files
 * @property {'CPU' | 'GPU'} [delegate='CPU']  tasks-vision delegate
 *
 * @typedef {Object} FaceLandmarker
 * @property {(image: ImageSource) => Promise<LandmarkResult>} detect  landmarks of the largest face
 * @property {() => void} close  free MediaPipe's resources; detect() fails afterwards
 * @property {'face_mesh' | 'tasks-vision'} backend
 */

/** Default URL prefixes (the routes of `webeyetrack serve`). */
export const DEFAULT_FACE_MESH_BASE = '/vendor/face_mesh/';
export const DEFAULT_TASKS_WASM_BASE = '/vendor/tasks-vision/';

/**
 * Create a face landmarker (async: downloads and compiles MediaPipe's wasm and models).
 * @param {FaceLandmarkerOptions} [options]
 * @returns {Promise<FaceLandmarker>}
 */
export async function createFaceLandmarker(options = {}) {
  const opts = {
    assetBase: DEFAULT_FACE_MESH_BASE,
    maxFaces: 4,
    minDetectionConfidence: 0.5,
    minTrackingConfidence: 0.5,
    taskModelUrl: null,
    tasksWasmBase: DEFAULT_TASKS_WASM_BASE,
    delegate: 'CPU',
  };
  for (const [key, value] of Object.entries(options)) if (value !== undefined) opts[key] = value;
  if (!Number.isInteger(opts.maxFaces) || opts.maxFaces < 1) {
    throw new RangeError(`maxFaces must be a positive integer, got ${opts.maxFaces}`);
  }
  return opts.taskModelUrl ? createTasksVisionLandmarker(opts) : createFaceMeshLandmarker(opts);
}

function withSlash(base) {
  return base.endsWith('/') ? base : `${base}/`;
}

/** @returns {Promise<FaceLandmarker>} */
async function createFaceMeshLandmarker(opts) {
  const FaceMesh = /** @type {any} */ (faceMeshModule).FaceMesh ?? /** @type {any} */ (globalThis).FaceMesh;
  if (typeof FaceMesh !== 'function') {
    throw new Error('@mediapipe/face_mesh did not load (FaceMesh is missing)');
  }
  const base = withSlash(opts.assetBase);
  const mesh = new FaceMesh({ locateFile: (file) => base + file });
  mesh.setOptions({
    maxNumFaces: opts.maxFaces,
    refineLandmarks: true,
    minDetectionConfidence: opts.minDetectionConfidence,
    minTrackingConfidence: opts.minTrackingConfidence,
    selfieMode: false,
  });
  /** @type {any} */
  let lastResults = null;
  mesh.onResults((results) => {
    lastResults = results;
  });
  await mesh.initialize();
  let closed = false;
  // MediaPipe solutions process one frame at a time; queue calls so results never interleave.
  let queue = Promise.resolve();

  /** @param {ImageSource} image */
  async function detectOne(image) {
    if (closed) throw new Error('FaceLandmarker is closed');
    const { width, height } = imageSize(image);
    if (!width || !height) throw new Error('image has no pixels yet (video not playing?)');
    lastResults = null;
    await mesh.send({ image });
    if (!lastResults) throw new Error('MediaPipe returned no results for this frame');
    return largestFaceToPixels(lastResults.multiFaceLandmarks, width, height);
  }

  return {
    backend: 'face_mesh',
    detect(image) {
      const run = queue.then(() => detectOne(image));
      queue = run.catch(() => {});
      return run;
    },
    close() {
      if (closed) return;
      closed = true;
      mesh.close();
    },
  };
}

/** @returns {Promise<FaceLandmarker>} */
async function createTasksVisionLandmarker(opts) {
  // Loaded lazily (a separate chunk) so that deployments without a .task model never fetch it.
  const { FilesetResolver, FaceLandmarker } = await import('@mediapipe/tasks-vision');
  const fileset = await FilesetResolver.forVisionTasks(withSlash(opts.tasksWasmBase).replace(/\/$/, ''));
  let landmarker;
  try {
    landmarker = await FaceLandmarker.createFromOptions(fileset, {
      baseOptions: { modelAssetPath: opts.taskModelUrl, delegate: opts.delegate },
      runningMode: 'VIDEO',
      numFaces: opts.maxFaces,
      minFaceDetectionConfidence: opts.minDetectionConfidence,
      minTrackingConfidence: opts.minTrackingConfidence,
    });
  } catch (err) {
    throw new Error(`tasks-vision FaceLandmarker could not load the model ${opts.taskModelUrl}: ${err?.message ?? err}`, {
      cause: err,
    });
  }
  let closed = false;
  let lastTs = -1;
  return {
    backend: 'tasks-vision',
    async detect(image) {
      if (closed) throw new Error('FaceLandmarker is closed');
      const { width, height } = imageSize(image);
      if (!width || !height) throw new Error('image has no pixels yet (video not playing?)');
      // VIDEO mode needs strictly increasing timestamps (ms).
      const ts = Math.max(performance.now(), lastTs + 1);
      lastTs = ts;
      const res = landmarker.detectForVideo(image, ts);
      return largestFaceToPixels(res.faceLandmarks, width, height);
    },
    close() {
      if (closed) return;
      closed = true;
      landmarker.close();
    },
  };
}
