// Eye aspect ratio (EAR) and open/closed eye state, from landmarks in pixels.
// Twin of webeyetrack/geometry/eye_state.py.

import { EAR_CLOSED_THRESHOLD } from '../constants.js';
import { LEFT_EYE_EAR, RIGHT_EYE_EAR } from '../landmark_ids.js';
import { asLandmarks } from './arrays.js';

function dist2d(lm, i, j) {
  const du = lm[3 * i] - lm[3 * j];
  const dv = lm[3 * i + 1] - lm[3 * j + 1];
  return Math.sqrt(du * du + dv * dv);
}

function ear(lm, idx) {
  const [p1, p2, p3, p4, p5, p6] = idx;
  const horizontal = dist2d(lm, p1, p4);
  if (horizontal <= 1e-9) return 0.0;
  return (dist2d(lm, p2, p6) + dist2d(lm, p3, p5)) / (2.0 * horizontal);
}

/**
 * EAR of the (right, left) eye: (|p2-p6| + |p3-p5|) / (2 |p1-p4|), in image pixels (u, v).
 * @param {import('./arrays.js').LandmarksInput} landmarksPx  478 landmarks (u, v, z*width), px
 * @returns {[number, number]}  [earRight, earLeft]
 */
export function eyeAspectRatio(landmarksPx) {
  const lm = asLandmarks(landmarksPx);
  return [ear(lm, RIGHT_EYE_EAR), ear(lm, LEFT_EYE_EAR)];
}

/**
 * 'closed' when the mean EAR of both eyes is below `threshold`, else 'open'.
 * @param {[number, number]} ears  [right, left]
 * @param {number} [threshold=EAR_CLOSED_THRESHOLD]
 * @returns {'open' | 'closed'}
 */
export function eyeState(ears, threshold = EAR_CLOSED_THRESHOLD) {
  return (ears[0] + ears[1]) / 2.0 < threshold ? 'closed' : 'open';
}
