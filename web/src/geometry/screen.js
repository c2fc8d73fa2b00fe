// Screen geometry: normalised point of gaze <-> cm <-> px, and the screen plane in the camera frame.
// Twin of webeyetrack/geometry/screen.py.
//
// * Normalised PoG: [-0.5, 0.5]^2, (0, 0) at the screen centre, +x right, +y down as the participant
//   sees the screen.
// * Screen cm / px: origin at the screen's top-left corner, +x right, +y down.
// * Placement: the camera sits at the top centre, `cameraOffsetCm` above the screen's top edge, and
//   the screen lies in the camera's z = 0 plane facing the user; the user's right is the camera's
//   -x, so screen point (x_s, y_s) cm is at camera (W/2 - x_s, cameraOffsetCm + y_s, 0).

import { DEFAULT_CAMERA_OFFSET_CM, DEFAULT_SCREEN_HEIGHT_CM, DEFAULT_SCREEN_WIDTH_CM } from '../constants.js';

/** @typedef {[number, number]} Vec2 */

export class Screen {
  /**
   * @param {{widthCm?: number, heightCm?: number, widthPx?: number, heightPx?: number, cameraOffsetCm?: number}} [opts]
   */
  constructor({
    widthCm = DEFAULT_SCREEN_WIDTH_CM,
    heightCm = DEFAULT_SCREEN_HEIGHT_CM,
    widthPx = 1920,
    heightPx = 1080,
    cameraOffsetCm = DEFAULT_CAMERA_OFFSET_CM,
  } = {}) {
    if (!(widthCm > 0 && heightCm > 0 && widthPx > 0 && heightPx > 0)) {
      throw new RangeError('screen sizes must be positive');
    }
    this.widthCm = widthCm;
    this.heightCm = heightCm;
    this.widthPx = widthPx;
    this.heightPx = heightPx;
    this.cameraOffsetCm = cameraOffsetCm;
    Object.freeze(this);
  }

  /** @param {Vec2} norm @returns {Vec2} cm from the top-left */
  normToCm([x, y]) {
    return [(x + 0.5) * this.widthCm, (y + 0.5) * this.heightCm];
  }

  /** @param {Vec2} cm @returns {Vec2} */
  cmToNorm([x, y]) {
    return [x / this.widthCm - 0.5, y / this.heightCm - 0.5];
  }

  /** @param {Vec2} norm @returns {Vec2} px from the top-left */
  normToPx([x, y]) {
    return [(x + 0.5) * this.widthPx, (y + 0.5) * this.heightPx];
  }

  /** @param {Vec2} px @returns {Vec2} */
  pxToNorm([x, y]) {
    return [x / this.widthPx - 0.5, y / this.heightPx - 0.5];
  }

  /** Screen point in the camera frame, cm. @param {Vec2} norm @returns {[number, number, number]} */
  normToCamera(norm) {
    const [cx, cy] = this.normToCm(norm);
    return [this.widthCm / 2.0 - cx, this.cameraOffsetCm + cy, 0];
  }

  /** Camera-frame point on the screen plane (z = 0) to normalised coordinates. @param {ArrayLike<number>} p @returns {Vec2} */
  cameraToNorm(p) {
    return this.cmToNorm([this.widthCm / 2.0 - p[0], p[1] - this.cameraOffsetCm]);
  }

  /**
   * Where a ray (camera frame) meets the screen plane, normalised. Throws if it never does.
   * @param {ArrayLike<number>} originCm @param {ArrayLike<number>} direction
   * @returns {Vec2}
   */
  rayToNorm(originCm, direction) {
    const o = originCm, d = direction;
    if (Math.abs(d[2]) < 1e-12 || -o[2] / d[2] <= 0) throw new RangeError('the ray does not reach the screen plane');
    const s = -o[2] / d[2];
    return this.cameraToNorm([o[0] + d[0] * s, o[1] + d[1] * s, o[2] + d[2] * s]);
  }
}

/**
 * On-screen error (cm) seen from `distanceCm` away, in degrees of visual angle.
 * @param {number} errCm @param {number} distanceCm
 */
export function angularErrorDeg(errCm, distanceCm) {
  return (Math.atan2(errCm, distanceCm) * 180) / Math.PI;
}

/**
 * Per-axis affine map of normalised points from one screen to another: n' = n * scale + offset.
 * Twin of ScreenTransform in screen.py: both screens lie in the camera's z = 0 plane, so a point of
 * gaze is one physical point and re-expressing it on another screen is exact.
 */
export class ScreenTransform {
  /** @param {Vec2} [scale] @param {Vec2} [offset] */
  constructor(scale = [1, 1], offset = [0, 0]) {
    this.scale = /** @type {Vec2} */ ([scale[0], scale[1]]);
    this.offset = /** @type {Vec2} */ ([offset[0], offset[1]]);
    Object.freeze(this);
  }

  /** @param {Vec2} n @returns {Vec2} */
  apply([x, y]) {
    return [x * this.scale[0] + this.offset[0], y * this.scale[1] + this.offset[1]];
  }

  /** @param {Vec2} n @returns {Vec2} */
  invert([x, y]) {
    return [(x - this.offset[0]) / this.scale[0], (y - this.offset[1]) / this.scale[1]];
  }
}

/**
 * The map taking normalised points on `src` to the same camera-plane points on `dst`
 * (dst.cameraToNorm(src.normToCamera(n)) in closed form). BlazeGaze answers on the screen it was
 * trained for (model card `output_screen`); the tracker re-expresses that on the participant's screen.
 * @param {Screen} src @param {Screen} dst @returns {ScreenTransform}
 */
export function screenTransform(src, dst) {
  const oy = (src.cameraOffsetCm - dst.cameraOffsetCm + 0.5 * (src.heightCm - dst.heightCm)) / dst.heightCm;
  return new ScreenTransform([src.widthCm / dst.widthCm, src.heightCm / dst.heightCm], [0, oy]);
}
