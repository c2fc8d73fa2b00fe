// The attention face mesh of the CPU landmark path: MediaPipe's face_landmark_with_attention.tflite
// (TF.js graph model facemesh-attention) on a 192 x 192 crop of the region of interest in [0, 1],
// and the post-processing of MediaPipe's modules/face_landmark/face_landmark_cpu.pbtxt: face
// presence = sigmoid(flag logit) >= 0.5 (the TF.js conversion ends in that sigmoid already); the six landmark outputs merged into 478 landmarks
// (refinement.js); landmarks mapped from the crop back to the frame (LandmarkProjectionCalculator:
// rotation about the region's centre, z scaled like x).

import { NUM_LANDMARKS } from '../landmark_ids.js';
import { REFINEMENTS } from './refinement.js';
import { regionToImageAffine, roiToPixels } from './roi.js';
import { cropToTensor } from './warp.js';

export const MESH_INPUT = 192;
/** ThresholdingCalculator on the sigmoid face flag (min_tracking_confidence of FaceMesh). */
export const MESH_PRESENCE_THRESHOLD = 0.5;

/**
 * @typedef {import('../geometry/eye_patch.js').RGBImage} RGBImage
 * @typedef {import('./roi.js').Roi} Roi
 * @typedef {Object} MeshOutputs  raw model outputs, flattened (model-input pixels)
 * @property {ArrayLike<number>} mesh  468 x 3
 * @property {ArrayLike<number>} lips  80 x 2
 * @property {ArrayLike<number>} leftEye  71 x 2 (MediaPipe's left: the image's left)
 * @property {ArrayLike<number>} rightEye  71 x 2
 * @property {ArrayLike<number>} leftIris  5 x 2
 * @property {ArrayLike<number>} rightIris  5 x 2
 * @property {ArrayLike<number>} faceFlag  [presence]: the sigmoid of the face-flag logit, in [0, 1]
 */

/**
 * The mesh model's input for a region of the frame.
 * @param {RGBImage} image
 * @param {Roi} roi
 * @param {Float32Array} [out]  reused 192*192*3 buffer
 * @returns {Float32Array}
 */
export function meshInput(image, roi, out) {
  const affine = regionToImageAffine(roiToPixels(roi, image.width, image.height), MESH_INPUT, MESH_INPUT);
  return cropToTensor(image, affine, MESH_INPUT, MESH_INPUT, { border: 'replicate', scale: 1 / 255, offset: 0, out });
}


/**
 * 478 landmarks normalised to the crop (x, y in [0, 1] of the model input, z / 192), refined.
 * @param {MeshOutputs} raw
 * @returns {Float64Array}  478 x 3
 */
export function refineLandmarks(raw) {
  const out = new Float64Array(NUM_LANDMARKS * 3);
  for (const r of REFINEMENTS) {
    const src = raw[r.name];
    const dims = src.length / r.indexes.length;
    if (!Number.isInteger(dims) || dims < 2) throw new RangeError(`mesh output ${r.name}: ${src.length} values for ${r.indexes.length} landmarks`);
    for (let i = 0; i < r.indexes.length; i++) {
      const j = r.indexes[i];
      out[3 * j] = src[dims * i] / MESH_INPUT;
      out[3 * j + 1] = src[dims * i + 1] / MESH_INPUT;
      if (r.z === 'copy') out[3 * j + 2] = src[dims * i + 2] / MESH_INPUT;
    }
    if (r.z === 'average') {
      let sum = 0;
      for (const k of r.averageOf) sum += out[3 * k + 2];
      const z = sum / r.averageOf.length;
      for (const j of r.indexes) out[3 * j + 2] = z;
    }
  }
  return out;
}

/**
 * Map crop-normalised landmarks into the frame: normalised (x, y in [0, 1] of the frame, z as
 * MediaPipe's, relative to the frame width) and in pixels (u, v, z * width).
 * @param {Float64Array} crop  478 x 3 from refineLandmarks
 * @param {Roi} roi
 * @param {number} width @param {number} height  frame size (px)
 * @returns {{norm: Float64Array, px: Float64Array}}
 */
export function projectLandmarks(crop, roi, width, height) {
  const cos = Math.cos(roi.rotation), sin = Math.sin(roi.rotation);
  const norm = new Float64Array(crop.length);
  const px = new Float64Array(crop.length);
  for (let i = 0; i < crop.length; i += 3) {
    const x = crop[i] - 0.5, y = crop[i + 1] - 0.5;
    const nx = (cos * x - sin * y) * roi.width + roi.xCenter;
    const ny = (sin * x + cos * y) * roi.height + roi.yCenter;
    const nz = crop[i + 2] * roi.width;
    norm[i] = nx;
    norm[i + 1] = ny;
    norm[i + 2] = nz;
    px[i] = nx * width;
    px[i + 1] = ny * height;
    px[i + 2] = nz * width;
  }
  return { norm, px };
}
