// Web Worker entry of the tracker: TrackerCore (geometry, eye patch, BlazeGaze, personalisation,
// smoothing, fixations) off the main thread. The main thread (tracker/tracker.js) runs the face
// landmarks, because @mediapipe/face_mesh needs a DOM (it inserts <script> elements and a WebGL
// <canvas> with document.createElement) and cannot start in a worker.
//
// Requests {id, type, ...} are answered {id, ok: true, result} or {id, ok: false, error}:
//   init {modelUrl | null, backend, wasmBase, faceGeometryUrl, screen, core}  -> {backend, model}
//   configure {intrinsics}
//   frame {t, bitmap: ImageBitmap | null, landmarksPx, numFaces}              -> {sample, events, timings}
//   addPoint {target, fromMs, toMs} | click {target, t} | personalise {t} | reset
//   getHead -> weights | setHead {weights} | memory -> tf.memory() | dispose

import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { FaceModel } from './geometry/face_model.js';
import { Screen } from './geometry/screen.js';
import { TrackerCore } from './tracker/core.js';
import { GazeModel } from './tracker/gaze_model.js';

/** @type {TrackerCore | null} */
let core = null;
/** @type {OffscreenCanvas | null} */
let canvas = null;
/** @type {OffscreenCanvasRenderingContext2D | null} */
let ctx = null;

async function init(msg) {
  if (msg.backend === 'wasm') setWasmPaths(msg.wasmBase.endsWith('/') ? msg.wasmBase : `${msg.wasmBase}/`);
  if (!(await tf.setBackend(msg.backend))) throw new Error(`TF.js backend ${msg.backend} did not start`);
  await tf.ready();
  const faceModel = await FaceModel.load(msg.faceGeometryUrl);
  const model = msg.modelUrl ? await GazeModel.load(tf, { baseUrl: msg.modelUrl }) : null;
  core = new TrackerCore(faceModel, new Screen(msg.screen), model, msg.core ?? {});
  return {
    backend: tf.getBackend(),
    model: model ? { name: model.card.name, testFixture: Boolean(model.card.test_fixture), embeddingDim: model.card.embedding_dim } : null,
  };
}

/** Pixels of an ImageBitmap (RGBA), drawn on a reused OffscreenCanvas; the bitmap is closed. */
function pixels(bitmap) {
  if (!canvas || canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
    canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    ctx = canvas.getContext('2d', { willReadFrequently: true });
  }
  const c = /** @type {OffscreenCanvasRenderingContext2D} */ (ctx);
  c.drawImage(bitmap, 0, 0);
  bitmap.close();
  const img = c.getImageData(0, 0, canvas.width, canvas.height);
  return { data: img.data, width: img.width, height: img.height, channels: 4 };
}

function need() {
  if (!core) throw new Error('tracker worker: send init first');
  return core;
}

const handlers = {
  init,
  configure: (m) => need().configure(m.intrinsics),
  frame: (m) => {
    const c = need();
    const image = m.bitmap ? pixels(m.bitmap) : null;
    return c.process(m.t, m.landmarksPx, image, m.numFaces);
  },
  addPoint: (m) => need().addCalibrationPoint(m.target, m.fromMs, m.toMs, m.adapt ?? true),
  click: (m) => need().addClick(m.target, m.t),
  personalise: (m) => need().personalise(m.t),
  reset: () => need().resetCalibration(),
  getHead: () => {
    const model = need().requireModel();
    return { weights: model.getHeadWeights(), personalised: model.personalised, correction: model.correction, card: { name: model.card.name } };
  },
  setHead: (m) => need().requireModel().setHeadWeights(m.weights, true, m.correction ?? null),
  memory: () => ({ ...tf.memory() }),
  dispose: () => {
    core?.dispose();
    core = null;
    tf.disposeVariables();
    return { numTensors: tf.memory().numTensors };
  },
};

self.onmessage = async (ev) => {
  const msg = ev.data;
  try {
    const h = handlers[msg.type];
    if (!h) throw new Error(`tracker worker: unknown request ${msg.type}`);
    const result = await h(msg);
    self.postMessage({ id: msg.id, ok: true, result: result ?? null });
  } catch (err) {
    if (msg.bitmap) msg.bitmap.close?.();
    self.postMessage({ id: msg.id, ok: false, error: String(err?.message ?? err) });
  }
};
