// Per-frame geometry: landmarks -> eye state, metric head pose, eye patch, eye features.
// Twin of webeyetrack/geometry/frame.py: FrameGeometry is the one place where the stages are
// chained, exactly as at inference; it holds the only state the geometry needs (the person's
// FaceScaleEstimator) explicitly.

import { EAR_CLOSED_THRESHOLD, HEAD_POSE_METHOD, HEAD_POSE_METHODS } from '../constants.js';
import * as ids from '../landmark_ids.js';
import { asLandmarks } from './arrays.js';
import { eyePatchHomography, warpEyePatch } from './eye_patch.js';
import { eyeAspectRatio, eyeState } from './eye_state.js';
import { FaceScaleEstimator, MeasurementError, reconstructFace } from './head_pose.js';

/** Names of FrameFeatures.eyeFeatures, in order (same strings as Python). */
export const EYE_FEATURE_NAMES = Object.freeze(['iris_right_x', 'iris_right_y', 'iris_left_x', 'iris_left_y', 'ear_right', 'ear_left']);

/**
 * @typedef {Object} FrameFeatures  what the geometry says about one frame
 * @property {'ok' | 'no_face' | 'too_small'} status  only 'ok' carries a pose and an eye patch
 * @property {boolean} face  a face was found (status !== 'no_face')
 * @property {number} numFaces
 * @property {'open' | 'closed' | null} eyeState  set whenever there is a face
 * @property {[number, number] | null} ear  [right, left]
 * @property {import('./head_pose.js').FaceReconstruction | null} recon
 * @property {number[][] | null} patchHomography  image -> patch, 3x3
 * @property {Uint8Array | null} eyePatch  128 x 512 x 3 RGB
 * @property {Float64Array | null} eyeFeatures  see EYE_FEATURE_NAMES
 * @property {string} message
 */

function features(fields) {
  const f = {
    status: fields.status,
    numFaces: 0,
    eyeState: null,
    ear: null,
    recon: null,
    patchHomography: null,
    eyePatch: null,
    eyeFeatures: null,
    message: '',
    ...fields,
  };
  f.face = f.status !== 'no_face';
  return /** @type {FrameFeatures} */ (f);
}

/**
 * Iris centre relative to the eye-corner midpoint, in each eye's own frame, per eye width.
 * Eye frame: x along the corners from the subject's right to left, y perpendicular, pointing down.
 * @param {import('./arrays.js').LandmarksInput} landmarksPx
 * @returns {Float64Array}  (right_x, right_y, left_x, left_y)
 */
export function irisOffsets(landmarksPx) {
  const lm = asLandmarks(landmarksPx);
  const out = new Float64Array(4);
  let j = 0;
  for (const [a, b, iris] of [
    [ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER, ids.RIGHT_IRIS_CENTER],
    [ids.LEFT_EYE_INNER, ids.LEFT_EYE_OUTER, ids.LEFT_IRIS_CENTER],
  ]) {
    const axu = lm[3 * b] - lm[3 * a], axv = lm[3 * b + 1] - lm[3 * a + 1];
    const width = Math.hypot(axu, axv);
    const exu = axu / width, exv = axv / width;
    const eyu = -exv, eyv = exu;
    const ru = lm[3 * iris] - (lm[3 * a] + lm[3 * b]) / 2.0;
    const rv = lm[3 * iris + 1] - (lm[3 * a + 1] + lm[3 * b + 1]) / 2.0;
    out[j++] = (ru * exu + rv * exv) / width;
    out[j++] = (ru * eyu + rv * eyv) / width;
  }
  return out;
}

/** Chains the geometry stages for one camera and one person. */
export class FrameGeometry {
  /**
   * @param {import('./camera.js').Intrinsics} intrinsics
   * @param {import('./face_model.js').FaceModel} faceModel
   * @param {number} [earThreshold=EAR_CLOSED_THRESHOLD]
   * @param {FaceScaleEstimator | null} [scaleEstimator=null]  a new one when null
   * @param {string} [headPoseMethod=HEAD_POSE_METHOD]  'paper' (shipped) or 'perspective'
   */
  constructor(intrinsics, faceModel, earThreshold = EAR_CLOSED_THRESHOLD, scaleEstimator = null, headPoseMethod = HEAD_POSE_METHOD) {
    if (!HEAD_POSE_METHODS.includes(headPoseMethod)) {
      throw new RangeError(`unknown head-pose method '${headPoseMethod}'; known: ${HEAD_POSE_METHODS.join(', ')}`);
    }
    this.headPoseMethod = headPoseMethod;
    this.intrinsics = intrinsics;
    this.faceModel = faceModel;
    this.earThreshold = earThreshold;
    this.scale = scaleEstimator ?? new FaceScaleEstimator();
  }

  /**
   * Geometry of one frame. `imageRgb` is needed only for the eye patch.
   * @param {import('./arrays.js').LandmarksInput | null} landmarksPx
   * @param {import('./eye_patch.js').RGBImage | null} [imageRgb=null]
   * @param {number | null} [numFaces=null]
   * @returns {FrameFeatures}
   */
  process(landmarksPx, imageRgb = null, numFaces = null) {
    if (landmarksPx === null || landmarksPx === undefined) {
      return features({ status: 'no_face', numFaces: 0, message: 'no face in the frame' });
    }
    const lm = asLandmarks(landmarksPx);
    const n = numFaces === null || numFaces === undefined ? 1 : numFaces;
    const ears = eyeAspectRatio(lm);
    const state = eyeState(ears, this.earThreshold);
    let frameRecon;
    try {
      frameRecon = reconstructFace(lm, this.intrinsics, this.faceModel, this.scale.value(), this.headPoseMethod);
    } catch (err) {
      if (err instanceof MeasurementError) {
        return features({ status: 'too_small', numFaces: n, eyeState: state, ear: ears, message: err.message });
      }
      throw err;
    }
    // The person's width: this frame's value joins the running median (if usable), and the pose is
    // recomputed with the updated median so every frame uses the best estimate.
    const before = this.scale.value();
    this.scale.offer(frameRecon.frameFaceWidthCm, frameRecon.R, state === 'open');
    const after = this.scale.value();
    let recon = frameRecon;
    if (after !== null && after !== before) {
      recon = reconstructFace(lm, this.intrinsics, this.faceModel, after, this.headPoseMethod);
    }
    const H = eyePatchHomography(recon, this.intrinsics);
    const patch = imageRgb ? warpEyePatch(imageRgb, H) : null;
    const io = irisOffsets(lm);
    const feats = Float64Array.from([...io, ears[0], ears[1]]);
    return features({
      status: 'ok',
      numFaces: n,
      eyeState: state,
      ear: ears,
      recon,
      patchHomography: H,
      eyePatch: patch,
      eyeFeatures: feats,
    });
  }
}
