// GazeSample: what the tracker delivers for every processed frame. Twin of
// webeyetrack/tracker/sample.py.
//
// Gaze is never invented: only state 'ok' carries a point (x, y, xPx, yPx); 'blink' (eyes closed),
// 'noFace' (no measurable face) and 'uncalibrated' (no personalised gaze head yet, or no model)
// have null coordinates.

import { eulerAnglesDeg } from '../geometry/head_pose.js';

/** @typedef {'ok' | 'blink' | 'noFace' | 'uncalibrated'} GazeState */
export const GAZE_STATES = Object.freeze(['ok', 'blink', 'noFace', 'uncalibrated']);

/**
 * @typedef {Object} HeadPose
 * @property {number} yawDeg  eulerAnglesDeg of R (R = Ry(yaw) Rx(pitch) Rz(roll)), degrees
 * @property {number} pitchDeg
 * @property {number} rollDeg
 * @property {number[]} R  head -> camera rotation, row-major (9)
 * @property {[number, number, number]} faceOriginCm  midpoint of the eye centres, camera frame, cm
 *
 * @typedef {Object} GazeSample
 * @property {number} t  ms (the source video's media time when it has one)
 * @property {number | null} x  normalised point of gaze, [-0.5, 0.5], +x right (null unless state 'ok')
 * @property {number | null} y  normalised, +y down
 * @property {number | null} xPx  px from the screen's top-left
 * @property {number | null} yPx
 * @property {GazeState} state
 * @property {HeadPose | null} headPose  whenever a face was measured
 * @property {number | null} faceDistanceCm  camera to face origin, cm
 * @property {number | null} fixationId  id of the confirmed fixation this sample belongs to
 * @property {number} confidence  heuristic in [0, 1] (see gazeConfidence); 0 unless state 'ok'
 */

/**
 * Head pose of a reconstruction.
 * @param {number[][]} R  3x3 rows @param {ArrayLike<number>} faceOriginCm
 * @returns {HeadPose}
 */
export function headPoseFrom(R, faceOriginCm) {
  const [yawDeg, pitchDeg, rollDeg] = eulerAnglesDeg(R);
  return {
    yawDeg, pitchDeg, rollDeg,
    R: [R[0][0], R[0][1], R[0][2], R[1][0], R[1][1], R[1][2], R[2][0], R[2][1], R[2][2]],
    faceOriginCm: [faceOriginCm[0], faceOriginCm[1], faceOriginCm[2]],
  };
}

/**
 * Confidence heuristic in [0, 1] (not a calibrated probability): how far the more-closed eye is
 * above the blink threshold (full at twice the threshold) times how frontal the head is
 * (cos yaw * cos pitch, 0 beyond 60 degrees).
 * @param {[number, number] | null} ear  eye aspect ratios [right, left]
 * @param {number} earThreshold
 * @param {HeadPose | null} pose
 */
export function gazeConfidence(ear, earThreshold, pose) {
  if (!ear || !pose) return 0;
  const open = Math.min(1, Math.max(0, (Math.min(ear[0], ear[1]) - earThreshold) / earThreshold));
  const c = (deg) => (Math.abs(deg) >= 60 ? 0 : Math.cos((deg * Math.PI) / 180));
  return open * c(pose.yawDeg) * c(pose.pitchDeg);
}

/**
 * Build a GazeSample; coordinates are dropped unless state is 'ok'.
 * @param {{t: number, state: GazeState, x?: number | null, y?: number | null,
 *          screen: {widthPx: number, heightPx: number}, headPose?: HeadPose | null,
 *          faceDistanceCm?: number | null, fixationId?: number | null, confidence?: number}} f
 * @returns {GazeSample}
 */
export function makeGazeSample(f) {
  if (!GAZE_STATES.includes(f.state)) throw new RangeError(`unknown gaze state ${f.state}`);
  if (!Number.isFinite(f.t)) throw new RangeError(`sample time must be finite, got ${f.t}`);
  const ok = f.state === 'ok';
  if (ok && !(Number.isFinite(f.x) && Number.isFinite(f.y))) throw new RangeError("state 'ok' needs finite x and y");
  const x = ok ? /** @type {number} */ (f.x) : null;
  const y = ok ? /** @type {number} */ (f.y) : null;
  return {
    t: f.t,
    x,
    y,
    xPx: x === null ? null : (x + 0.5) * f.screen.widthPx,
    yPx: y === null ? null : (y + 0.5) * f.screen.heightPx,
    state: f.state,
    headPose: f.headPose ?? null,
    faceDistanceCm: f.faceDistanceCm ?? null,
    fixationId: ok ? (f.fixationId ?? null) : null,
    confidence: ok ? Math.min(1, Math.max(0, f.confidence ?? 0)) : 0,
  };
}
