// The one result of the tracker, for every frame: the GazeSample, the fixation events it ended or
// started, per-stage times, and, when asked for, the frame's features (landmarks, pose, eye state,
// eye patch) so that a page draws from results instead of re-running the geometry. Twin of
// webeyetrack/tracker/result.py (same fields, snake_case there); both are checked against
// tests/tracker/vectors/result_fields.json.

import { eyePatchCornersCm } from '../geometry/eye_patch.js';
import { landmarkBox, meanLuma } from '../image_stats.js';

/**
 * @typedef {Object} FrameTimings  per-stage time of one frame in the tracker, ms
 * @property {number} geometry  head pose + eye state (FrameGeometry without the patch)
 * @property {number} eyePatch  perspective warp of the eye patch
 * @property {number} model  BlazeGaze encoder + head (0 without a model)
 *
 * @typedef {Object} ResultFeatures  what the tracker measured on one frame
 * @property {'ok' | 'no_face' | 'too_small'} status  the geometry's status
 * @property {string} message  why, when status is not 'ok'
 * @property {number} numFaces
 * @property {'open' | 'closed' | null} eyeState
 * @property {[number, number] | null} ear  eye aspect ratios [right, left]
 * @property {Float64Array | null} landmarksPx  478*3 (u, v, z*width) px of the largest face
 * @property {number[] | null} R  head -> camera rotation, row-major (9)
 * @property {[number, number, number] | null} faceOriginCm  camera frame, cm
 * @property {number | null} distanceCm  camera to face origin
 * @property {number | null} faceWidthCm  the person's face width the pose used
 * @property {number[] | null} eyePatchCornersPx  the eye patch's corners in the image (TL, TR, BR, BL: u, v)
 * @property {Uint8Array | null} eyePatch  128 x 512 x 3 RGB, when the frame's pixels were given
 * @property {Float64Array | null} eyeFeatures  see EYE_FEATURE_NAMES
 * @property {number | null} faceLuma  mean luma (0-255) in the landmarks' box, when the pixels were given
 *
 * @typedef {Object} TrackerResult
 * @property {import('./sample.js').GazeSample} sample
 * @property {import('./fixation.js').FixationEvent[]} events
 * @property {ResultFeatures | null} features  null unless requested
 * @property {FrameTimings} timings
 */

/**
 * The features of one frame.
 * @param {import('../geometry/frame.js').FrameFeatures} f
 * @param {Float64Array | null} landmarksPx
 * @param {import('../geometry/camera.js').Intrinsics} intrinsics
 * @param {import('../geometry/eye_patch.js').RGBImage | null} image
 * @param {Uint8Array | null} eyePatch  the warped patch (copied), when there is one
 * @returns {ResultFeatures}
 */
export function resultFeatures(f, landmarksPx, intrinsics, image, eyePatch) {
  const r = f.recon;
  return {
    status: f.status,
    message: f.message,
    numFaces: f.numFaces,
    eyeState: f.eyeState,
    ear: f.ear ? [f.ear[0], f.ear[1]] : null,
    landmarksPx: landmarksPx ? Float64Array.from(landmarksPx) : null,
    R: r ? r.R.flat() : null,
    faceOriginCm: r ? [r.faceOriginCm[0], r.faceOriginCm[1], r.faceOriginCm[2]] : null,
    distanceCm: r ? r.distanceCm : null,
    faceWidthCm: r ? r.faceWidthCm : null,
    eyePatchCornersPx: r ? Array.from(intrinsics.project(eyePatchCornersCm(r).flat())) : null,
    eyePatch: eyePatch ? Uint8Array.from(eyePatch) : null,
    eyeFeatures: f.eyeFeatures ? Float64Array.from(f.eyeFeatures) : null,
    faceLuma: image && landmarksPx ? meanLuma(image, landmarkBox(landmarksPx)) : null,
  };
}

/**
 * Buffers of a result that can be transferred (not copied) to the page.
 * @param {TrackerResult} result
 * @returns {ArrayBuffer[]}
 */
export function resultTransfer(result) {
  const f = result.features;
  if (!f) return [];
  return [f.landmarksPx, f.eyePatch, f.eyeFeatures].filter((a) => a !== null).map((a) => /** @type {ArrayBuffer} */ (a.buffer));
}
