// Metric face reconstruction and head pose from MediaPipe landmarks (paper, Method, "Metric Face
// Reconstruction and Headpose"). Twin of webeyetrack/geometry/head_pose.py: same steps, same
// constants, same order of operations (see that module's docstring for the derivation):
//   1. reprojection onto camera rays (unitDepthCloud)
//   2. face scale from the 1.2 cm iris (faceWidthFromIris; FaceScaleEstimator over time)
//   3. depth by radial Procrustes (refineDepth)
//   4. rotation by weighted Procrustes onto MediaPipe's canonical face (weightedProcrustes; Python
//      uses an SVD (Umeyama), here Horn's quaternion method: the same optimum), refined in
//      perspective by orthogonal iteration from the landmarks' lines of sight (refineRotation)
//   5. face origin = midpoint of the eye centres (corners 33/133 and 362/263), camera frame, cm.
// `method` (default HEAD_POSE_METHOD): 'paper' as above, 'perspective' measures the iris by its
// horizontal ring diameters only (irisDiameter) and refines the rotation with equal weights on the
// 33 landmarks (rotationWeights); see webeyetrack/constants.py.

import * as C from '../constants.js';
import * as ids from '../landmark_ids.js';
import { asLandmarks, asPoints } from './arrays.js';
import { jacobiEigenSymmetric, quaternionToMatrix } from './linalg.js';

/** The landmarks cannot give a metric pose (face too small, degenerate geometry). */
export class MeasurementError extends RangeError {
  constructor(message) {
    super(message);
    this.name = 'MeasurementError';
  }
}

/**
 * @typedef {import('./arrays.js').Mat3} Mat3
 * @typedef {import('./arrays.js').Vec3} Vec3
 * @typedef {import('./camera.js').Intrinsics} Intrinsics
 * @typedef {import('./face_model.js').FaceModel} FaceModel
 *
 * @typedef {Object} FaceReconstruction  metric head pose and face geometry of one frame (camera frame, cm)
 * @property {Mat3} R  head -> camera rotation
 * @property {Vec3} tCm  head-frame origin in the camera frame, cm
 * @property {number} scale  canonical face -> this face (X_cam = R (scale X_head) + t)
 * @property {Vec3} faceOriginCm  midpoint of the eye centres, cm
 * @property {{right: Vec3, left: Vec3}} eyeCentersCm
 * @property {Float64Array} landmarksCm  478 x 3 metric landmarks in the camera frame (flat), cm
 * @property {number} faceWidthCm  face width used (landmarks 127-356), cm
 * @property {number} frameFaceWidthCm  this frame's own iris-based estimate, cm
 * @property {number} irisDiameterPx
 * @property {number} depthIterations
 * @property {number} distanceCm  distance from the camera to the face origin, cm
 */

/**
 * Similarity transform minimising sum_i w_i |dst_i - (s R src_i + t)|^2.
 *
 * Horn (1987): with centred points a_i (src), b_i (dst) and S = sum w a b^T, the optimal rotation
 * is the unit quaternion of the largest eigenvalue of Horn's symmetric 4x4 matrix N(S); the scale
 * is sum w b.(R a) / sum w |a|^2 and t = mu_dst - s R mu_src (as Umeyama's SVD solution).
 *
 * @param {ArrayLike<number> | number[][]} src  N x 3 (flat or rows)
 * @param {ArrayLike<number> | number[][]} dst  N x 3
 * @param {ArrayLike<number>} w  N non-negative weights
 * @param {boolean} [withScale=true]  false fixes s = 1 (rotation and translation only)
 * @returns {[Mat3, number, Vec3]}  [R, s, t], R a proper rotation (det +1)
 */
export function weightedProcrustes(src, dst, w, withScale = true) {
  const a0 = asPoints(src, 3);
  const b0 = asPoints(dst, 3);
  const n = a0.length / 3;
  if (b0.length !== a0.length || w.length !== n) {
    throw new RangeError(`weightedProcrustes: ${n} source points, ${b0.length / 3} targets, ${w.length} weights`);
  }
  let wsum = 0;
  for (let i = 0; i < n; i++) wsum += w[i];
  if (!(wsum > 0)) throw new RangeError('weightedProcrustes: weights must sum to a positive number');
  const muS = [0, 0, 0], muD = [0, 0, 0];
  for (let i = 0; i < n; i++) {
    const wn = w[i] / wsum;
    for (let k = 0; k < 3; k++) {
      muS[k] += wn * a0[3 * i + k];
      muD[k] += wn * b0[3 * i + k];
    }
  }
  // S[j][k] = sum wn a_j b_k ; varS = sum wn |a|^2 (scalars, no per-point arrays: this runs 21
  // times a frame)
  let Sxx = 0, Sxy = 0, Sxz = 0, Syx = 0, Syy = 0, Syz = 0, Szx = 0, Szy = 0, Szz = 0;
  let varS = 0;
  for (let i = 0; i < n; i++) {
    const wn = w[i] / wsum;
    const ax = a0[3 * i] - muS[0], ay = a0[3 * i + 1] - muS[1], az = a0[3 * i + 2] - muS[2];
    const bx = b0[3 * i] - muD[0], by = b0[3 * i + 1] - muD[1], bz = b0[3 * i + 2] - muD[2];
    Sxx += wn * ax * bx; Sxy += wn * ax * by; Sxz += wn * ax * bz;
    Syx += wn * ay * bx; Syy += wn * ay * by; Syz += wn * ay * bz;
    Szx += wn * az * bx; Szy += wn * az * by; Szz += wn * az * bz;
    varS += wn * (ax * ax + ay * ay + az * az);
  }
  if (!(varS > 0)) throw new RangeError('weightedProcrustes: source points are all at one place');
  const S = [[Sxx, Sxy, Sxz], [Syx, Syy, Syz], [Szx, Szy, Szz]];
  const N = [
    [Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx],
    [Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz],
    [Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy],
    [Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz],
  ];
  const { vectors } = jacobiEigenSymmetric(N);
  const R = quaternionToMatrix(vectors[0][0], vectors[1][0], vectors[2][0], vectors[3][0]);
  // sum wn b.(R a) = trace(R S) (S as defined above): the maximised objective.
  let num = 0;
  for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) num += R[k][j] * S[j][k];
  const s = withScale ? num / varS : 1.0;
  const t = /** @type {Vec3} */ ([0, 1, 2].map(
    (r) => muD[r] - s * (R[r][0] * muS[0] + R[r][1] * muS[1] + R[r][2] * muS[2]),
  ));
  return [R, s, t];
}

/**
 * Orthogonal iteration (Lu, Hager & Mjolsness 2000): the pose of the metric `model` points whose
 * projections best fit the lines of sight `rays`, weighted by `w`. Each step projects the posed
 * model points onto their lines of sight and solves a weighted Procrustes (no scale) onto them.
 * Python: head_pose.refine_rotation.
 * @param {Float64Array} rays  N x 3 flat
 * @param {Float64Array} model  N x 3 flat, cm
 * @param {ArrayLike<number>} w  N weights
 * @param {Mat3} R
 * @param {Vec3} t
 * @param {number} [iterations]
 * @returns {[Mat3, Vec3]}
 */
export function refineRotation(rays, model, w, R, t, iterations = C.ROTATION_REFINE_ITERATIONS) {
  const n = w.length;
  const q = new Float64Array(3 * n);
  for (let it = 0; it < iterations; it++) {
    for (let i = 0; i < n; i++) {
      const r0 = rays[3 * i], r1 = rays[3 * i + 1], r2 = rays[3 * i + 2];
      const m0 = model[3 * i], m1 = model[3 * i + 1], m2 = model[3 * i + 2];
      const p0 = R[0][0] * m0 + R[0][1] * m1 + R[0][2] * m2 + t[0];
      const p1 = R[1][0] * m0 + R[1][1] * m1 + R[1][2] * m2 + t[1];
      const p2 = R[2][0] * m0 + R[2][1] * m1 + R[2][2] * m2 + t[2];
      const k = (r0 * p0 + r1 * p1 + r2 * p2) / (r0 * r0 + r1 * r1 + r2 * r2);
      q[3 * i] = k * r0;
      q[3 * i + 1] = k * r1;
      q[3 * i + 2] = k * r2;
    }
    [R, , t] = weightedProcrustes(model, q, w, false);
  }
  return [R, t];
}

/**
 * Landmarks lifted onto their camera rays with the nose at depth 1 (step 1).
 * @param {import('./arrays.js').LandmarksInput} landmarksPx
 * @param {Intrinsics} intr
 * @returns {Float64Array}  478 x 3 flat
 */
export function unitDepthCloud(landmarksPx, intr) {
  const lm = asLandmarks(landmarksPx);
  const n = lm.length / 3;
  const zNose = lm[3 * ids.NOSE_TIP + 2];
  const out = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    const depth = 1.0 + (lm[3 * i + 2] - zNose) / intr.fx;
    out[3 * i] = ((lm[3 * i] - intr.cx) / intr.fx) * depth;
    out[3 * i + 1] = ((lm[3 * i + 1] - intr.cy) / intr.fy) * depth;
    out[3 * i + 2] = depth;
  }
  return out;
}

function pdist(p, dim, i, j) {
  let s = 0;
  for (let k = 0; k < dim; k++) {
    const d = p[dim * i + k] - p[dim * j + k];
    s += d * d;
  }
  return Math.sqrt(s);
}

function checkMethod(method) {
  if (!C.HEAD_POSE_METHODS.includes(method)) {
    throw new RangeError(`unknown head-pose method '${method}'; known: ${C.HEAD_POSE_METHODS.join(', ')}`);
  }
  return method;
}

/**
 * Mean iris diameter over both eyes of a 478-point set: both ring diameters of each iris
 * ('paper') or the horizontal ones only ('perspective'). Python: head_pose.iris_diameter.
 * @param {ArrayLike<number>} points  flat, `dim` coordinates per point
 * @param {number} [dim=3]  2 to use (u, v) only
 * @param {string} [method=HEAD_POSE_METHOD]
 * @returns {number}
 */
export function irisDiameter(points, dim = 3, method = C.HEAD_POSE_METHOD) {
  const both = checkMethod(method) === 'paper';
  let sum = 0;
  let count = 0;
  for (const [a, b, c, d] of [ids.RIGHT_IRIS_RING, ids.LEFT_IRIS_RING]) {
    sum += pdist(points, dim, a, c);
    count += 1;
    if (both) {
      sum += pdist(points, dim, b, d);
      count += 1;
    }
  }
  return sum / count;
}

/**
 * Weights of the 33 Procrustes landmarks in the perspective rotation refinement: MediaPipe's
 * ('paper') or all equal ('perspective'). Python: head_pose.rotation_weights.
 * @param {FaceModel} faceModel
 * @param {string} [method=HEAD_POSE_METHOD]
 * @returns {ArrayLike<number>}
 */
export function rotationWeights(faceModel, method = C.HEAD_POSE_METHOD) {
  if (checkMethod(method) === 'paper') return faceModel.procrustesWeights;
  const n = faceModel.procrustesIds.length;
  return new Float64Array(n).fill(1.0 / n);
}

/**
 * Face width (landmarks 127-356) in cm implied by a 1.2 cm iris: alpha * d_w / d_iris.
 * @param {ArrayLike<number>} cloud  478 x 3 flat
 * @param {string} [method=HEAD_POSE_METHOD]
 * @returns {number}
 */
export function faceWidthFromIris(cloud, method = C.HEAD_POSE_METHOD) {
  const dIris = irisDiameter(cloud, 3, method);
  const dW = pdist(cloud, 3, ids.FACE_LEFT_EDGE, ids.FACE_RIGHT_EDGE);
  if (dIris <= 0 || dW <= 0) throw new MeasurementError('degenerate landmarks (zero iris or face width)');
  return (C.IRIS_DIAMETER_CM * dW) / dIris;
}

/**
 * Radial-Procrustes depth refinement (step 3). `metricShape` is nose-centred, in cm.
 * @param {ArrayLike<number>} metricShape  478 x 3 flat, cm
 * @param {ArrayLike<number>} observedPx  478 x 3 landmarks, px (only u, v used)
 * @param {ArrayLike<number>} noseRay  the nose's camera ray with z = 1
 * @param {Intrinsics} intr
 * @param {number} [z0]  initial depth, cm
 * @param {number} [stepCap]  cm
 * @param {number} [tol]  cm
 * @param {number} [maxIter]
 * @returns {[number, number]}  [nose depth in cm, iterations used]
 */
export function refineDepth(
  metricShape,
  observedPx,
  noseRay,
  intr,
  z0 = C.DEPTH_INIT_CM,
  stepCap = C.DEPTH_STEP_CAP_CM,
  tol = C.DEPTH_TOLERANCE_CM,
  maxIter = C.DEPTH_MAX_ITERATIONS,
) {
  const n = metricShape.length / 3;
  const nose = ids.NOSE_TIP;
  const ou = observedPx[3 * nose], ov = observedPx[3 * nose + 1];
  const cObs = new Float64Array(2 * n);
  for (let i = 0; i < n; i++) {
    cObs[2 * i] = observedPx[3 * i] - ou;
    cObs[2 * i + 1] = observedPx[3 * i + 1] - ov;
  }
  const proj = new Float64Array(2 * n);
  const { fx, fy, cx, cy } = intr;
  const [r0, r1, r2] = noseRay;
  let z = Number(z0);
  for (let it = 1; it <= maxIter; it++) {
    // the shape at depth z, projected (Intrinsics.project's arithmetic, into one reused array)
    for (let i = 0; i < n; i++) {
      const x = metricShape[3 * i] + r0 * z, y = metricShape[3 * i + 1] + r1 * z, zi = metricShape[3 * i + 2] + r2 * z;
      proj[2 * i] = (fx * x) / zi + cx;
      proj[2 * i + 1] = (fy * y) / zi + cy;
    }
    const pu = proj[2 * nose], pv = proj[2 * nose + 1];
    let denom = 0, numer = 0;
    for (let i = 0; i < n; i++) {
      const cu = proj[2 * i] - pu, cv = proj[2 * i + 1] - pv;
      denom += cu * cu + cv * cv;
      numer += cu * cObs[2 * i] + cv * cObs[2 * i + 1];
    }
    if (denom <= 0) throw new MeasurementError('degenerate projection during depth refinement');
    const k = numer / denom; // observed ~ k * projected
    if (k <= 0) throw new MeasurementError('projected and observed faces disagree in orientation');
    const step = Math.min(Math.max(z / k - z, -stepCap), stepCap);
    z += step;
    if (Math.abs(step) < tol) return [z, it];
  }
  return [z, maxIter];
}

/**
 * (yaw, pitch, roll) in degrees of a head->camera rotation, R = Ry(yaw) Rx(pitch) Rz(roll).
 * Positive yaw turns the face towards the camera's +x, positive pitch turns the face down.
 * @param {Mat3} R
 * @returns {[number, number, number]}
 */
export function eulerAnglesDeg(R) {
  const deg = 180 / Math.PI;
  const pitch = Math.asin(Math.max(-1.0, Math.min(1.0, -R[1][2])));
  const yaw = Math.atan2(R[0][2], R[2][2]);
  const roll = Math.atan2(R[1][0], R[1][1]);
  return [yaw * deg, pitch * deg, roll * deg];
}

/**
 * Inverse of eulerAnglesDeg: R = Ry(yaw) Rx(pitch) Rz(roll).
 * @param {number} yaw @param {number} pitch @param {number} roll  degrees
 * @returns {Mat3}
 */
export function rotationFromEulerDeg(yaw, pitch, roll) {
  const [y, p, r] = [yaw, pitch, roll].map((v) => (v * Math.PI) / 180);
  const Ry = [[Math.cos(y), 0, Math.sin(y)], [0, 1, 0], [-Math.sin(y), 0, Math.cos(y)]];
  const Rx = [[1, 0, 0], [0, Math.cos(p), -Math.sin(p)], [0, Math.sin(p), Math.cos(p)]];
  const Rz = [[Math.cos(r), -Math.sin(r), 0], [Math.sin(r), Math.cos(r), 0], [0, 0, 1]];
  const mul = (A, B) => A.map((row) => [0, 1, 2].map((j) => row[0] * B[0][j] + row[1] * B[1][j] + row[2] * B[2][j]));
  return mul(mul(Ry, Rx), Rz);
}

/**
 * Robust running estimate of one person's metric face width (cm): the median of the last
 * `window` accepted per-frame iris-based widths (frames with a strongly turned head, closed eyes
 * or an implausible value are ignored). `value()` is null until a frame is accepted.
 */
export class FaceScaleEstimator {
  /**
   * @param {number} [window=FACE_SCALE_WINDOW]  frames kept
   * @param {number} [maxAngleDeg=FACE_SCALE_MAX_ANGLE_DEG]  |yaw|, |pitch| limit, deg
   * @param {readonly number[]} [widthRangeCm=FACE_WIDTH_RANGE_CM]  plausible widths, cm
   */
  constructor(window = C.FACE_SCALE_WINDOW, maxAngleDeg = C.FACE_SCALE_MAX_ANGLE_DEG, widthRangeCm = C.FACE_WIDTH_RANGE_CM) {
    if (!Number.isInteger(window) || window < 1) throw new RangeError('window must be a positive integer');
    this.window = window;
    this.maxAngleDeg = maxAngleDeg;
    this.widthRangeCm = widthRangeCm;
    /** @type {number[]} */
    this._values = [];
  }

  /**
   * Add one frame's estimate if usable; returns whether it was accepted.
   * @param {number} widthCm @param {Mat3} R @param {boolean} [eyesOpen=true]
   */
  offer(widthCm, R, eyesOpen = true) {
    const [yaw, pitch] = eulerAnglesDeg(R);
    const ok =
      eyesOpen &&
      Number.isFinite(widthCm) &&
      this.widthRangeCm[0] <= widthCm &&
      widthCm <= this.widthRangeCm[1] &&
      Math.abs(yaw) <= this.maxAngleDeg &&
      Math.abs(pitch) <= this.maxAngleDeg;
    if (ok) {
      this._values.push(Number(widthCm));
      if (this._values.length > this.window) this._values.shift();
    }
    return ok;
  }

  /** Median of the kept values (mean of the middle two for an even count), or null. */
  value() {
    const n = this._values.length;
    if (n === 0) return null;
    const v = this._values.slice().sort((x, y) => x - y);
    return n % 2 ? v[(n - 1) / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
  }

  reset() {
    this._values.length = 0;
  }

  /** Number of kept values. */
  get length() {
    return this._values.length;
  }
}

/**
 * Metric head pose of one face. `faceWidthCm` is the person's face width (e.g. from a
 * FaceScaleEstimator); null uses this frame's own iris-based width.
 * @param {import('./arrays.js').LandmarksInput} landmarksPx  478 landmarks, px
 * @param {Intrinsics} intr
 * @param {FaceModel} faceModel
 * @param {number | null} [faceWidthCm=null]
 * @param {string} [method=HEAD_POSE_METHOD]  'paper' or 'perspective' (module comment)
 * @returns {FaceReconstruction}
 */
export function reconstructFace(landmarksPx, intr, faceModel, faceWidthCm = null, method = C.HEAD_POSE_METHOD) {
  checkMethod(method);
  const lm = asLandmarks(landmarksPx);
  const n = lm.length / 3;
  const lm2 = new Float64Array(2 * n);
  for (let i = 0; i < n; i++) {
    lm2[2 * i] = lm[3 * i];
    lm2[2 * i + 1] = lm[3 * i + 1];
  }
  const irisPx = irisDiameter(lm2, 2, 'paper'); // the measurability test is the same for both methods
  if (irisPx < C.MIN_IRIS_DIAMETER_PX) {
    throw new MeasurementError(
      `face too small to measure: iris diameter ${irisPx.toFixed(1)} px < ${C.MIN_IRIS_DIAMETER_PX} px`,
    );
  }
  const unit = unitDepthCloud(lm, intr);
  const frameWidth = faceWidthFromIris(unit, method);
  const width = faceWidthCm ? Number(faceWidthCm) : frameWidth;
  // Nose-centred, unit face width, then metric (paper eqs. for x^F and x^F').
  const dW = pdist(unit, 3, ids.FACE_LEFT_EDGE, ids.FACE_RIGHT_EDGE);
  const nose = ids.NOSE_TIP;
  const shape = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < 3; k++) shape[3 * i + k] = ((unit[3 * i + k] - unit[3 * nose + k]) / dW) * width;
  }
  const nz = unit[3 * nose + 2];
  const noseRay = [unit[3 * nose] / nz, unit[3 * nose + 1] / nz, unit[3 * nose + 2] / nz];
  const [zNose, iters] = refineDepth(shape, lm, noseRay, intr);
  const cloud = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < 3; k++) cloud[3 * i + k] = shape[3 * i + k] + noseRay[k] * zNose;
  }
  const sel = faceModel.procrustesIds;
  const src = new Float64Array(3 * sel.length);
  const dst = new Float64Array(3 * sel.length);
  for (let j = 0; j < sel.length; j++) {
    for (let k = 0; k < 3; k++) {
      src[3 * j + k] = faceModel.vertices[3 * sel[j] + k];
      dst[3 * j + k] = cloud[3 * sel[j] + k];
    }
  }
  const w = faceModel.procrustesWeights;
  const [R0, s, t0] = weightedProcrustes(src, dst, w);
  // Perspective refinement of the rotation from the landmarks' lines of sight (u, v only).
  const rays = new Float64Array(3 * sel.length);
  const model = new Float64Array(3 * sel.length);
  for (let j = 0; j < sel.length; j++) {
    rays[3 * j] = (lm[3 * sel[j]] - intr.cx) / intr.fx;
    rays[3 * j + 1] = (lm[3 * sel[j] + 1] - intr.cy) / intr.fy;
    rays[3 * j + 2] = 1.0;
    for (let k = 0; k < 3; k++) model[3 * j + k] = s * src[3 * j + k];
  }
  const [R, t] = refineRotation(rays, model, rotationWeights(faceModel, method), R0, t0);
  const mid = (i, j) => /** @type {Vec3} */ ([0, 1, 2].map((k) => (cloud[3 * i + k] + cloud[3 * j + k]) / 2.0));
  const right = mid(ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER);
  const left = mid(ids.LEFT_EYE_INNER, ids.LEFT_EYE_OUTER);
  const origin = /** @type {Vec3} */ ([0, 1, 2].map((k) => (right[k] + left[k]) / 2.0));
  return {
    R,
    tCm: t,
    scale: s,
    faceOriginCm: origin,
    eyeCentersCm: { right, left },
    landmarksCm: cloud,
    faceWidthCm: width,
    frameFaceWidthCm: frameWidth,
    irisDiameterPx: irisPx,
    depthIterations: iters,
    distanceCm: Math.hypot(origin[0], origin[1], origin[2]),
  };
}
