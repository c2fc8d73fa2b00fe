// Array conventions of the geometry core: point sets are flat, row-major Float64Arrays
// (N x 3 -> length 3N); 3x3 matrices are arrays of three row arrays (as Python's `.tolist()`).

import { NUM_LANDMARKS } from '../landmark_ids.js';

/**
 * @typedef {Float64Array | Float32Array | number[] | number[][]} LandmarksInput
 *   478 landmarks as a flat array of 1434 numbers (u, v, z*width per point) or 478 [u, v, z] rows.
 * @typedef {number[][]} Mat3  3x3 matrix as three rows
 * @typedef {[number, number, number]} Vec3
 */

/**
 * Flatten a point set to a Float64Array of length n*dim (accepts flat arrays or arrays of rows).
 * @param {ArrayLike<number> | ArrayLike<number>[]} points
 * @param {number} [dim=3]
 * @returns {Float64Array}
 */
export function asPoints(points, dim = 3) {
  if (points instanceof Float64Array) {
    if (points.length % dim !== 0) throw new RangeError(`point array length ${points.length} is not a multiple of ${dim}`);
    return points;
  }
  if (points.length > 0 && typeof points[0] === 'object' && points[0] !== null) {
    const rows = /** @type {ArrayLike<number>[]} */ (points);
    const out = new Float64Array(rows.length * dim);
    for (let i = 0; i < rows.length; i++) {
      if (rows[i].length !== dim) throw new RangeError(`point ${i} has ${rows[i].length} coordinates, expected ${dim}`);
      for (let k = 0; k < dim; k++) out[dim * i + k] = rows[i][k];
    }
    return out;
  }
  const flat = Float64Array.from(/** @type {ArrayLike<number>} */ (points));
  if (flat.length % dim !== 0) throw new RangeError(`point array length ${flat.length} is not a multiple of ${dim}`);
  return flat;
}

/**
 * Validate and flatten 478 landmarks in pixels.
 * @param {LandmarksInput} landmarksPx
 * @returns {Float64Array}  length 1434
 */
export function asLandmarks(landmarksPx) {
  if (!landmarksPx) throw new TypeError('landmarks are required');
  const lm = asPoints(landmarksPx, 3);
  if (lm.length !== NUM_LANDMARKS * 3) {
    throw new RangeError(`expected (${NUM_LANDMARKS}, 3) landmarks, got ${lm.length / 3} points`);
  }
  return lm;
}

/** Point i of a flat N x 3 array. @returns {Vec3} */
export function point3(p, i) {
  return [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
}

/** Rows of a flat N x dim array (for JSON and display). @returns {number[][]} */
export function toRows(p, dim = 3) {
  const rows = [];
  for (let i = 0; i < p.length; i += dim) rows.push(Array.from(p.subarray ? p.subarray(i, i + dim) : p.slice(i, i + dim)));
  return rows;
}

/** 3x3 matrix product A @ B. @param {Mat3} A @param {Mat3} B @returns {Mat3} */
export function matMul3(A, B) {
  const C = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
  }
  return C;
}

/** Transpose of a 3x3 matrix. @param {Mat3} A @returns {Mat3} */
export function transpose3(A) {
  return [
    [A[0][0], A[1][0], A[2][0]],
    [A[0][1], A[1][1], A[2][1]],
    [A[0][2], A[1][2], A[2][2]],
  ];
}

/** A @ v for a 3x3 matrix and a 3-vector. @param {Mat3} A @param {ArrayLike<number>} v @returns {Vec3} */
export function matVec3(A, v) {
  return [
    A[0][0] * v[0] + A[0][1] * v[1] + A[0][2] * v[2],
    A[1][0] * v[0] + A[1][1] * v[1] + A[1][2] * v[2],
    A[2][0] * v[0] + A[2][1] * v[1] + A[2][2] * v[2],
  ];
}

/** Inverse of a 3x3 matrix (adjugate / determinant). @param {Mat3} A @returns {Mat3} */
export function inv3(A) {
  const [a, b, c] = A[0], [d, e, f] = A[1], [g, h, i] = A[2];
  const co00 = e * i - f * h, co01 = -(d * i - f * g), co02 = d * h - e * g;
  const det = a * co00 + b * co01 + c * co02;
  if (!Number.isFinite(det) || Math.abs(det) < 1e-300) throw new RangeError('matrix is singular');
  const inv = [
    [co00, -(b * i - c * h), b * f - c * e],
    [co01, a * i - c * g, -(a * f - c * d)],
    [co02, -(a * h - b * g), a * e - b * d],
  ];
  for (let r = 0; r < 3; r++) for (let k = 0; k < 3; k++) inv[r][k] /= det;
  return inv;
}
