// Web Worker entry: runs the geometry core (FrameGeometry) off the main thread.
//
// Messages in:
//   {type: 'init', intrinsics: {fx, fy, cx, cy, width, height}, faceGeometryUrl?, faceGeometry?, earThreshold?}
//   {type: 'process', id, landmarksPx: Float64Array(1434) | null, image?: {data, width, height, channels}, numFaces?}
//   {type: 'reset'}   forget the person's face-scale history
// Messages out:
//   {type: 'ready'} | {type: 'result', id, features} | {type: 'error', id, message}
// `features` is FrameFeatures with typed arrays (eyePatch, eyeFeatures, recon.landmarksCm) transferred.

import { Intrinsics } from './geometry/camera.js';
import { FaceModel, DEFAULT_FACE_GEOMETRY_URL } from './geometry/face_model.js';
import { FrameGeometry } from './geometry/frame.js';

/** @type {FrameGeometry | null} */
let geometry = null;

async function init(msg) {
  const i = msg.intrinsics;
  const intr = new Intrinsics(i.fx, i.fy, i.cx, i.cy, i.width, i.height);
  const faceModel = msg.faceGeometry
    ? FaceModel.fromJSON(msg.faceGeometry)
    : await FaceModel.load(msg.faceGeometryUrl ?? DEFAULT_FACE_GEOMETRY_URL);
  geometry = new FrameGeometry(intr, faceModel, msg.earThreshold);
}

self.onmessage = async (ev) => {
  const msg = ev.data;
  try {
    if (msg.type === 'init') {
      await init(msg);
      self.postMessage({ type: 'ready' });
    } else if (msg.type === 'reset') {
      geometry?.scale.reset();
    } else if (msg.type === 'process') {
      if (!geometry) throw new Error('geometry worker: send {type: "init"} first');
      const f = geometry.process(msg.landmarksPx, msg.image ?? null, msg.numFaces ?? null);
      const transfer = [];
      if (f.eyePatch) transfer.push(f.eyePatch.buffer);
      if (f.eyeFeatures) transfer.push(f.eyeFeatures.buffer);
      if (f.recon) transfer.push(f.recon.landmarksCm.buffer);
      self.postMessage({ type: 'result', id: msg.id, features: f }, transfer);
    } else {
      throw new Error(`geometry worker: unknown message type ${msg.type}`);
    }
  } catch (err) {
    self.postMessage({ type: 'error', id: msg.id, message: String(err?.message ?? err) });
  }
};
