// Web Worker entry of the tracker: one Tracker (tracker/tracker.js: geometry, eye patch, BlazeGaze,
// personalisation, smoothing, fixations) off the main thread, served on the one worker protocol
// (rpc.js). The landmarks come from the page's landmark stage (tracker/landmark_stage.js).
//
// Requests (type {fields} -> result); the types are the Tracker's method names:
//   init {modelUrl | null, backend, wasmBase, faceGeometryUrl, screen, tracker}  -> {backend, model}
//   configure {intrinsics}
//   process {t, landmarksPx, numFaces, bitmap?: ImageBitmap, pixels?: {data, width, height}, features?: boolean}
//     -> TrackerResult {sample, events, features, timings} (features' buffers transferred back)
//     The frame comes either as an ImageBitmap (a main-thread landmark stage; it is closed here) or as
//     RGBA pixels (a landmark worker that already read them).
//   addCalibrationPoint {target, fromMs, toMs, adapt?} | addClick {target, t} | personalise {t} | resetCalibration
//   getHead -> {weights, personalised, correction, card} | setHead {weights, correction} | memory -> tf.memory() | dispose

import * as tf from '@tensorflow/tfjs';
import { FaceModel } from './geometry/face_model.js';
import { Screen } from './geometry/screen.js';
import { serveRpc, withTransfer } from './rpc.js';
import { startTfjsBackend } from './tfjs_backend.js';
import { GazeModel } from './tracker/gaze_model.js';
import { resultTransfer } from './tracker/result.js';
import { Tracker } from './tracker/tracker.js';

/** @type {Tracker | null} */
let tracker = null;
/** @type {OffscreenCanvas | null} */
let canvas = null;
/** @type {OffscreenCanvasRenderingContext2D | null} */
let ctx = null;

async function init(m) {
  await startTfjsBackend(tf, m.backend, m.wasmBase);
  const faceModel = await FaceModel.load(m.faceGeometryUrl);
  const model = m.modelUrl ? await GazeModel.load(tf, { baseUrl: m.modelUrl }) : null;
  tracker = new Tracker(faceModel, new Screen(m.screen), model, m.tracker ?? {});
  return {
    backend: tf.getBackend(),
    model: model ? { name: model.card.name, testFixture: Boolean(model.card.test_fixture), embeddingDim: model.card.embedding_dim } : null,
  };
}

/** Pixels of an ImageBitmap (RGBA), drawn on a reused OffscreenCanvas. */
function bitmapPixels(bitmap) {
  if (!canvas || canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
    canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    ctx = canvas.getContext('2d', { willReadFrequently: true });
  }
  const c = /** @type {OffscreenCanvasRenderingContext2D} */ (ctx);
  c.drawImage(bitmap, 0, 0);
  const img = c.getImageData(0, 0, canvas.width, canvas.height);
  return { data: img.data, width: img.width, height: img.height, channels: 4 };
}

function need() {
  if (!tracker) throw new Error('tracker worker: send init first');
  return tracker;
}

/** The frame's image: from the bitmap (closed here, also on error) or the pixels; null without either. */
function frameImage(m) {
  if (m.bitmap) {
    try {
      return bitmapPixels(m.bitmap);
    } finally {
      m.bitmap.close();
    }
  }
  if (m.pixels) return { data: m.pixels.data, width: m.pixels.width, height: m.pixels.height, channels: 4 };
  return null;
}

serveRpc(self, {
  init,
  configure: (m) => need().configure(m.intrinsics),
  process: (m) => {
    const image = frameImage(m); // first: the bitmap is closed even when the worker is not ready
    const result = need().process(m.t, m.landmarksPx, image, m.numFaces, { features: Boolean(m.features) });
    return withTransfer(result, resultTransfer(result));
  },
  addCalibrationPoint: (m) => need().addCalibrationPoint(m.target, m.fromMs, m.toMs, m.adapt ?? true),
  addClick: (m) => need().addClick(m.target, m.t),
  personalise: (m) => need().personalise(m.t),
  resetCalibration: () => need().resetCalibration(),
  getHead: () => {
    const model = need().requireModel();
    return { weights: model.getHeadWeights(), personalised: model.personalised, correction: model.correction, card: { name: model.card.name } };
  },
  setHead: (m) => need().requireModel().setHeadWeights(m.weights, true, m.correction ?? null),
  memory: () => ({ ...tf.memory() }),
  dispose: () => {
    tracker?.dispose();
    tracker = null;
    tf.disposeVariables();
    return { numTensors: tf.memory().numTensors };
  },
});
